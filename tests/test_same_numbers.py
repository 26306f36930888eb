"""The restructuring of issue 8 changed no number: the CLIs reproduce values recorded from the code before it.

The reference file was written by the landed code at commit 9ed95a7 (its `_about` says with which
commands); the restructured code must give the same values to the printed precision (JSON floats
are printed with 17 significant digits, so this is equality).
"""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexdrake.common.files import load_parameters

REFERENCE = json.loads((Path(__file__).parent / "data" / "reference_before_restructure.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("terrain", list(REFERENCE["walk"]))
def test_walk_json_matches_the_code_before_the_restructuring(terrain):
    seed = str(REFERENCE["walk_seed"][terrain])
    # Issue 11 changed the physics defaults; the legacy file restores the physics of the recording.
    legacy = Path(__file__).parent / "data" / "legacy_physics_walk.yaml"
    run = subprocess.run([sys.executable, "-m", "hexdrake.walk", "--config", str(legacy), "--terrain", terrain,
                          "--seed", seed, "--seconds", "4", "--json"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout)
    want = REFERENCE["walk"][terrain]
    assert {k: got[k] for k in want} == want


@pytest.mark.slow
def test_train_matches_the_code_before_the_restructuring(tmp_path):
    # The old CLI's `--seed 5` is the search seed, now `--search-seed`; the GP's start and search scale have
    # changed since (issue 10) and the physics defaults (issue 11); the legacy file restores them.
    legacy = Path(__file__).parent / "data" / "legacy_search.yaml"
    run = subprocess.run([sys.executable, "-m", "hexdrake.train", "--config", str(legacy), "--policy", "lsa",
                          "--terrain", "bumps",
                          "--search-seed", "5", "--terrain-seeds", "0", "1", "--generations", "2", "--population", "4",
                          "--seconds", "1.5", "--workers", "1", "--out", str(tmp_path), "--no-compare"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    with open(tmp_path / "log.csv") as f:
        rows = list(csv.DictReader(f))
    # The log has gained columns since (episodes that fell, failed); the recorded ones are unchanged.
    assert [{k: row[k] for k in want} for row, want in zip(rows, REFERENCE["train"]["log"])] == \
        REFERENCE["train"]["log"]
    assert len(rows) == len(REFERENCE["train"]["log"])
    best = load_parameters(tmp_path / "best.npz", policy="lsa")
    np.testing.assert_array_equal(best["theta"], REFERENCE["train"]["best_theta"])
    assert best["reward"] == REFERENCE["train"]["best_reward"]
