"""docs/results.md is what the shipped policies do: it is regenerated from its files, and its episodes rerun."""

import hashlib
import json
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hexdrake.commands.evaluate import config_from_args, make_parser
from hexdrake.experiment.results import read_results_csv
from hexdrake.experiment.timings import read_timings
from hexdrake.report.document import design_text, evaluation_config_of, write_findings
from hexdrake.report.transfer import transfer_engine

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "docs" / "results.md"
FILES = ROOT / "docs" / "results"
GRIDS = (
    sorted(FILES.glob("results_speed*.csv"))
    + sorted(FILES.glob("results_training_best.csv"))
    + sorted(FILES.glob("results_sensitivity.csv"))
    + sorted(FILES.glob("results_ppo.csv"))
    + sorted(FILES.glob("results_transfer_*.csv"))
)
FINDINGS_COMMAND = "python -m hexdrake.findings "
#: An earlier, smaller campaign's evaluations, whose verdicts the report shows beside these (and whose run spread
#: its power table uses).
PILOT = FILES / "pilot"


def _regenerate(tmp_path: Path, pilot: Path | None = None) -> str:
    """The report written afresh by the report's own function from the committed files, in a scratch tree laid
    out as docs/ is (so its links come out the same)."""
    evaluations = {}
    for path in GRIDS:
        name = path.stem.removeprefix("results_")
        directory = tmp_path / "evaluation" / name
        directory.mkdir(parents=True)
        shutil.copyfile(path, directory / "results.csv")
        evaluations[name] = directory
    figures = tmp_path / "docs" / "results"
    figures.mkdir(parents=True)
    for png in FILES.glob("*.png"):
        shutil.copyfile(png, evaluations["speed1"] / png.name)
    slow = next((d for name, d in evaluations.items() if name.startswith("speed") and name != "speed1"), None)
    attribution = FILES / "attribution.csv"
    sensitivity = evaluations.get("sensitivity")
    timings = ROOT / "models" / "policies" / "timings.csv"
    report = write_findings(
        evaluations["speed1"],
        slow,
        tmp_path / "docs" / "results.md",
        read_timings(timings) if timings.is_file() else None,
        figures=figures,
        policies_dir=ROOT / "models" / "policies",
        training_best=evaluations.get("training_best"),
        attribution=attribution if attribution.is_file() else None,
        sensitivity=sensitivity,
        ppo=evaluations.get("ppo"),
        pilot=pilot or (PILOT if PILOT.is_dir() else None),
        transfer=_transfer_grids(evaluations) or None,
        courses=_courses_dir(tmp_path),
    )
    return report.read_text()


def _transfer_grids(evaluations: dict[str, Path]) -> dict[str, list[Path]]:
    """engine -> its transfer grids' directories, the Chapter-3 grid's (transfer_<engine>) first."""
    grids: dict[str, list[Path]] = {}
    for name in sorted(n for n in evaluations if n.startswith("transfer_")):
        grids.setdefault(transfer_engine(name), []).append(evaluations[name])
    return grids


def _courses_dir(tmp_path: Path) -> Path | None:
    """The committed course evaluation laid out as python -m hexdrake.courses wrote it, if there is one."""
    if not (FILES / "results_courses.csv").is_file():
        return None
    directory = tmp_path / "evaluation" / "courses"
    directory.mkdir(parents=True)
    shutil.copyfile(FILES / "results_courses.csv", directory / "results.csv")
    if (FILES / "course.png").is_file():
        shutil.copyfile(FILES / "course.png", directory / "course.png")
    return directory


def test_a_pilot_campaigns_verdicts_stand_beside_these(tmp_path):
    pilot = tmp_path / "pilot"
    pilot.mkdir()
    for path in FILES.glob("results_speed*.csv"):
        shutil.copyfile(path, pilot / path.name)
    # How the pilot differs is said beside its verdicts: its README's first paragraph, on one line.
    (pilot / "README.md").write_text("# The pilot\n\nIt started level,\non other bumps\n\nMore.\n")
    text = _regenerate(tmp_path / "report", pilot)
    verdicts = text[text.index("## Verdicts") : text.index("## Power")]
    header = next(line for line in verdicts.splitlines() if line.startswith("| # | claim |"))
    design = design_text(read_results_csv(FILES / "results_speed1.csv"))
    assert header.endswith(" pilot |")
    assert f"The pilot ({design}): " in verdicts and "It started level, on other bumps.\n" in verdicts
    # The power table reads the pilot's run spread, and says so.
    assert f"run spread on the log scale from the pilot's runs ({design})" in text
    # The same episodes as pilot and as the campaign: every claim's two verdicts agree.
    rows = [line.split(" | ") for line in verdicts.splitlines() if line.startswith("| P")]
    assert rows and all(row[2] == row[-1].rstrip(" |") for row in rows)


def test_the_committed_report_is_regenerated_word_for_word_from_its_files(tmp_path):
    assert GRIDS, "docs/results/results_*.csv (the report's episodes) are shipped with docs/results.md"
    got, want = _regenerate(tmp_path).splitlines(), REPORT.read_text().splitlines()
    # Only the findings command names the scratch paths this test wrote to.
    assert [x for x in got if not x.startswith(FINDINGS_COMMAND)] == [
        x for x in want if not x.startswith(FINDINGS_COMMAND)
    ]
    assert sum(x.startswith(FINDINGS_COMMAND) for x in want) == 1


