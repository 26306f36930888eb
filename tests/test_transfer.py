"""The transfer matrix: policies trained in Drake, walked in MuJoCo on the same held-out grid."""

import numpy as np
import pytest

pytest.importorskip("mujoco")

from hexdrake.experiment.evaluation import evaluate  # noqa: E402
from hexdrake.experiment.grid import EvaluationConfig  # noqa: E402
from hexdrake.report.transfer import transfer_figure, transfer_markdown, transfer_table  # noqa: E402


@pytest.mark.slow
def test_the_shipped_lsa_keeps_its_flat_ground_walk_in_mujoco_and_the_table_pairs_its_runs(tmp_path):
    grids = {}
    for engine, seeds in (("drake", 2), ("mujoco", 1)):  # Drake's grid holds a seed MuJoCo's does not
        config = EvaluationConfig(
            policies=["sa", "lsa"],
            terrains=["flat"],
            seeds=seeds,
            evals=1,
            seconds=4.0,
            physics=engine,
            search_seeds=[0, 1],
            speed_sweep=[],
            workers=2,
        )
        grids[engine] = evaluate(config, tmp_path / engine, progress=False)
    table = {entry["policy"]: entry for entry in transfer_table(grids)}
    lsa = table["lsa"]
    assert lsa["pairs"]["mujoco"] == 2  # paired by training run: the same two files in both engines
    # Each run's D on the one seed both grids walked.
    per_run = {
        engine: {r["search_seed"]: r["D"] for r in rows if r["policy"] == "lsa" and r["terrain_seed"] == 1000}
        for engine, rows in grids.items()
    }
    expected = np.mean([per_run["mujoco"][s] for s in (0, 1)]) / np.mean([per_run["drake"][s] for s in (0, 1)])
    assert lsa["retained"]["mujoco"].ratio == pytest.approx(expected, rel=1e-9)
    # The structured policy's walk is the movement generator's: it survives a contact model it never saw.
    assert lsa["retained"]["mujoco"].ratio > 0.6, lsa["retained"]["mujoco"]
    assert lsa["falls"] == {"drake": 0, "mujoco": 0}
    text = transfer_markdown(grids)
    assert "| lsa | flat | training runs (2) |" in text and "In mujoco, the structured policies' cells keep" in text
    figure = transfer_figure(grids, tmp_path / "transfer.png")
    assert figure is not None and figure.read_bytes()[:4] == b"\x89PNG"
    # Drake's grid alone has nothing retained to draw: no figure, no file.
    assert transfer_figure({"drake": grids["drake"]}, tmp_path / "alone.png") is None
    assert not (tmp_path / "alone.png").exists()


def test_findings_refuses_a_transfer_that_names_no_other_engine(tmp_path):
    import subprocess
    import sys

    for item, message in (
        ("ode=runs/x", "expected ENGINE=DIR with ENGINE one of ['bullet', 'mujoco']"),
        ("drake=runs/x", "expected ENGINE=DIR"),
        ("mujoco", "expected ENGINE=DIR"),
    ):
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "hexdrake.findings",
                "--evaluation",
                str(tmp_path),
                "--transfer",
                item,
                "--out",
                str(tmp_path / "r.md"),
            ],
            capture_output=True,
            text=True,
        )
        assert run.returncode == 2 and message in run.stderr, (item, run.stderr)
