"""Golden numbers: the commands reproduce recorded walks and a recorded training bit for bit.

`tests/data/golden_walks_and_training.json` (its `_about` says with which commands) holds the values; the
settings they were recorded with are the two YAML files beside it (the 4 ms single-mesh physics, the x5
tripod-like GP start). JSON floats are printed with 17 significant digits, so this is equality: any change
to the floating-point path shows here.
"""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexdrake.common.files import load_parameters

REFERENCE = json.loads((Path(__file__).parent / "data" / "golden_walks_and_training.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("terrain", list(REFERENCE["walk"]))
def test_walk_json_matches_the_golden_walks(terrain):
    seed = str(REFERENCE["walk_seed"][terrain])
    physics = Path(__file__).parent / "data" / "physics_4ms_single_mesh.yaml"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "hexdrake.walk",
            "--config",
            str(physics),
            "--terrain",
            terrain,
            "--seed",
            seed,
            "--seconds",
            "4",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout)
    want = REFERENCE["walk"][terrain]
    assert {k: got[k] for k in want} == want


@pytest.mark.slow
def test_train_matches_the_golden_training(tmp_path):
    # The recording's GP start, search scale and physics are not the defaults; the settings file restores them.
    settings = Path(__file__).parent / "data" / "search_x5_tripod_gp_start.yaml"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "hexdrake.train",
            "--config",
            str(settings),
            "--policy",
            "lsa",
            "--terrain",
            "bumps",
            "--search-seed",
            "5",
            "--terrain-seeds",
            "0",
            "1",
            "--generations",
            "2",
            "--population",
            "4",
            "--seconds",
            "1.5",
            "--workers",
            "1",
            "--out",
            str(tmp_path),
            "--no-compare",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    with open(tmp_path / "log.csv") as f:
        rows = list(csv.DictReader(f))
    # The log has more columns than were recorded (episodes that fell, failed); the recorded ones must match.
    assert [{k: row[k] for k in want} for row, want in zip(rows, REFERENCE["train"]["log"])] == REFERENCE["train"][
        "log"
    ]
    assert len(rows) == len(REFERENCE["train"]["log"])
    best = load_parameters(tmp_path / "best.npz", policy="lsa")
    np.testing.assert_array_equal(best["theta"], REFERENCE["train"]["best_theta"])
    assert best["reward"] == REFERENCE["train"]["best_reward"]
