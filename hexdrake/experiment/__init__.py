"""Chapter 3 run: the held-out grid, its evaluations and the whole campaign; the report is hexdrake.report's.

grid         the held-out grid of policies x terrains x seeds, its parameter files, episode tasks and finished cells;
evaluation   a grid run and written into one directory (results.csv, and a Describer's files);
results      results.csv: one row per episode, written and read back checked;
episodes     one results.csv row walked again: its walk config and parameters;
attribution  episodes re-simulated with probes: what produces the distance;
campaign     the Chapter-3 campaign: every training, the evaluations, the report handed in;
ppo_runs     the campaign's PPO trainings;
timings      the trainings' wall times (timings.csv);
compare      one episode on Drake and on Bullet side by side;
courses      the mixed-course evaluation: switched policies against each single one and the oracle.
"""
