"""results.md: the Chapter-3 report assembled from the files the campaign writes (`python -m hexdrake.findings`).

Every number in it is computed here from those files: the evaluations' results.csv
(hexdrake.experiment.grid), the shipped policies' log.csv / selection.csv / .npz, the
attribution.csv of hexdrake.experiment.attribution and the terrains themselves
(hexdrake.world.relief); tests/test_results.py regenerates the committed report and
compares it with docs/results.md.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

from hexdrake.common.files import atomic_write_text, read_bounded
from hexdrake.common.seeds import EVALUATION_BASE
from hexdrake.experiment.attribution import read_attribution_csv
from hexdrake.experiment.courses import read_course_csv
from hexdrake.experiment.grid import NO_TRAINING, EvaluationConfig
from hexdrake.experiment.results import read_results_csv
from hexdrake.learning.shipping import parse_policy_file_name
from hexdrake.report.claims import Check
from hexdrake.report.conclusions import (
    declaration_markdown,
    judge_primary,
    pooling_markdown,
    power_markdown,
    training_speed_markdown,
    verdicts_markdown,
)
from hexdrake.report.conclusions import discussion_markdown as primary_paragraphs
from hexdrake.report.courses import COURSE_FIGURE, courses_command, courses_markdown
from hexdrake.report.curves import learning_curves, write_curves_csv, write_curves_plot
from hexdrake.report.ppo import ppo_markdown
from hexdrake.report.primary import Claim, primary_claims
from hexdrake.report.replays import (
    one_engine_walks_markdown,
    pick_one_engine_walks,
    record_one_engine_walks,
    record_replays,
    replays_markdown,
)
from hexdrake.report.secondary import comparisons_markdown, judge_claims, secondary_claims, secondary_markdown
from hexdrake.report.studies import (
    attribution_markdown,
    discussion_markdown,
    learning_markdown,
    provenance_markdown,
    retention_markdown,
    selection_markdown,
    selection_rows,
    sensitivity_markdown,
)
from hexdrake.report.summary import summarize
from hexdrake.report.tables import PLOT_NAMES, tables_markdown
from hexdrake.report.transfer import (
    TRAINED_IN,
    TRANSFER_FIGURE,
    merge_grids,
    transfer_figure,
    transfer_grid_names,
    transfer_markdown,
)
from hexdrake.world.relief import relief_markdown


def evaluation_config_of(rows: list[dict]) -> EvaluationConfig:
    """The EvaluationConfig a results.csv was made with (its grid rows' policies, terrains, seeds, ...)."""
    grid = [r for r in rows if r["group"] == "grid"]
    seeds = sorted({r["terrain_seed"] for r in grid})
    cells = {(r["policy"], r["terrain"], r["search_seed"], r["terrain_seed"]) for r in grid}
    evals = max(
        sum(1 for r in grid if (r["policy"], r["terrain"], r["search_seed"], r["terrain_seed"]) == key) for key in cells
    )
    if seeds != list(range(EVALUATION_BASE, EVALUATION_BASE + len(seeds))):
        raise ValueError(f"results: terrain seeds {seeds} are not the held-out seeds from {EVALUATION_BASE}")
    search_seeds = sorted({r["search_seed"] for r in grid if r["search_seed"] != NO_TRAINING}) or [0]
    params = sorted({str(Path(r["params"]).parent) for r in grid if r["params"]})
    return EvaluationConfig(
        policies=list(dict.fromkeys(r["policy"] for r in grid)),
        terrains=list(dict.fromkeys(r["terrain"] for r in grid)),
        seeds=len(seeds),
        evals=evals,
        speed=grid[0]["speed"],
        seconds=grid[0]["seconds"],
        physics=grid[0]["physics"],
        search_seeds=search_seeds,
        params_dir=params[0] if len(params) == 1 else "models/policies",
        feedback=sensitivity_feedback(rows),
        speed_sweep=sorted({r["speed"] for r in rows if r["group"] == "speed_sweep"}),
    )


def evaluate_command(rows: list[dict], out: str) -> str:
    """The `python -m hexdrake.evaluate` command that reruns the evaluation `rows` came from."""
    config = evaluation_config_of(rows)
    parts = [
        "python -m hexdrake.evaluate",
        "--policies",
        *config.policies,
        "--terrains",
        *config.terrains,
        f"--seeds {config.seeds}",
        f"--evals {config.evals}",
        f"--speed {config.speed:g}",
        f"--seconds {config.seconds:g}",
        f"--physics {config.physics}",
        "--search-seeds",
        *(str(s) for s in config.search_seeds),
        f"--params-dir {config.params_dir}",
    ]
    if config.feedback != "registration":
        parts.append(f"--feedback {config.feedback}")
    parts += ["--speed-sweep", *(f"{v:g}" for v in config.speed_sweep), "--out", out]
    return " ".join(parts)


def design_text(rows: list[dict]) -> str:
    """ "R runs per cell, K held-out seeds" of an evaluation's grid rows."""
    grid = [r for r in rows if r["group"] == "grid"]
    runs = len({r["search_seed"] for r in grid if r["search_seed"] != NO_TRAINING})
    seeds = len({r["terrain_seed"] for r in grid})
    return f"{runs} run{'s' if runs != 1 else ''} per cell, {seeds} held-out seed{'s' if seeds != 1 else ''}"


#: The pilot directory's account of how its campaign differs from this one (its first paragraph goes into the
#: report beside the pilot's verdicts).
PILOT_README = "README.md"
MAX_PILOT_README = 100_000


def pilot_note(pilot: Path | None) -> str:
    """The first paragraph of the pilot directory's README.md (not its heading), on one line, ending in a full
    stop; "" without one."""
    path = pilot / PILOT_README if pilot is not None else None
    if path is None or not path.is_file():
        return ""
    text = read_bounded(path, "--pilot's README.md", MAX_PILOT_README).decode("utf-8", errors="replace")
    paragraphs = [p for p in text.split("\n\n") if p.strip()]
    first = next((p for p in paragraphs if not p.lstrip().startswith("#")), "")
    text = " ".join(first.split())
    return text if not text or text.endswith(".") else text + "."


def training_machines(policies_dir: Path, names: set[str]) -> list[str]:
    """The machines the trainings `names` ran on, as models/policies/README.md's rows record them."""
    readme = policies_dir / "README.md"
    machines: dict[str, None] = {}
    if readme.is_file():
        for line in readme.read_text().splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) >= 8 and cells[0].endswith(".npz") and cells[0][: -len(".npz")] in names:
                machines[cells[-1]] = None
    return list(machines)


