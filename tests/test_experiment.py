"""The Chapter-3 pipeline: evaluation grid, statistics, report, the campaign and its resumption."""

import csv
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hexdrake.commands.evaluate import main as evaluate_main
from hexdrake.commands.experiment import main as experiment_main
from hexdrake.common.config import dump_yaml, to_plain
from hexdrake.common.files import load_parameters, save_parameters
from hexdrake.control.networks import policy_parameter_count
from hexdrake.experiment.campaign import plan
from hexdrake.experiment.grid import EvaluationConfig
from hexdrake.experiment.results import read_results_csv
from hexdrake.experiment.timings import read_timings
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.provenance import code_version, read_provenance, record_provenance
from hexdrake.report.statistics import Summary, compare, holm
from hexdrake.report.summary import summarize
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.simulation.diagram import WalkConfig

ROOT = Path(__file__).resolve().parents[1]


def _parameter_file(
    path: Path,
    policy: str = "sa_lh",
    terrain: str = "flat",
    robot: HexapodParams | None = None,
    speed: float = 1.0,
    search_seed: int = 0,
) -> Path:
    walk = WalkConfig(policy=policy, terrain=terrain)
    walk = dataclasses.replace(
        walk, robot=robot or walk.robot, generator=dataclasses.replace(walk.generator, speed=speed)
    )
    theta = np.full(policy_parameter_count(policy, walk.network), 0.001 * (1 + search_seed))
    return save_parameters(path, theta, policy, dump_yaml(TrainConfig(walk=walk, search_seed=search_seed)))


def _run_evaluate(argv: list[str], capsys) -> tuple[int, str]:
    code = evaluate_main(argv)
    return code, capsys.readouterr().err


# ---------------------------------------------------------- statistics
def test_interval_and_comparisons_follow_the_t_distribution():
    s = Summary.of([1.0, 2.0, 3.0, 4.0])
    assert s.mean == 2.5 and s.n == 4
    assert s.high - s.mean == pytest.approx(3.182446 * np.std([1, 2, 3, 4], ddof=1) / 2, rel=1e-5)
    # Welch between two sets of training runs (scipy's t-test; Welch-Satterthwaite degrees of freedom).
    welch = compare([2.0, 2.2, 2.4], [1.0, 1.1, 1.3])
    assert welch.test == "Welch t" and welch.mean == pytest.approx(1.0666667)
    assert welch.p_value == pytest.approx(0.002369, rel=1e-3) and welch.low > 0
    assert welch.ratio == pytest.approx(2.2 / (3.4 / 3))
    # Against a single reference value: a one-sample t-test of the runs.
    one = compare([2.0, 2.2, 2.4], [1.0])
    assert one.test == "one-sample t" and one.p_value == pytest.approx(0.009133, rel=1e-3)
    assert one.low == pytest.approx(1.2 - 4.302653 * 0.2 / np.sqrt(3), rel=1e-5)
    assert compare([1.0], [2.0, 3.0]).mean == -1.5  # the single value may stand on either side
    # Replicates without any spread, or one value each, give no test -- never p = 0.
    assert np.isnan(compare([1.0, 1.0, 1.0], [0.5]).p_value)
    assert np.isnan(compare([1.0], [0.5]).p_value)
    noise = compare([1.0, 0.0, 1.0], [0.0, 1.0, 1.0])
    assert noise.p_value > 0.5


def test_holm_adjusts_step_down_and_keeps_the_order():
    adjusted = holm([0.01, 0.04, 0.03, float("nan"), 0.005])
    assert adjusted[4] == pytest.approx(0.02) and adjusted[0] == pytest.approx(0.03)
    assert adjusted[2] == pytest.approx(0.06) and adjusted[1] == pytest.approx(0.06)  # monotone: max of the earlier
    assert np.isnan(adjusted[3])


def test_the_plan_trains_every_learnable_policy_per_search_seed_and_flat_at_the_slow_speed_once_for_lua():
    jobs = plan(
        ["lua", "lsa", "sa", "sa_gp", "sa_th", "sa_lh"], ["flat", "bumps", "big_bumps", "rocks", "stairs"], [0, 1, 2]
    )
    names = [j.name for j in jobs]
    assert len(names) == 3 * (5 * 5 + 4) and len(set(names)) == len(names)
    assert "lsa_flat_speed0.3_s2" in names and "lua_flat_speed0.3_s0" not in names and "sa_rocks_s0" not in names
    # Every cell at the first seed before any at the next: a campaign cut short has whole replicates.
    assert [j.search_seed for j in jobs] == sorted(j.search_seed for j in jobs)


# ---------------------------------------------------------- refusals
def test_unknown_policy_or_terrain_is_refused_before_any_episode(tmp_path, capsys):
    code, err = _run_evaluate(["--policies", "sa", "tripod", "--out", str(tmp_path / "e")], capsys)
    assert code == 2 and "unknown policy 'tripod'" in err and "sa_gp" in err
    code, err = _run_evaluate(["--terrains", "moon", "--out", str(tmp_path / "e")], capsys)
    assert code == 2 and "unknown terrain 'moon'" in err and "big_bumps" in err
    assert not (tmp_path / "e").exists()


