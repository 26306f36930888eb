"""Learning the networks with CMA-ES: the run's settings (config), one run start to finish (run), the
generations loop (trainer), the run directory (rundir), the held-out comparison (heldout), a learned gait against
Algorithm 4 (gait), and the one reader of a parameter file for walking it (parameters)."""
