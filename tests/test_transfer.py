"""The transfer matrix: policies trained in Drake, walked in MuJoCo on the same held-out grid."""

from pathlib import Path

import numpy as np
import pytest

from hexdrake.experiment.evaluation import evaluate
from hexdrake.experiment.grid import EvaluationConfig
from hexdrake.experiment.results import read_results_csv, write_results_csv
from hexdrake.report.document import regenerate_markdown, write_findings
from hexdrake.report.transfer import (
    merge_grids,
    transfer_engine,
    transfer_figure,
    transfer_grid_names,
    transfer_markdown,
    transfer_table,
)

FILES = Path(__file__).resolve().parents[1] / "docs" / "results"


@pytest.mark.slow
def test_the_shipped_lsa_keeps_its_flat_ground_walk_in_mujoco_and_the_table_pairs_its_runs(tmp_path):
    pytest.importorskip("mujoco")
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
    assert lsa["falls"] == {"drake": 0, "mujoco": 0} and lsa["fall_episodes"] == 2
    text = transfer_markdown(grids)
    assert "| 0 / 0 of 2 |" in text  # the falls of the episodes both engines walked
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


def _walked_in(rows: list[dict], engine: str, scale: float) -> list[dict]:
    """The same episodes as if walked in `engine` with each distance scaled by `scale` (a constructed transfer grid;
    the report sums an episode's distance d and samples into D)."""
    return [
        r | {"physics": engine, "d": r["d"] * scale, "D": r["D"] * scale, "distance": r["distance"] * scale}
        for r in rows
    ]


def test_the_falls_of_each_engine_are_counted_over_the_episodes_every_engine_walked():
    lsa = [r for r in read_results_csv(FILES / "results_speed1.csv") if r["policy"] == "lsa" and r["terrain"] == "flat"]
    seeds = sorted({r["terrain_seed"] for r in lsa})
    assert len(seeds) >= 2, "the committed LSA cell on flat spans two or more terrain seeds"
    drake = [r | {"fell": int(r["terrain_seed"] == seeds[-1])} for r in lsa]  # falls on a seed Bullet never walks
    bullet = [
        r | {"physics": "bullet", "fell": int(r["search_seed"] == 0)} for r in lsa if r["terrain_seed"] != seeds[-1]
    ]
    entry = next(e for e in transfer_table({"drake": drake, "bullet": bullet}) if e["policy"] == "lsa")
    assert entry["fall_episodes"] == len(bullet)
    assert entry["falls"] == {"drake": 0, "bullet": sum(r["fell"] for r in bullet)}
    assert f"| 0 / {entry['falls']['bullet']} of {len(bullet)} |" in transfer_markdown(
        {"drake": drake, "bullet": bullet}
    )


def test_a_cell_no_other_engine_walked_is_named_under_the_table_not_given_an_empty_row():
    drake = [r for r in read_results_csv(FILES / "results_speed1.csv") if r["policy"] == "lsa"]
    ppo = [r for r in read_results_csv(FILES / "results_ppo.csv") if r["policy"] == "ppo_lsa"]
    terrains = sorted({r["terrain"] for r in ppo})
    text = transfer_markdown({"drake": drake + ppo, "bullet": _walked_in(drake, "bullet", 0.8)})
    assert "| lsa | flat |" in text
    assert "| ppo_lsa |" not in text
    assert (
        f"- Walked in drake only, so not in the table (no bullet grid holds them): ppo_lsa on {', '.join(terrains)}."
        in text
    )
    assert "Walked in drake only" not in transfer_markdown({"drake": drake, "bullet": _walked_in(drake, "bullet", 0.8)})