def test_missing_or_mismatched_parameter_files_are_refused_by_name(tmp_path, capsys):
    params = tmp_path / "policies"
    params.mkdir()
    base = ["--terrains", "flat", "--params-dir", str(params), "--out", str(tmp_path / "e"), "--speed-sweep"]
    code, err = _run_evaluate(["--policies", "sa_lh", *base], capsys)
    assert code == 2 and "sa_lh_flat_s0.npz is missing" in err
    _parameter_file(params / "sa_lh_flat_s0.npz", policy="sa_th")  # trained for another policy
    code, err = _run_evaluate(["--policies", "sa_lh", *base], capsys)
    assert code == 2 and "parameters are for policy 'sa_th', not 'sa_lh'" in err
    _parameter_file(params / "sa_lh_flat_s0.npz", robot=HexapodParams(dh_a=[0.063, 0.12, 0.18]))
    code, err = _run_evaluate(["--policies", "sa_lh", *base], capsys)
    assert code == 2 and "trained for another robot" in err
    _parameter_file(params / "sa_lh_flat_speed0.3_s0.npz", speed=1.0)
    code, err = _run_evaluate(["--policies", "sa_lh", "--speed", "0.3", *base], capsys)
    assert code == 2 and "trained at generator speed 1, not the requested --speed 0.3" in err
    _parameter_file(params / "sa_lh_flat_s1.npz")  # a file named for search seed 1, trained with seed 0
    code, err = _run_evaluate(["--policies", "sa_lh", "--search-seeds", "1", *base], capsys)
    assert code == 2 and "trained with search seed 0, not 1 as its name says" in err
    (params / "sa_lh_flat_s0.npz").write_bytes(b"not a parameter file")
    code, err = _run_evaluate(["--policies", "sa_lh", *base], capsys)
    assert code == 2 and "sa_lh_flat_s0.npz" in err
    assert not (tmp_path / "e").exists()


