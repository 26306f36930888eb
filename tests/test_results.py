"""docs/results.md is what the shipped policies do: its tables come from its episodes, and the episodes rerun."""

import json
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from hexdrake.experiment.findings import tables_from_rows
from hexdrake.experiment.results import read_results_csv

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "docs" / "results.md"
EPISODES = sorted((ROOT / "docs" / "results").glob("results_speed*.csv"))


def test_the_report_tables_are_recomputed_from_its_episodes():
    assert EPISODES, "docs/results/results_speed*.csv (the report's episodes) are shipped with docs/results.md"
    text = REPORT.read_text()
    for path in EPISODES:
        tables = tables_from_rows(read_results_csv(path))
        for block in tables.split("### ")[1:]:
            assert "### " + block.strip() in text, f"{path.name}: a table of docs/results.md differs from its episodes"


def test_the_reports_evaluate_commands_rerun_the_grid_its_episodes_came_from():
    from hexdrake.commands.evaluate import config_from_args, make_parser
    from hexdrake.experiment.findings import evaluation_config_of

    commands = [line for line in REPORT.read_text().splitlines() if line.startswith("python -m hexdrake.evaluate ")]
    assert len(commands) == len(EPISODES), "one evaluate command per shipped evaluation"
    for path in EPISODES:
        rows = read_results_csv(path)
        expected = evaluation_config_of(rows)
        speed = f"--speed {expected.speed:g} "
        (command,) = [c for c in commands if speed in c]
        got = config_from_args(make_parser().parse_args(shlex.split(command)[3:]))
        assert {str(Path(r["params"]).parent) for r in rows if r["params"]} == {got.params_dir}
        for name in ("policies", "terrains", "seeds", "evals", "speed", "seconds", "physics", "speed_sweep"):
            assert getattr(got, name) == getattr(expected, name), (path.name, name)


def test_every_policy_in_the_report_is_the_committed_file():
    import hashlib

    for path in EPISODES:
        for row in read_results_csv(path):
            if row["params"]:
                shipped = ROOT / row["params"]
                assert shipped.is_file(), row["params"]
                assert hashlib.sha256(shipped.read_bytes()).hexdigest()[:16] == row["params_sha256"], row["params"]


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["sa", "lsa", "lua"])
def test_an_episode_of_the_report_reruns_to_the_same_numbers(policy):
    rows = [r for r in read_results_csv(EPISODES[0]) if r["policy"] == policy and r["group"] == "grid"]
    if not rows:
        pytest.skip(f"no {policy} episode in the report")
    row = min(rows, key=lambda r: (r["terrain"] != "bumps", r["terrain_seed"]))  # a short, fixed pick
    command = shlex.split(row["command"])
    assert command[:3] == ["python", "-m", "hexdrake.walk"]
    run = subprocess.run([sys.executable, *command[1:], "--json"], capture_output=True, text=True, timeout=600,
                         cwd=ROOT)
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout)
    for name in ("D", "S_d", "P_d", "distance"):
        assert f"{got[name]:.9g}" == f"{row[name]:.9g}", name