def _evaluated_run(name: str, summary: dict) -> bool:
    """Whether the training `name` (a policy file stem) is one of the runs `summary` holds."""
    key = parse_policy_file_name(name)
    return key is not None and key[3] in summary.get(key[:3], {}).get("runs", {})


def sensitivity_feedback(rows: list[dict]) -> str:
    """The generator feedback a sensitivity grid ran with (its rerun commands name it)."""
    for row in rows:
        if "--feedback " in row["command"]:
            return row["command"].split("--feedback ", 1)[1].split()[0]
    return "registration"


def tables_from_rows(rows: list[dict]) -> str:
    """tables.md's text, recomputed from the episode rows of one evaluation."""
    return tables_markdown(summarize(rows), evaluation_config_of(rows))


def write_report(
    out: Path,
    slow: EvaluationConfig | None,
    timings: dict[str, float] | None = None,
    policies_dir: Path | None = None,
    sensitivity: Path | None = None,
) -> Path:
    """results.md from the directories under `out` (hexdrake.experiment.campaign's layout; the PPO section when
    the campaign's PPO part has written its evaluation and learning curves)."""
    slow_dir = out / "evaluation" / f"speed{slow.speed:g}" if slow is not None else None
    best_dir = out / "evaluation" / "training_best"
    attribution = out / "attribution.csv"
    ppo = out / "evaluation" / "ppo"
    return write_findings(
        out / "evaluation" / "speed1",
        slow_dir,
        out / "results.md",
        timings,
        timings_file=out / "timings.csv",
        policies_dir=policies_dir,
        training_best=best_dir if (best_dir / "results.csv").is_file() else None,
        attribution=attribution if attribution.is_file() else None,
        sensitivity=sensitivity,
        ppo=ppo if (ppo / "results.csv").is_file() else None,
    )