def test_a_budget_file_with_unknown_keys_is_refused(tmp_path, capsys):
    budget = tmp_path / "budget.yaml"
    budget.write_text(
        (ROOT / "models" / "configs" / "experiment.yaml")
        .read_text()
        .replace("  search_seeds: [0]\n", "  search_seeds: [0]\n  generatoins: 3\n", 1)
    )
    code = experiment_main(["--config", str(budget), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == 2 and "generatoins" in err and "generations" not in err.split("generatoins")[0][-5:]
    assert experiment_main(["--budget", "huge", "--out", str(tmp_path / "x")]) == 2
    assert "'huge' is not one of ['small', 'full']" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_episodes_part_asks_for_the_shipped_policies_and_names_a_missing_one(tmp_path, capsys):
    assert experiment_main(["--part", "bogus", "--out", str(tmp_path / "x")]) == 2
    assert "'bogus' is not one of ['cma_es', 'ppo', 'episodes']" in capsys.readouterr().err
    assert experiment_main(["--part", "episodes", "--budget", "small", "--out", str(tmp_path / "x")]) == 2
    assert "--part episodes: give --ship" in capsys.readouterr().err
    ship = tmp_path / "ship"
    ship.mkdir()
    code = experiment_main(
        ["--part", "episodes", "--budget", "small", "--ship", str(ship), "--out", str(tmp_path / "x")]
    )
    assert code == 2 and f"{ship / 'lua_flat_s0.npz'}: no such shipped policy" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------- the grid
@pytest.mark.slow
def test_a_reduced_grid_gives_tables_from_its_episodes_and_the_same_numbers_twice(tmp_path):
    params = tmp_path / "policies"
    params.mkdir()
    for seed in (0, 1):
        _parameter_file(params / f"sa_lh_flat_s{seed}.npz", search_seed=seed)
        _parameter_file(params / f"sa_lh_bumps_s{seed}.npz", terrain="bumps", search_seed=seed)
    argv = [
        "--policies",
        "sa",
        "sa_lh",
        "--terrains",
        "flat",
        "bumps",
        "--seeds",
        "2",
        "--evals",
        "1",
        "--seconds",
        "2",
        "--params-dir",
        str(params),
        "--workers",
        "2",
        "--speed-sweep",
        "0.5",
        "1.0",
        "--search-seeds",
        "0",
        "1",
    ]
    assert evaluate_main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert evaluate_main([*argv, "--workers", "1", "--out", str(tmp_path / "b"), "--no-plots"]) == 0
    rows = read_results_csv(tmp_path / "a" / "results.csv")
    assert len(rows) == (1 + 2) * 2 * 2 + 2 * 2  # grid (SA once, SA+LH per search seed) + the speed sweep
    assert {r["terrain_seed"] for r in rows} == {1000, 1001}
    assert {r["search_seed"] for r in rows if r["policy"] == "sa_lh"} == {0, 1}
    assert all(r["command"].startswith("python -m hexdrake.walk --policy ") for r in rows)
    # The same numbers with 2 workers and with 1.
    with open(tmp_path / "a" / "results.csv") as fa, open(tmp_path / "b" / "results.csv") as fb:
        assert list(csv.reader(fa)) == list(csv.reader(fb))
    # Every table number is recomputed from the episode rows.
    summary = summarize(rows)
    tables = (tmp_path / "a" / "tables.md").read_text()
    assert "### Table 3.2: terrain (a) flat, speed 1" in tables and "### Table 3.3: terrain (b) bumps" in tables
    assert "| policy | replicates | D x 1000 | S_d | P_d | distance m | falls | thesis D |" in tables
    for (policy, terrain, _), cell in summary.items():
        # A trained cell's mean is the mean of its runs' means; SA's on bumps of its terrains, on flat one value.
        runs = [np.mean([v for v in per_seed["D"].values()]) for per_seed in cell["per_run"].values()]
        assert cell["summary"]["D"].mean == pytest.approx(np.mean(runs))
        assert cell["summary"]["D"].n == {"sa_lh": 2, "sa": 1 if terrain == "flat" else 2}[policy]
        mean_D = cell["summary"]["D"].mean * 1000
        assert f"{mean_D:.4g}" in tables, (policy, terrain)
        line = next(x for x in tables.splitlines() if x.startswith(f"| {policy} ") and f"{mean_D:.4g}" in x)
        assert line.count("|") == 9
    assert tables.count("**") >= 2 * 2  # best of each column marked on each terrain
    for name in ("bars.png", "speed.png"):
        assert (tmp_path / "a" / name).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_a_killed_campaign_resumes_to_the_uninterrupted_result(tmp_path):
    budget = tmp_path / "budget.yaml"
    budget.write_text(
        (ROOT / "models" / "configs" / "experiment.yaml")
        .read_text()
        .replace("  sa_lh: {generations: 2, population: 4}", "  sa_lh: {generations: 6, population: 4}")
    )
    argv = [
        sys.executable,
        "-m",
        "hexdrake.experiment",
        "--budget",
        "small",
        "--config",
        str(budget),
        "--policies",
        "sa",
        "sa_lh",
        "--terrains",
        "flat",
        "--workers",
        "2",
        "--no-plots",
    ]
    whole = subprocess.run([*argv, "--out", str(tmp_path / "whole")], capture_output=True, text=True, timeout=900)
    assert whole.returncode == 0, whole.stderr[-2000:]

    out = tmp_path / "killed"
    log = out / "train" / "sa_lh_flat_s0" / "log.csv"
    process = subprocess.Popen(
        [*argv, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (log.is_file() and len(log.read_text().splitlines()) >= 3):
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the campaign and its workers, mid-training
    process.wait()
    done = len(log.read_text().splitlines()) - 1
    assert 2 <= done < 6
    again = subprocess.run([*argv, "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr[-2000:]
    for name in ("sa_lh_flat_s0", "sa_lh_flat_speed0.3_s0"):
        a = load_parameters(tmp_path / "whole" / "policies" / f"{name}.npz")
        b = load_parameters(out / "policies" / f"{name}.npz")
        np.testing.assert_array_equal(a["theta"], b["theta"])
        assert (tmp_path / "whole" / "train" / name / "log.csv").read_text() == (
            out / "train" / name / "log.csv"
        ).read_text()
    for speed in ("speed1", "speed0.3"):
        # The same episodes and numbers; only the parameter files' paths (in the rerun commands) differ.
        a, b = (read_results_csv(d / "evaluation" / speed / "results.csv") for d in (tmp_path / "whole", out))
        drop = ("params", "command")
        assert [{k: v for k, v in r.items() if k not in drop} for r in a] == [
            {k: v for k, v in r.items() if k not in drop} for r in b
        ]
    report = (out / "results.md").read_text()
    assert "## The thesis's conclusions, declared before the data" in report and "## Verdicts" in report


@pytest.mark.slow
def test_a_campaign_rerun_with_another_budget_refuses_the_trainings_of_the_first(tmp_path, capsys):
    argv = [
        "--budget",
        "small",
        "--policies",
        "sa_lh",
        "--terrains",
        "flat",
        "--workers",
        "1",
        "--no-plots",
        "--out",
        str(tmp_path / "c"),
    ]
    assert experiment_main(argv) == 0
    capsys.readouterr()
    budget = tmp_path / "budget.yaml"
    budget.write_text(
        (ROOT / "models" / "configs" / "experiment.yaml")
        .read_text()
        .replace("  sa_lh: {generations: 2, population: 4}", "  sa_lh: {generations: 2, population: 5}")
    )
    log = (tmp_path / "c" / "train" / "sa_lh_flat_s0" / "log.csv").read_text()
    assert experiment_main([*argv, "--config", str(budget)]) == 2
    err = capsys.readouterr().err
    assert "holds a training with population 4, but this budget asks for 5" in err, err
    assert (tmp_path / "c" / "train" / "sa_lh_flat_s0" / "log.csv").read_text() == log


def _sa_evaluation(**changes) -> EvaluationConfig:
    base = EvaluationConfig(
        policies=["sa"], terrains=["flat"], seeds=1, evals=1, seconds=0.5, workers=1, speed_sweep=[0.6]
    )
    return dataclasses.replace(base, **changes)


def _counting_runner(monkeypatch) -> list[int]:
    """Patches the grid's runner so that each walked episode's terrain seed is recorded."""
    import hexdrake.experiment.grid as grid

    walked: list[int] = []
    real = grid.make_runner

    class Counting:
        def __init__(self, runner):
            self.runner = runner

        def __enter__(self):
            self.runner.__enter__()
            return self

        def __exit__(self, *exc):
            return self.runner.__exit__(*exc)

        def map(self, tasks):
            walked.extend(t.terrain_seed for t in tasks)
            return self.runner.map(tasks)

    monkeypatch.setattr(grid, "make_runner", lambda *a, **k: Counting(real(*a, **k)))
    return walked


def test_an_evaluation_rerun_walks_only_the_cells_it_had_not_finished(tmp_path, monkeypatch):
    import json

    from hexdrake.experiment.evaluation import CELLS, evaluate
    from hexdrake.experiment.grid import WALL_TIMES, grid_wall_seconds

    walked = _counting_runner(monkeypatch)
    out = tmp_path / "e"
    first = evaluate(_sa_evaluation(), out, progress=False)
    assert len(walked) == 2 and len(first) == 2  # SA on flat, and the sweep's one speed
    cells = sorted((out / CELLS).glob("*.json"))
    assert [p.name.split("_v")[0] for p in cells] == ["grid_sa_flat", "speed_sweep_sa_flat"]
    # Killed after the first cell: the rerun walks the second only, to the same bits.
    cells[1].unlink()
    (out / "results.csv").unlink()
    seconds = json.loads((out / WALL_TIMES).read_text())["seconds"]
    assert sorted(seconds) == [p.stem for p in cells] and all(t > 0 for t in seconds.values())
    walked.clear()
    again = evaluate(_sa_evaluation(), out, progress=False)
    assert len(walked) == 1
    assert json.dumps(again) == json.dumps(first)
    # The grid's wall time: the kept cell's from the first run, the rewalked one's from this.
    resumed = json.loads((out / WALL_TIMES).read_text())["seconds"]
    assert resumed[cells[0].stem] == seconds[cells[0].stem] and resumed[cells[1].stem] != seconds[cells[1].stem]
    assert grid_wall_seconds(out) == pytest.approx(sum(resumed.values()))
    # A cell walked by code that kept no time: the grid's wall time is unknown, not the part that was timed.
    (out / WALL_TIMES).write_text(json.dumps({"seconds": {cells[0].stem: 1.0}, "grid": [p.stem for p in cells]}))
    assert grid_wall_seconds(out) is None
    (out / WALL_TIMES).unlink()
    assert grid_wall_seconds(out) is None
    # A changed setting is another cell: nothing finished is taken for it.
    walked.clear()
    longer = evaluate(_sa_evaluation(seconds=0.6), out, progress=False)
    assert len(walked) == 2 and [r["seconds"] for r in longer] == [0.6, 0.6]
    # A damaged cell file is named, with what to do, before any episode runs.
    cells[0].write_text("[{")
    walked.clear()
    with pytest.raises(ValueError, match=rf"evaluation cell .*{cells[0].name}: not JSON .*remove it"):
        evaluate(_sa_evaluation(), out, progress=False)
    assert walked == []


@pytest.mark.slow
def test_a_killed_evaluation_resumes_to_the_uninterrupted_result(tmp_path, capsys):
    argv = ["--policies", "sa", "--terrains", "flat", "bumps", "--seeds", "2", "--evals", "1", "--seconds", "1"]
    argv += ["--workers", "1", "--speed-sweep", "0.5", "1", "--no-plots"]
    assert evaluate_main([*argv, "--out", str(tmp_path / "whole")]) == 0
    out = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, "-m", "hexdrake.evaluate", *argv, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list((out / "cells").glob("*.json"))) < 1:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    finished = len(list((out / "cells").glob("*.json")))
    assert 1 <= finished < 4 and not (out / "results.csv").exists()
    capsys.readouterr()
    assert evaluate_main([*argv, "--out", str(out)]) == 0
    assert (out / "results.csv").read_bytes() == (tmp_path / "whole" / "results.csv").read_bytes()


def test_evaluation_config_checks_its_ranges():
    with pytest.raises(ValueError, match="--seeds"):
        EvaluationConfig(seeds=0)
    with pytest.raises(ValueError, match=r"--physics: 'ode' is not one of \['drake', 'bullet', 'mujoco'\]"):
        EvaluationConfig(physics="ode")


@pytest.mark.slow
def test_a_campaign_whose_run_directories_were_lost_resumes_from_its_shipped_policies(tmp_path):
    argv = [
        sys.executable,
        "-m",
        "hexdrake.experiment",
        "--budget",
        "small",
        "--policies",
        "sa",
        "sa_lh",
        "--terrains",
        "flat",
        "--workers",
        "1",
        "--no-plots",
        "--ship",
        str(tmp_path / "ship"),
    ]
    first = subprocess.run([*argv, "--out", str(tmp_path / "a")], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    assert first.stdout.count("trained sa_lh") == 2
    shipped = {p.name: p.read_bytes() for p in (tmp_path / "ship").iterdir() if p.is_file()}
    shipped["training_best"] = b""
    again = subprocess.run([*argv, "--out", str(tmp_path / "b")], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert "trained sa_lh" not in again.stdout  # nothing retrained
    measured = ("README.md", "timings.csv")  # wall times; the policies and logs themselves must be untouched
    assert {
        p.name: p.read_bytes() for p in (tmp_path / "ship").iterdir() if p.name not in measured and p.is_file()
    } == {k: v for k, v in shipped.items() if k not in measured and k != "training_best"}
    assert "sa_lh_flat_s0" in (tmp_path / "ship" / "timings.csv").read_text()
    # Every grid's cells were timed where they were walked: the evaluation's wall time is their sum.
    assert read_timings(tmp_path / "a" / "timings.csv")["evaluation"] > 0
    # Which code trained each run is recorded beside it, once, by the campaign that trained it.
    provenance = read_provenance(tmp_path / "ship" / "provenance.csv")
    assert set(provenance) == {"sa_lh_flat_s0", "sa_lh_flat_speed0.3_s0"}
    assert {row["code"] for row in provenance.values()} == {code_version()}
    assert {row["cma_es_blas"] for row in provenance.values()} == {"OpenBLAS Prescott"}
    assert {"sa_lh_flat_s0.selection.csv", "training_best"} <= set(shipped)
    assert (tmp_path / "a" / "evaluation" / "speed1" / "results.csv").read_text() == (
        tmp_path / "b" / "evaluation" / "speed1" / "results.csv"
    ).read_text()


@pytest.mark.slow
def test_findings_writes_replays_a_computed_discussion_and_commands_that_rebuild_them(tmp_path, capsys):
    import shlex

    from hexdrake.commands.findings import main as findings_main

    evaluation = tmp_path / "evaluation"
    code, err = _run_evaluate(
        [
            "--policies",
            "sa",
            "--terrains",
            "flat",
            "bumps",
            "--seeds",
            "2",
            "--evals",
            "1",
            "--seconds",
            "1",
            "--workers",
            "1",
            "--speed-sweep",
            "--no-plots",
            "--out",
            str(evaluation),
        ],
        capsys,
    )
    assert code == 0, err
    report = tmp_path / "report.md"
    assert (
        findings_main(["--evaluation", str(evaluation), "--replays", str(tmp_path / "replays"), "--out", str(report)])
        == 0
    )
    text = report.read_text()
    # The discussion reads the computed numbers: SA's retention on bumps is in it, as the tables have it.
    rows = read_results_csv(evaluation / "results.csv")
    summary = summarize(rows)
    kept = summary["sa", "bumps", 1.0]["summary"]["D"].mean / summary["sa", "flat", 1.0]["summary"]["D"].mean
    assert f"**How rough the terrains are.** SA keeps {100 * kept:.0f} % of its flat-ground D on bumps" in text
    replays = sorted((tmp_path / "replays").glob("*.html"))
    assert [p.name.split("_")[0] for p in replays] == ["failure", "success"]
    assert all("meshcat" in p.read_text()[:200_000].lower() for p in replays)
    # The command printed after a replay rebuilds it.
    line = next(x for x in text.splitlines() if x.startswith("- success:"))
    command = shlex.split(line[line.index("(`") + 2 : line.rindex("`)")])
    assert command[:3] == ["python", "-m", "hexdrake.walk"] and "--record" in command
    rebuilt = tmp_path / "rebuilt.html"
    command[command.index("--record") + 1] = str(rebuilt)
    run = subprocess.run([sys.executable, *command[1:]], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert rebuilt.stat().st_size > 100_000
    (rebuild,) = [x for x in text.splitlines() if x.startswith("python -m hexdrake.findings ")]
    assert f"--replays {(tmp_path / 'replays').as_posix()}" in rebuild
    assert rebuild.endswith(f"--out {report.as_posix()}")
    # The Regenerate section's evaluate command reproduces the grid.
    (regenerate,) = [x for x in text.splitlines() if x.startswith("python -m hexdrake.evaluate ")]
    args = shlex.split(regenerate)[3:]
    args[args.index("--out") + 1] = str(tmp_path / "again")
    code, err = _run_evaluate([*args, "--workers", "1", "--no-plots"], capsys)
    assert code == 0, err
    assert [r["D"] for r in read_results_csv(tmp_path / "again" / "results.csv")] == [
        r["D"] for r in read_results_csv(evaluation / "results.csv")
    ]


#: Attributes one short episode of each shipped SA cell in a pool of one whose worker retires after two, then the
#: same rows in this process; prints both as JSON lines.
_ATTRIBUTE_WITH_RETIRING_WORKERS = """
import json, sys
from hexdrake.experiment.attribution import attribution_rows
from hexdrake.experiment.results import read_results_csv
if __name__ == "__main__":
    rows = {}
    for r in read_results_csv(sys.argv[1]):
        if r["policy"] == "sa" and r["group"] == "grid":
            rows.setdefault(r["terrain"], dict(r, seconds=0.5))
    rows = list(rows.values())
    for share in (2, len(rows)):
        split = attribution_rows(rows, workers=1, diagrams_per_worker=share)
        print(json.dumps([[a["terrain"], a["torso_travel"]] for a in split]))
"""


@pytest.mark.slow
def test_the_attribution_goes_on_when_its_workers_retire_and_keeps_the_order_of_its_rows():
    # Five episodes, a worker retiring after two: the pool must replace it twice (ProcessPoolExecutor's
    # max_tasks_per_child waits forever here on Python 3.11). The timeout turns such a hang into a failure.
    run = subprocess.run(
        [sys.executable, "-c", _ATTRIBUTE_WITH_RETIRING_WORKERS, str(ROOT / "docs" / "results" / "results_speed1.csv")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    pooled, in_process = (json.loads(line) for line in run.stdout.strip().splitlines())
    assert [t for t, _ in pooled] == ["flat", "bumps", "big_bumps", "rocks", "stairs"]
    assert pooled == in_process
    assert len({travel for _, travel in pooled}) == 5  # five episodes, not one repeated


@pytest.mark.slow
def test_the_attribution_re_simulates_the_evaluated_episode_and_splits_its_travel(tmp_path, capsys):
    from hexdrake.commands.attribute import main as attribute_main
    from hexdrake.experiment.attribution import read_attribution_csv

    evaluation = tmp_path / "evaluation"
    code, err = _run_evaluate(
        [
            "--policies",
            "sa",
            "--terrains",
            "rocks",
            "--seeds",
            "2",
            "--evals",
            "2",
            "--seconds",
            "3",
            "--workers",
            "1",
            "--speed-sweep",
            "--no-plots",
            "--out",
            str(evaluation),
        ],
        capsys,
    )
    assert code == 0, err
    assert (
        attribute_main(
            [
                "--evaluation",
                str(evaluation),
                "--terrain-seeds",
                "2",
                "--workers",
                "2",
                "--out",
                str(tmp_path / "attribution.csv"),
            ]
        )
        == 0
    )
    rows = read_results_csv(evaluation / "results.csv")
    split = read_attribution_csv(tmp_path / "attribution.csv")
    assert len(split) == 2  # the first noise seed of each of the two terrains
    for s in split:
        (row,) = [r for r in rows if (r["terrain_seed"], r["noise_seed"]) == (s["terrain_seed"], s["noise_seed"])]
        # The same episode: its distance is the evaluator's (first to last sample, one sample short of the end).
        assert s["torso_travel"] == pytest.approx(row["distance"], abs=0.004)
        assert 0 < s["plan_advance"] <= s["plan_cap"] + 1e-9  # the plan never outruns torso_speed x seconds
        assert s["stances"] > 0 and s["slip_per_stance"] > 0
    # Two rocks terrains: two different walks.
    assert split[0]["torso_travel"] != split[1]["torso_travel"]


@pytest.mark.slow
def test_the_ppo_part_trains_evaluates_and_reports_ppo_beside_cma_es(tmp_path):
    pytest.importorskip("stable_baselines3")
    out, ship = tmp_path / "campaign", tmp_path / "ship"
    common = [
        "--budget",
        "small",
        "--terrains",
        "flat",
        "--workers",
        "2",
        "--no-plots",
        "--out",
        str(out),
        "--ship",
        str(ship),
    ]
    assert experiment_main([*common, "--policies", "sa", "lsa", "lua"]) == 0
    assert (
        experiment_main(
            ["--budget", "small", "--workers", "2", "--out", str(out), "--ship", str(ship), "--part", "ppo"]
        )
        == 0
    )
    for policy in ("ppo_lua", "ppo_lsa"):
        stored = load_parameters(ship / f"{policy}_flat_s0.npz", policy=policy)
        assert stored["theta"].size == policy_parameter_count(policy, WalkConfig().network)
        log = (ship / f"{policy}_flat_s0.ppo_log.csv").read_text().splitlines()
        assert len(log) == 1 + 2  # 5.12 simulated s in updates of 2 x 64 steps of 20 ms
    rows = read_results_csv(out / "evaluation" / "ppo" / "results.csv")
    assert {r["policy"] for r in rows} == {"ppo_lua", "ppo_lsa"} and all(not r["error"] for r in rows)
    text = (out / "results.md").read_text()
    section = text[text.index("## PPO against CMA-ES") :]
    summary = summarize(rows)
    D = summary["ppo_lsa", "flat", 1.0]["summary"]["D"].mean
    # Each side's simulated training experience beside its held-out D: PPO's 5.12 s, CMA-ES's LSA 2 x 4 x 2 s
    # candidates plus its selection's 2 x 1 x 2 s re-scoring.
    assert f"| flat | ppo_lsa | 5.12 | {D * 1000:.4g} (1 run) |" in section
    assert "| flat | lsa | 20 | " in section
    assert "| ppo_lsa_flat_s0 | 5.12 | 2 |" in section
    curves = (out / "evaluation" / "speed1" / "learning_curves.csv").read_text().splitlines()
    trainers = {line.split(",")[3] for line in curves[1:]}
    assert trainers == {"cma_es", "ppo"}
    # Finished PPO runs are not trained again.
    before = (ship / "ppo_lsa_flat_s0.npz").read_bytes()
    assert (
        experiment_main(
            ["--budget", "small", "--workers", "2", "--out", str(out), "--ship", str(ship), "--part", "ppo"]
        )
        == 0
    )
    assert (ship / "ppo_lsa_flat_s0.npz").read_bytes() == before


def test_a_shipped_policy_counts_as_trained_when_only_another_terrains_physics_changed(tmp_path):
    from hexdrake.experiment.campaign import Budget, Job, shipped_result, train_config

    budget = Budget(search_seeds=[0], selection=dataclasses.replace(Budget().selection, candidates=0))
    job = Job("sa_lh", "flat", 1.0, 0)
    config = train_config(job, budget, workers=2)

    def ship_with(physics_changes: dict) -> Path:
        ship = tmp_path / f"ship{len(list(tmp_path.iterdir()))}"
        ship.mkdir()
        walk = dataclasses.replace(config.walk, physics=dataclasses.replace(config.walk.physics, **physics_changes))
        stored = dataclasses.replace(config, walk=walk, workers=1)
        theta = np.zeros(policy_parameter_count("sa_lh", config.walk.network))
        save_parameters(ship / f"{job.name}.npz", theta, "sa_lh", dump_yaml(stored))
        rows = ["generation,a,b,c,d,best"] + [f"{g},0,0,0,0,0.001" for g in range(config.generations)]
        (ship / f"{job.name}.log.csv").write_text("\n".join(rows) + "\n")
        return ship

    physics = config.walk.physics
    assert shipped_result(job, config, ship_with({}))
    other_step = {**physics.terrain_time_steps, "stairs": physics.terrain_time_steps["stairs"] / 2}
    assert shipped_result(job, config, ship_with({"terrain_time_steps": other_step}))
    assert shipped_result(job, config, ship_with({"terrain_contact_approximations": {}}))
    # The step flat ground walks (the default step) is the training's own: a file trained at another is not this one.
    assert not shipped_result(job, config, ship_with({"time_step": physics.time_step / 2}))
    assert not shipped_result(
        job, config, ship_with({"terrain_time_steps": {**physics.terrain_time_steps, "flat": physics.time_step / 2}})
    )


def test_a_shipped_policy_that_records_no_start_trained_from_the_level_start(tmp_path):
    """A file whose stored walk has no `start` walked from the level start: current on flat ground (both starts are
    one state there), not on the bumps (where the level start buries feet)."""
    from hexdrake.experiment.campaign import Budget, Job, shipped_result, train_config

    budget = Budget(search_seeds=[0], selection=dataclasses.replace(Budget().selection, candidates=0))
    for terrain, current in (("flat", True), ("bumps", False)):
        job = Job("sa_lh", terrain, 1.0, 0)
        config = train_config(job, budget, workers=2)
        ship = tmp_path / terrain
        ship.mkdir()
        stored = to_plain(dataclasses.replace(config, workers=1))  # whatever start it has, none is recorded
        del stored["walk"]["start"]
        theta = np.zeros(policy_parameter_count("sa_lh", config.walk.network))
        save_parameters(ship / f"{job.name}.npz", theta, "sa_lh", dump_yaml(stored))
        rows = ["generation,a,b,c,d,best"] + [f"{g},0,0,0,0,0.001" for g in range(config.generations)]
        (ship / f"{job.name}.log.csv").write_text("\n".join(rows) + "\n")
        on_terrain = dataclasses.replace(config, walk=dataclasses.replace(config.walk, start="on_terrain"))
        assert shipped_result(job, on_terrain, ship) is current, terrain
        level = dataclasses.replace(config, walk=dataclasses.replace(config.walk, start="level"))
        assert shipped_result(job, level, ship), terrain  # what the file was trained with


def test_provenance_keeps_one_row_per_run_and_refuses_another_file(tmp_path):
    path = tmp_path / "provenance.csv"
    record_provenance(path, "lsa_flat_s1", {"code": "abc", "networks": "n", "cma_es_blas": "b"})
    record_provenance(path, "lsa_flat_s0", {"code": "abc", "networks": "n", "cma_es_blas": "b"})
    record_provenance(path, "lsa_flat_s1", {"code": "def", "networks": "n", "cma_es_blas": "b"})
    rows = read_provenance(path)
    assert list(rows) == ["lsa_flat_s0", "lsa_flat_s1"] and rows["lsa_flat_s1"]["code"] == "def"
    (tmp_path / "other.csv").write_text("part,wall_seconds\nx,1\n")
    with pytest.raises(ValueError, match="not a provenance.csv"):
        read_provenance(tmp_path / "other.csv")


def test_the_report_groups_the_evaluated_runs_by_the_arithmetic_that_trained_them_and_names_their_commits(tmp_path):
    from hexdrake.report.studies import provenance_markdown

    fixed = {"networks": "fixed-order loops", "cma_es_blas": "OpenBLAS Prescott"}
    for run, code in ((0, "abc1234"), (1, "def5678"), (2, "abc1234")):
        record_provenance(tmp_path / "provenance.csv", f"lsa_flat_s{run}", {"code": code, **fixed})
    summary = {
        ("lsa", "flat", 1.0): {"runs": {0: {}, 1: {}, 2: {}, 3: {}}},  # run 3 has no row
        ("sa", "flat", 1.0): {"runs": {-1: {}}},  # nothing trained
    }
    rows = provenance_markdown(tmp_path, summary).splitlines()
    assert rows[2] == "| fixed-order loops | OpenBLAS Prescott | 3 | abc1234, def5678 | lsa_flat 3 |"
    assert rows[3] == "| not recorded | not recorded | 1 | not recorded | lsa_flat 1 |"
    assert len(rows) == 4


def test_a_run_names_the_commit_that_last_changed_the_code_not_one_that_added_policies(tmp_path):
    def git(*args):
        return subprocess.run(["git", "-C", str(tmp_path), *args], capture_output=True, text=True, check=True).stdout

    git("init", "-q")
    git("config", "user.email", "t@example.org")
    git("config", "user.name", "t")
    (tmp_path / "hexdrake").mkdir()
    (tmp_path / "hexdrake" / "step.py").write_text("GAIN = 1\n")
    git("add", "-A")
    git("commit", "-q", "-m", "code")
    code_commit = git("rev-parse", "--short", "HEAD").strip()
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "lsa_flat_s0.npz").write_bytes(b"trained")
    git("add", "-A")
    git("commit", "-q", "-m", "a trained policy")
    assert git("rev-parse", "--short", "HEAD").strip() != code_commit
    assert code_version(tmp_path) == code_commit
    (tmp_path / "models" / "lsa_flat_s1.npz").write_bytes(b"not yet committed")
    assert code_version(tmp_path) == code_commit  # files beside the code leave it as it was
    (tmp_path / "hexdrake" / "step.py").write_text("GAIN = 2\n")
    assert code_version(tmp_path) == code_commit + "+changes"


def test_the_walks_of_one_engine_only_are_picked_in_pairs_one_per_policy():
    from hexdrake.report.replays import one_engine_walks_markdown, pick_one_engine_walks

    def row(policy, seed, distance, physics, search_seed=0, group="grid", noise_seed=94000, command="walk"):
        return {
            "policy": policy,
            "terrain": "bumps",
            "speed": 1.0,
            "search_seed": search_seed,
            "terrain_seed": seed,
            "noise_seed": noise_seed,
            "command": f"{command} --physics {physics}",
            "distance": distance,
            "physics": physics,
            "group": group,
            "error": "",
        }

    drake = [
        row("lsa", 1000, 0.40, "drake"),
        row("lsa", 1001, 0.30, "drake"),
        row("lua", 1000, 0.02, "drake"),
        row("sa", 1000, 0.35, "drake", -1),
        row("lsa", 1002, 0.5, "drake", group="best"),
    ]
    bullet = [
        row("lsa", 1000, 0.05, "bullet"),
        row("lsa", 1001, 0.01, "bullet"),  # lost in Bullet: 12 % and 3 %
        row("lua", 1000, 0.30, "bullet"),  # a walk in Bullet only
        row("sa", 1000, 0.20, "bullet", -1),  # kept 57 %: both engines walk
        row("lsa", 1002, 0.0, "bullet", group="best"),
    ]  # not a grid episode
    pairs = pick_one_engine_walks(drake, {"bullet": bullet})
    assert [(a["policy"], a["terrain_seed"], b["physics"]) for a, b in pairs] == [
        ("lsa", 1000, "bullet"),
        ("lua", 1000, "bullet"),
    ]
    assert all(a["physics"] == "drake" for a, _ in pairs)
    assert pick_one_engine_walks(drake, {"bullet": bullet}, per_engine=1) == pairs[:1]
    assert pick_one_engine_walks(drake, {"bullet": [row("sa", 1000, 0.2, "bullet", -1)]}) == []
    # Only the same episode pairs: another observation-noise draw of that terrain seed is another walk.
    assert pick_one_engine_walks(drake, {"bullet": [row("lua", 1000, 0.30, "bullet", noise_seed=94001)]}) == []
    # The transfer section lists each pair with the commands that record both replays.
    listed = one_engine_walks_markdown(pairs)
    assert "- lsa on bumps, run s0, terrain seed 1000: drake 0.400 m, bullet 0.050 m" in listed
    assert "`walk --physics bullet --record runs/replays/one_engine_bullet_lua_bumps_s0_seed1000.html`" in listed
    assert listed.count("--record ") == 4
    assert one_engine_walks_markdown([]).startswith("No walk of these grids exists in one engine only")