def test_the_reports_evaluate_commands_rerun_the_grids_its_episodes_came_from():
    commands = [line for line in REPORT.read_text().splitlines() if line.startswith("python -m hexdrake.evaluate ")]
    assert len(commands) == len(GRIDS), "one evaluate command per shipped evaluation"
    parsed = [config_from_args(make_parser().parse_args(shlex.split(c)[3:])) for c in commands]
    for path in GRIDS:
        rows = read_results_csv(path)
        expected = evaluation_config_of(rows)
        # The transfer grids walk the same files at the same speed: the engine tells them apart.
        key = ("params_dir", "speed", "policies", "physics")
        matching = [got for got in parsed if all(getattr(got, k) == getattr(expected, k) for k in key)]
        assert len(matching) == 1, path.name
        assert {str(Path(r["params"]).parent) for r in rows if r["params"]} == {matching[0].params_dir}
        for name in (
            "policies",
            "terrains",
            "seeds",
            "evals",
            "speed",
            "seconds",
            "physics",
            "speed_sweep",
            "search_seeds",
            "feedback",
        ):
            assert getattr(matching[0], name) == getattr(expected, name), (path.name, name)


def test_every_figure_of_the_report_is_a_paragraph_of_its_own_that_links_a_committed_file():
    # Markdown reads an image line that follows text as part of that paragraph.
    lines = REPORT.read_text().splitlines()
    figures = [k for k, line in enumerate(lines) if line.startswith("![")]
    assert figures
    for k in figures:
        assert lines[k - 1] == "" and lines[k + 1] == "", lines[k]
        target = lines[k][lines[k].index("](") + 2 : -1]
        assert (REPORT.parent / target).is_file(), target


def test_every_policy_in_the_report_is_the_committed_file():
    for path in GRIDS:
        for row in read_results_csv(path):
            if row["params"]:
                shipped = ROOT / row["params"]
                assert shipped.is_file(), row["params"]
                assert hashlib.sha256(shipped.read_bytes()).hexdigest()[:16] == row["params_sha256"], row["params"]


@pytest.mark.slow
@pytest.mark.parametrize(
    "grid, policy",
    [
        ("results_speed1.csv", "sa"),
        ("results_speed1.csv", "lsa"),
        ("results_speed1.csv", "lua"),
        ("results_ppo.csv", "ppo_lsa"),
        ("results_ppo.csv", "ppo_lua"),
    ],
)
def test_an_episode_of_the_report_reruns_to_the_same_numbers(grid, policy):
    rows = [r for r in read_results_csv(FILES / grid) if r["policy"] == policy and r["group"] == "grid"]
    if not rows:
        pytest.skip(f"no {policy} episode in the report")
    row = min(rows, key=lambda r: (r["terrain"] != "bumps", r["search_seed"], r["terrain_seed"]))  # a fixed pick
    command = shlex.split(row["command"])
    assert command[:3] == ["python", "-m", "hexdrake.walk"]
    run = subprocess.run(
        [sys.executable, *command[1:], "--json"], capture_output=True, text=True, timeout=600, cwd=ROOT
    )
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout)
    for name in ("D", "S_d", "P_d", "distance"):
        assert f"{got[name]:.9g}" == f"{row[name]:.9g}", name


SHIPPED_PPO = sorted((ROOT / "models" / "policies").glob("ppo_*.npz"))
#: Walks a parameter file's training terrains through the walk command with torch and SB3 made unimportable.
_WALK_WITHOUT_TORCH = """
import json, sys
sys.modules["torch"] = sys.modules["stable_baselines3"] = None  # any import of them raises ImportError
from hexdrake.commands.walk import main
for seed in json.loads(sys.argv[2]):
    main([*json.loads(sys.argv[1]), "--seed", str(seed), "--json"])
"""


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED_PPO, ids=[p.stem for p in SHIPPED_PPO])
def test_a_shipped_ppo_policy_walks_its_recorded_evaluation_without_torch(path):
    # The file's recorded reward is D of its actor's mean action on its training terrains (noise seed 0).
    import numpy as np
    import yaml

    with np.load(path, allow_pickle=False) as stored:
        policy, reward, config = str(stored["policy"]), float(stored["reward"]), yaml.safe_load(str(stored["config"]))
    walk = config["walk"]
    arguments = [
        "--policy",
        policy,
        "--terrain",
        walk["terrain"],
        "--seconds",
        str(walk["seconds"]),
        "--params",
        str(path),
    ]
    run = subprocess.run(
        [sys.executable, "-c", _WALK_WITHOUT_TORCH, json.dumps(arguments), json.dumps(config["terrain_seeds"])],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    walked = [json.loads(line)["D"] for line in run.stdout.strip().splitlines()]
    assert len(walked) == len(config["terrain_seeds"])
    assert sum(walked) / len(walked) == pytest.approx(reward, rel=1e-9, abs=1e-12)


def test_a_rows_episode_is_rebuilt_with_its_physics_feedback_networks_and_file():
    from hexdrake.experiment.episodes import parameters_of_row, walk_of_row

    sensitivity = next(r for r in read_results_csv(FILES / "results_sensitivity.csv") if r["params"])
    assert walk_of_row(sensitivity).generator.feedback == "joint_fk_stance"
    ppo = next(r for r in read_results_csv(FILES / "results_ppo.csv") if r["policy"] == "ppo_lsa")
    assert walk_of_row(ppo).network.gp_decisions == "simultaneous"  # the networks PPO trained, not the defaults
    row = next(r for r in read_results_csv(FILES / "results_speed1.csv") if r["policy"] == "lsa")
    assert walk_of_row(dict(row, physics="bullet")).physics.engine == "bullet"
    assert parameters_of_row(row).size == 61
    with pytest.raises(ValueError, match="not the file the evaluation walked"):
        parameters_of_row(dict(row, params_sha256="0" * 16))