def _check_inputs_belong_together(
    rows: list[dict], slow_rows: list[dict], attribution_rows: list[dict], speed: float
) -> None:
    """Refuses (ValueError) a slow evaluation walked at the main one's speed, and an attribution of episodes the
    evaluation does not hold."""
    if slow_rows and any(r["speed"] == speed for r in slow_rows if r["group"] == "grid"):
        raise ValueError(
            f"--slow: its episodes were walked at speed {speed:g}, the --evaluation's; expected the "
            "slow evaluation (Table 3.1: speed 0.3)"
        )
    keys = ("policy", "terrain", "speed", "search_seed", "terrain_seed", "noise_seed", "seconds")
    episodes = {tuple(r[k] for k in keys) for r in rows if r["group"] == "grid"}
    foreign = [a for a in attribution_rows if tuple(a[k] for k in keys) not in episodes]
    if foreign:
        example = ", ".join(f"{k} {foreign[0][k]}" for k in keys)
        raise ValueError(
            f"--attribution: {len(foreign)} of its {len(attribution_rows)} episodes are not in the "
            f"--evaluation's results (e.g. {example}); attribute that evaluation"
        )


def write_findings(
    speed1: Path,
    slow_dir: Path | None,
    report: Path,
    timings: dict[str, float] | None = None,
    figures: Path | None = None,
    replays: Path | None = None,
    timings_file: Path | None = None,
    policies_dir: Path | None = None,
    training_best: Path | None = None,
    attribution: Path | None = None,
    sensitivity: Path | None = None,
    ppo: Path | None = None,
    pilot: Path | None = None,
    transfer: Mapping[str, Sequence[Path]] | None = None,
    courses: Path | None = None,
) -> Path:
    """The report at `report` (module docstring); plots and the files it reads copied to `figures`. `pilot`: a
    directory with an earlier campaign's results_speed*.csv, whose verdicts are shown beside these and whose run
    spread the power table uses. `transfer`: engine -> evaluation directories of the same grids walked in that engine
    (the transfer matrix, hexdrake.report.transfer: the Chapter-3 grid's first, then PPO's, whose Drake reference is
    `ppo`). `courses`: the directory of `python -m hexdrake.courses` (the
    mixed-course section, hexdrake.report.courses)."""
    rows = read_results_csv(speed1 / "results.csv")
    slow_rows = read_results_csv(slow_dir / "results.csv") if slow_dir is not None else []
    best_rows = read_results_csv(training_best / "results.csv") if training_best is not None else []
    sensitivity_rows = read_results_csv(sensitivity / "results.csv") if sensitivity is not None else []
    ppo_rows = read_results_csv(ppo / "results.csv") if ppo is not None else []
    # Every episode of a policy trained in Drake: PPO's policies are walked in their own grid.
    trained_rows = rows + ppo_rows
    transfer_grids = {
        engine: [read_results_csv(directory / "results.csv") for directory in directories]
        for engine, directories in (transfer or {}).items()
    }
    transfer_names = {engine: transfer_grid_names(engine, grids) for engine, grids in transfer_grids.items()}
    transfer_rows = {engine: merge_grids(engine, grids) for engine, grids in transfer_grids.items()}
    attribution_rows = read_attribution_csv(attribution) if attribution is not None else []
    course_rows = read_course_csv(courses / "results.csv") if courses is not None else []
    config = evaluation_config_of(rows)
    _check_inputs_belong_together(rows, slow_rows, attribution_rows, config.speed)
    policies_dir = policies_dir if policies_dir is not None else Path(config.params_dir)
    summary = summarize(rows + slow_rows)
    claims = primary_claims()
    primary = judge_primary(summary, policies_dir, claims)
    pilot_rows = (
        [r for path in sorted(pilot.glob("results_speed*.csv")) for r in read_results_csv(path)]
        if pilot is not None
        else []
    )
    pilot_summary = summarize(pilot_rows) if pilot_rows else None
    pilot_design = design_text(pilot_rows) if pilot_rows else ""
    pilot_verdicts = judge_primary(pilot_summary, policies_dir, claims) if pilot_summary else None
    secondary = secondary_claims(config.terrains, config.policies, bool(slow_rows))
    figure_dir = figures if figures is not None else speed1
    copied = {}
    if figures is not None:
        figures.mkdir(parents=True, exist_ok=True)
        for name in PLOT_NAMES:
            if (speed1 / name).is_file():
                shutil.copyfile(speed1 / name, figures / name)
        # The files the report is computed from, next to it (tests/test_results.py regenerates it from them).
        copied = {"results_speed1.csv": speed1 / "results.csv"}
        if slow_dir is not None:
            copied[f"results_speed{slow_rows[0]['speed']:g}.csv"] = slow_dir / "results.csv"
        if training_best is not None:
            copied["results_training_best.csv"] = training_best / "results.csv"
        if attribution is not None:
            copied["attribution.csv"] = attribution
        if sensitivity is not None:
            copied["results_sensitivity.csv"] = sensitivity / "results.csv"
        if ppo is not None:
            copied["results_ppo.csv"] = ppo / "results.csv"
        for engine, directories in (transfer or {}).items():
            for name, directory in zip(transfer_names[engine], directories):
                copied[f"results_{name}.csv"] = directory / "results.csv"
        if courses is not None:
            copied["results_courses.csv"] = courses / "results.csv"
            if (courses / COURSE_FIGURE).is_file():
                copied[COURSE_FIGURE] = courses / COURSE_FIGURE
        for name, source in copied.items():
            if source.resolve() != (figures / name).resolve():
                shutil.copyfile(source, figures / name)
    rel = Path(os.path.relpath(figure_dir.resolve(), report.parent.resolve()))
    episodes = (
        len(rows)
        + len(slow_rows)
        + len(best_rows)
        + len(sensitivity_rows)
        + len(ppo_rows)
        + sum(len(r) for r in transfer_rows.values())
        + len(course_rows)
    )
    parts = [
        "# Chapter 3 reproduced: results",
        "",
        f"Generated by `python -m hexdrake.findings` from {episodes} episodes (`results.csv` of each "
        "evaluation), the shipped policies' training logs and the attribution study; no number here is typed "
        "by hand. Regenerate: see the commands at the end.",
        "",
        "## The thesis's conclusions, declared before the data",
        "",
        "The primary family (hexdrake.report.primary): the conclusions of Chapter 5 and the summary "
        "statements of Chapters 3 and 4, each one claim as the thesis states it.",
        "",
        declaration_markdown(claims),
        "## Verdicts",
        "",
        verdicts_markdown(primary, pilot_verdicts, pilot_design, pilot_note(pilot) if pilot_rows else ""),
        "## Power: the runs each claim needs",
        "",
        power_markdown(
            claims,
            pilot_summary or summary,
            len(config.search_seeds),
            f"the pilot's runs ({pilot_design})" if pilot_summary else "these runs",
        ),
        "Run variance on the log scale per policy and metric, pooled across its cells where Bartlett's test "
        "does not reject equal variances (p >= 0.05; a cell whose runs all walk alike is not pooled):",
        "",
        pooling_markdown(summary),
    ]
    trainings = {k: v for k, v in (timings or {}).items() if _evaluated_run(k, summary)}
    if trainings:
        evaluation = (timings or {}).get("evaluation")
        machines = training_machines(policies_dir, set(trainings))
        parts += [
            "## Wall time",
            "",
            f"The {len(trainings)} trainings of the runs evaluated here: {sum(trainings.values()) / 60:.1f} min "
            f"on {' and '.join(machines) or 'the machines models/policies/README.md names'} "
            "(models/policies/README.md has each training's)"
            + (f"; the campaign's evaluation: {evaluation / 60:.1f} min." if evaluation else "."),
            "",
        ]
    provenance = provenance_markdown(policies_dir, summary)
    if provenance:
        parts += [
            "## Which code trained which run",
            "",
            "Every run is evaluated by the same code (the compiled step and the fixed-order network kernels, "
            "the defaults); the trainings ran the code `provenance.csv` beside the policies records "
            "(hexdrake.learning.provenance):",
            "",
            provenance,
        ]
    parts += [
        "## How rough the terrains are",
        "",
        "Relief of the walked corridor over the held-out seeds (hexdrake.world.relief):",
        "",
        relief_markdown(config.terrains, config.terrain_seeds()),
        "Each policy's D on a terrain as a fraction of its D on flat ground (retention):",
        "",
        retention_markdown(summary, config.policies, config.terrains),
    ]
    parts += ["## Tables", "", tables_markdown(summary, config)]
    if slow_rows:
        parts += [tables_markdown(summary, evaluation_config_of(slow_rows))]
    parts += ["## Plots", ""]
    for name, caption in (
        ("bars.png", "D, S_d and P_d per policy and terrain"),
        ("speed.png", "SA's speed characteristic on flat (Fig. 2.7)"),
        ("training.png", "training curves (Fig. 2.25)"),
    ):
        if (figure_dir / name).is_file():
            parts += [f"![{caption}]({(rel / name).as_posix()})", ""]
    parts += [
        "## Every comparison of the conclusions",
        "",
        "Ratios a / b of the thesis's numbers and of ours with the 95 % interval (log scale), the one-sided p "
        "in the claim's direction, the test and its replicates:",
        "",
        comparisons_markdown(primary),
        "## Secondary statements",
        "",
        "The other statements of the thesis's tables and their text (hexdrake.report.secondary), judged as "
        "a family of their own:",
        "",
        secondary_markdown(secondary, judge_claims(secondary, summary)),
    ]
    learning = learning_markdown(policies_dir, summary)
    speed = training_speed_markdown(summary, policies_dir)
    if learning or speed:
        parts += ["## Training claims of the conclusions", ""] + [text for text in (learning, speed) if text]
    best_summary = summarize(best_rows) if best_rows else None
    selection = selection_markdown(selection_rows(policies_dir, summary, best_summary))
    if selection:
        parts += [
            "## The winner's curse: best of training against the re-scored candidate",
            "",
            "Each run re-scored its best candidates on validation terrains and shipped the best re-score "
            "(models/configs/experiment.yaml, `selection`). D x 1000; held-out D over the held-out grid's "
            "terrains; LUA's training reward is its shaped reward, not D, so its curse columns compare unlike "
            "quantities"
            + (
                "; the best training candidate's held-out D from its own evaluation (`results_training_best.csv`)"
                if best_rows
                else ""
            )
            + ".",
            "",
            selection,
        ]
    if attribution_rows:
        parts += [
            "## What produces the distance",
            "",
            "Episodes of the grid re-simulated with probes (hexdrake.experiment.attribution): the torso's "
            "forward travel split into the plan's own advance, registration's pull toward the measured torso "
            "and the lag between them; stances completed and foot slip per stance.",
            "",
            attribution_markdown(attribution_rows),
        ]
    if sensitivity_rows:
        feedback = sensitivity_feedback(sensitivity_rows)
        sens_config = evaluation_config_of(sensitivity_rows)
        rechecked = [
            Claim(f"{p} vs sa on {t}", "", "", (Check("sensitivity", "", p, "sa", t, "D"),))
            for t in sens_config.terrains
            for p in ("sa_gp", "lsa")
            if p in sens_config.policies
        ]
        parts += [
            f"## Sensitivity: the learned gaits under `generator.feedback: {feedback}`",
            "",
            "SA+GP's and LSA's D against SA judged again with every run trained and evaluated under "
            f"`{feedback}` (stance feet from the measured joints; SA under it too), "
            f"{len(sens_config.search_seeds)} training run(s) per cell. Both columns apply Holm over these "
            f"{len(rechecked)} comparisons, so they compare like with like:",
            "",
            sensitivity_markdown(
                judge_claims(rechecked, summary), judge_claims(rechecked, summarize(sensitivity_rows)), feedback
            ),
        ]
    if ppo_rows:
        ppo_terrains = list(dict.fromkeys(r["terrain"] for r in ppo_rows if r["group"] == "grid"))
        # The curves come from the shipped runs' logs (CMA-ES's and PPO's), like the training claims.
        curve_rows = learning_curves(policies_dir, ["lua", "lsa", "ppo_lua", "ppo_lsa"], ppo_terrains)
        write_curves_csv(curve_rows, figure_dir / "learning_curves.csv")
        figure = write_curves_plot(curve_rows, figure_dir / "learning_curves.png")
        parts += [
            ppo_markdown(
                summarize(trained_rows),
                curve_rows,
                ppo_terrains,
                policies_dir,
                timings or {},
                (rel / "learning_curves.png").as_posix() if figure is not None else None,
                ppo_rows,
            )
        ]
    if transfer_rows:
        parts += [
            "## The policies in engines they were not trained in",
            "",
            "The held-out grid walked again in "
            + " and ".join(transfer_rows)
            + " with the files trained in Drake (hexdrake.report.transfer): "
            "D retained over the terrain seeds both walked, paired by training run, and the falls.",
            "",
            transfer_markdown({TRAINED_IN: trained_rows, **transfer_rows}),
            one_engine_walks_markdown(pick_one_engine_walks(trained_rows, transfer_rows)),
        ]
        if transfer_figure({TRAINED_IN: trained_rows, **transfer_rows}, figure_dir / TRANSFER_FIGURE) is not None:
            parts += [
                f"![Each cell's D retained in the other engines, with its 95 % interval]"
                f"({(rel / TRANSFER_FIGURE).as_posix()})",
                "",
            ]
    if course_rows:
        figure_exists = (figure_dir / COURSE_FIGURE).is_file()
        parts += [
            "## One robot on mixed courses: the trained policies switched on a terrain estimate",
            "",
            "The thesis's future work (Chapter 5): walk a course of the presets in a row, estimate the terrain "
            "from the heightmap and feed the networks the policy trained on it (hexdrake.world.course, "
            "hexdrake.world.terrain_estimator, hexdrake.control.switcher; hexdrake.report.courses).",
            "",
            courses_markdown(course_rows),
        ]
        # A blank line either way: the figure after a paragraph would be read as part of it.
        parts += [""]
        if figure_exists:
            parts += [
                f"![One held-out course: the estimate and the active policy along x]"
                f"({(rel / COURSE_FIGURE).as_posix()})",
                "",
            ]
    parts += [
        discussion_markdown(
            primary,
            primary_paragraphs(primary, claims),
            summary,
            config.terrains,
            attribution_rows,
            len(config.search_seeds),
        )
    ]
    if replays is not None:
        recorded = [(label, row, path) for label, (row, path) in record_replays(rows, replays).items()]
        if transfer_rows:
            recorded += record_one_engine_walks(trained_rows, transfer_rows, replays)
        parts += [replays_markdown(recorded, report)]
    parts += [
        regenerate_markdown(
            rows,
            slow_rows,
            best_rows,
            report,
            timings_file,
            figures,
            replays,
            attribution is not None,
            sensitivity_rows,
            ppo_rows,
            pilot,
            {engine: list(zip(transfer_names[engine], grids)) for engine, grids in transfer_grids.items()},
            course_rows,
        )
    ]
    atomic_write_text(report, "\n".join(parts).rstrip() + "\n")
    return report