def test_ppo_policies_transfer_from_their_own_grid_against_their_drake_evaluation():
    drake = [r for r in read_results_csv(FILES / "results_speed1.csv") if r["policy"] == "lsa"]
    ppo = [r for r in read_results_csv(FILES / "results_ppo.csv") if r["policy"] == "ppo_lsa"]
    assert drake and ppo, "the committed evaluations hold LSA's and PPO's LSA's episodes"
    grids = [_walked_in(drake, "bullet", 0.8), _walked_in(ppo, "bullet", 0.5)]
    assert transfer_grid_names("bullet", grids) == ["transfer_bullet", "transfer_bullet_ppo"]
    assert {transfer_engine(f"results_{n}") for n in transfer_grid_names("bullet", grids)} == {"bullet"}
    table = transfer_table({"drake": drake + ppo, "bullet": merge_grids("bullet", grids)})
    retained = {(e["policy"], e["terrain"]): e["retained"]["bullet"].ratio for e in table if "bullet" in e["retained"]}
    assert {p for p, _ in retained} == {"lsa", "ppo_lsa"}
    assert all(v == pytest.approx(0.5 if p == "ppo_lsa" else 0.8) for (p, _), v in retained.items())
    # Each grid is rerun by its own command into its own directory, and named to findings once.
    text = regenerate_markdown(
        drake,
        [],
        [],
        Path("docs/results.md"),
        ppo_rows=ppo,
        transfer_grids={"bullet": list(zip(transfer_grid_names("bullet", grids), grids))},
    )
    assert "--physics bullet" in text and "--out runs/evaluation/transfer_bullet_ppo" in text
    assert (
        "--transfer bullet=runs/evaluation/transfer_bullet --transfer bullet=runs/evaluation/transfer_bullet_ppo"
        in text
    )
    with pytest.raises(ValueError, match="is in two of its grids"):
        merge_grids("bullet", [grids[1], grids[1]])
    with pytest.raises(ValueError, match="two grids of PPO's policies"):
        transfer_grid_names("bullet", [grids[0], grids[1], grids[1]])


@pytest.mark.slow
def test_the_report_walks_ppo_in_the_other_engine_against_its_own_drake_evaluation(tmp_path):
    drake = read_results_csv(FILES / "results_speed1.csv")
    ppo = read_results_csv(FILES / "results_ppo.csv")
    directories = {}
    ppo_in_bullet = _walked_in(ppo, "bullet", 0.5)
    # One PPO walk goes nowhere in Bullet: the walk exists in Drake only.
    lost = max(
        (k for k, r in enumerate(ppo_in_bullet) if r["group"] == "grid" and not r["error"]),
        key=lambda k: ppo[k]["distance"],
    )
    ppo_in_bullet[lost] = _walked_in([ppo[lost]], "bullet", 0.1)[0]
    for name, rows in (
        ("speed1", drake),
        ("ppo", ppo),
        ("transfer_bullet", _walked_in(drake, "bullet", 0.8)),
        ("transfer_bullet_ppo", ppo_in_bullet),
    ):
        directories[name] = tmp_path / "evaluation" / name
        directories[name].mkdir(parents=True)
        write_results_csv(rows, directories[name] / "results.csv")
    report = write_findings(
        directories["speed1"],
        None,
        tmp_path / "docs" / "results.md",
        figures=tmp_path / "docs" / "results",
        ppo=directories["ppo"],
        transfer={"bullet": [directories["transfer_bullet"], directories["transfer_bullet_ppo"]]},
    )
    section = report.read_text().split("## The policies in engines they were not trained in")[1].split("\n## ")[0]
    # Every cell of both families has its row, paired over each of its training runs.
    for rows in (ppo, [r for r in drake if r["policy"] == "lsa"]):
        for policy, terrain in {(r["policy"], r["terrain"]) for r in rows if r["group"] == "grid"}:
            runs = {
                r["search_seed"] for r in rows if (r["policy"], r["terrain"], r["group"]) == (policy, terrain, "grid")
            }
            assert f"| {policy} | {terrain} | training runs ({len(runs)}) |" in section
    listed = [line for line in section.splitlines() if line.startswith("- ") and ", terrain seed " in line]
    gone = ppo[lost]
    assert listed == [
        f"- {gone['policy']} on {gone['terrain']}, run s{gone['search_seed']}, terrain seed {gone['terrain_seed']}: "
        f"drake {gone['distance']:.3f} m, bullet {0.1 * gone['distance']:.3f} m"
    ]
    assert f"  - `{ppo_in_bullet[lost]['command']} --record runs/replays/one_engine_bullet_" in section
    for line in section.splitlines():
        if line.startswith(("| ppo_lsa |", "| lsa |")):
            retained = line.split("|")[5].strip()  # every pair scaled alike: the ratio, with no interval
            assert retained == ("0.50" if line.startswith("| ppo") else "0.80"), line
    copies = tmp_path / "docs" / "results"
    assert (copies / "results_transfer_bullet_ppo.csv").read_bytes() == (
        directories["transfer_bullet_ppo"] / "results.csv"
    ).read_bytes()
