"""Learning the networks with CMA-ES: the run's settings (config), one run start to finish (run), the
generations loop (trainer), the run directory (rundir), the held-out comparison (heldout), a learned gait against
Algorithm 4 (gait), the one reader of a parameter file for walking it (parameters), a finished run shipped into the
policies directory with its README row and the names of its files (shipping), which code trained which shipped
run (provenance), and a run's training episodes read as D with the rerun that recovers them (training_episodes)."""