def regenerate_markdown(
    rows: list[dict],
    slow_rows: list[dict],
    best_rows: list[dict],
    report: Path,
    timings_file: Path | None = None,
    figures: Path | None = None,
    replays: Path | None = None,
    attribution: bool = False,
    sensitivity_rows: list[dict] | None = None,
    ppo_rows: list[dict] | None = None,
    pilot: Path | None = None,
    transfer_grids: Mapping[str, list[tuple[str, list[dict]]]] | None = None,
    course_rows: list[dict] | None = None,
) -> str:
    """The commands that rebuild the report at `report`: the evaluations, the studies, then the report."""
    lines = [
        "## Regenerate",
        "",
        "From the shipped policies (every table must come out identical; "
        "tests/test_results.py regenerates the committed report from its files):",
        "",
        "```",
        evaluate_command(rows, "runs/evaluation/speed1"),
    ]
    findings = ["python -m hexdrake.findings --evaluation runs/evaluation/speed1"]
    if slow_rows:
        lines.append(evaluate_command(slow_rows, f"runs/evaluation/speed{slow_rows[0]['speed']:g}"))
        findings.append(f"--slow runs/evaluation/speed{slow_rows[0]['speed']:g}")
    if best_rows:
        lines.append(evaluate_command(best_rows, "runs/evaluation/training_best"))
        findings.append("--training-best runs/evaluation/training_best")
    if sensitivity_rows:
        feedback = sensitivity_feedback(sensitivity_rows)
        lines.append(evaluate_command(sensitivity_rows, f"runs/evaluation/{feedback}"))
        findings.append(f"--sensitivity runs/evaluation/{feedback}")
    if ppo_rows:
        lines.append(evaluate_command(ppo_rows, "runs/evaluation/ppo"))
        findings.append("--ppo runs/evaluation/ppo")
    for engine, grids in (transfer_grids or {}).items():
        for name, grid_rows in grids:
            lines.append(evaluate_command(grid_rows, f"runs/evaluation/{name}"))
            findings.append(f"--transfer {engine}=runs/evaluation/{name}")
    if course_rows:
        lines.append(courses_command(course_rows, "runs/courses"))
        findings.append("--courses runs/courses")
    if attribution:
        lines.append("python -m hexdrake.attribute --evaluation runs/evaluation/speed1 --out runs/attribution.csv")
        findings.append("--attribution runs/attribution.csv")
    for flag, path in (
        ("--pilot", pilot),
        ("--timings", timings_file),
        ("--figures", figures),
        ("--replays", replays),
        ("--out", report),
    ):
        if path is not None:
            findings.append(f"{flag} {path.as_posix()}")
    lines += [" ".join(findings), "```", ""]
    return "\n".join(lines)
