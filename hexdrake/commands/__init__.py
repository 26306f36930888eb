"""The command lines: each module holds only its argparse parser and `main`, and calls the library. They run
as `python -m hexdrake.<name>` (walk, train, evaluate, attribute, findings, experiment, compare, terrain, hexapod,
rl, estimator, courses); cli holds what they share."""
