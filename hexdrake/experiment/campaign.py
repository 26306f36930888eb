"""The Chapter-3 campaign (`python -m hexdrake.experiment`) -- train every learnable policy, evaluate, report.

    python -m hexdrake.experiment [--out DIR] [--budget small|full] [--workers K]
        [--config FILE.yaml] [--policies P ...] [--terrains T ...] [--ship DIR]

Trains each learnable policy (sa_gp, sa_th, sa_lh, lsa, lua) on each terrain at
generator speed 1.0, and on flat at speed 0.3 (Table 3.1; LUA once, having
no movement generator), with the chosen
budget of `--config` (default models/configs/experiment.yaml: generations and
population per policy -- CMA-ES's 4 + 3 ln(n) for n parameters, so LUA's 936
weights get a larger population and more generations than the structured
policies' 9-61 -- episode length, training terrain seeds); then evaluates every
policy (SA too) on held-out terrain seeds (hexdrake.experiment.grid) and writes the
report (hexdrake.report.secondary).

DIR/train/<name>/ is each training's run directory (hexdrake.learning.run: config,
log, checkpoint after every generation, the selection); DIR/policies/<name>.npz,
<name>.log.csv and <name>.selection.csv the finished policies, training_best/<name>.npz
each run's best training candidate (all also copied to --ship, e.g.
models/policies); DIR/evaluation/speed1, speed0.3 and training_best the evaluations,
DIR/attribution.csv the attribution study; DIR/results.md the report (with --ship, the evaluation reads the shipped
copies, so results.csv names those files). Rerunning the same command skips finished trainings
and resumes an interrupted one from its checkpoint (a kill loses at most the
generation in progress, and the result equals an uninterrupted campaign's); with
--ship, a training whose policy the ship directory already holds (trained with
the same config) counts as finished even if DIR was lost.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hexdrake.common.config import ConfigError, dump_yaml, to_plain
from hexdrake.common.files import (
    atomic_write_bytes,
    atomic_write_text,
    check_output_dir,
    load_parameters,
)
from hexdrake.common.limits import (
    MAX_EVALS,
    MAX_GENERATIONS,
    MAX_POPULATION,
    MAX_WORKERS,
    check_int,
    check_number,
    check_seeds,
)
from hexdrake.common.locks import writing_into
from hexdrake.common.seeds import EVALUATION_BASE, TRAINING
from hexdrake.control.movement import FEEDBACK
from hexdrake.experiment.attribution import attribution_rows, pick_rows, write_attribution_csv
from hexdrake.experiment.evaluation import Describer, evaluate
from hexdrake.experiment.grid import EvaluationConfig, grid_wall_seconds
from hexdrake.experiment.ppo_runs import (
    PPOBudget,
    ppo_config,
    ppo_plan,
    publish_ppo,
    run_ppo_training,
    shipped_ppo,
    training_seconds,
)
from hexdrake.experiment.results import read_results_csv
from hexdrake.experiment.timings import read_timings, write_timings
from hexdrake.learning.config import SelectionConfig, TrainConfig, trained_config
from hexdrake.learning.provenance import record_provenance, this_code
from hexdrake.learning.run import stored_config, train_run
from hexdrake.learning.rundir import differences
from hexdrake.learning.shipping import policy_file_name, ship_run, uses_generator
from hexdrake.learning.trainer import SELECTION_FILE
from hexdrake.scoring.reward import RewardConfig
from hexdrake.simulation.diagram import WalkConfig, as_walked
from hexdrake.world.terrain import PRESET_NAMES

LEARNABLE: tuple[str, ...] = ("sa_gp", "sa_th", "sa_lh", "lsa", "lua")


@dataclass(frozen=True)
class Reporting:
    """How a campaign describes its evaluations and writes its report: hexdrake.report provides both (its
    EvaluationFiles and write_report), and the commands hand them in, so that running the experiment never
    imports the report. `describer(plots)` makes an evaluation's Describer; `write_report(out, slow, timings,
    policies_dir, sensitivity)` writes DIR/results.md and returns its path."""

    describer: Callable[[bool], Describer]
    write_report: Callable[[Path, EvaluationConfig | None, dict[str, float], Path, Path | None], Path]


#: The budget file: models/configs/experiment.yaml of the checkout (an editable install), else of the working directory.
DEFAULT_CONFIG = next(
    (
        p
        for p in (
            Path(__file__).resolve().parents[2] / "models" / "configs" / "experiment.yaml",
            Path("models") / "configs" / "experiment.yaml",
        )
        if p.is_file()
    ),
    Path("models") / "configs" / "experiment.yaml",
)
SLOW_SPEED = 0.3  # Table 3.1
#: Which code trained each shipped run (hexdrake.learning.provenance), beside the policies.
PROVENANCE_FILE = "provenance.csv"
DEFAULT_FEEDBACK = "registration"  # GeneratorConfig's default


@dataclass
class PolicyBudget:
    generations: int = 10
    population: int = 10

    def __post_init__(self) -> None:
        check_int("generations", self.generations, 1, MAX_GENERATIONS)
        check_int("population", self.population, 2, MAX_POPULATION)


@dataclass
class EvaluationBudget:
    """The held-out grid (seeds x evals episodes of `seconds` per run), SA's speed sweep, the evaluation of each
    run's best training candidate (`training_best_evals` per held-out seed: the winner's curse) and the
    attribution study (the first `attribution_seeds` held-out terrains of every run; 0 skips it)."""

    seeds: int = 5
    evals: int = 2
    seconds: float = 10.0
    speed_sweep: list[float] = field(default_factory=lambda: [0.2, 0.4, 0.6, 0.8, 1.0, 1.2])
    training_best_evals: int = 1
    attribution_seeds: int = 2

    def __post_init__(self) -> None:
        check_int("evaluation.training_best_evals", self.training_best_evals, 0, MAX_EVALS)
        check_int("evaluation.attribution_seeds", self.attribution_seeds, 0, self.seeds)


@dataclass
class SensitivityBudget:
    """Trainings repeated with another `generator.feedback` (hexdrake.control.movement): `policies` on `terrains`
    at every search seed, shipped under <feedback>/ and evaluated with SA under the same feedback; none by
    default."""

    policies: list[str] = field(default_factory=list)
    terrains: list[str] = field(default_factory=list)
    feedback: str = "joint_fk_stance"

    def __post_init__(self) -> None:
        for policy in self.policies:
            if policy not in LEARNABLE or not uses_generator(policy):
                raise ValueError(
                    f"sensitivity.policies: {policy!r} is not a learnable policy with the movement "
                    f"generator; accepted values are {[p for p in LEARNABLE if uses_generator(p)]}"
                )
        for terrain in self.terrains:
            if terrain not in PRESET_NAMES:
                raise ValueError(
                    f"sensitivity.terrains: unknown terrain {terrain!r}; accepted values are {list(PRESET_NAMES)}"
                )
        if self.feedback not in FEEDBACK or self.feedback == DEFAULT_FEEDBACK:
            raise ValueError(
                f"sensitivity.feedback: {self.feedback!r} is not one of "
                f"{[f for f in FEEDBACK if f != DEFAULT_FEEDBACK]}"
            )


@dataclass
class Budget:
    """One budget: training settings shared by every policy, the per-policy loops, the evaluation.

    seconds: training episode length (s); terrain_seeds: training terrains per terrain kind (kept below the
    held-out seeds); evals: noise repetitions per training episode; search_seeds: the CMA-ES seeds, one training
    run each (the unit of replication); selection: which candidate each run ships (re-scoring its best);
    lua_reward: LUA's reward shaping (the thesis shaped LUA's reward; the structured policies learn from D);
    sensitivity: trainings repeated under another generator feedback (SensitivityBudget);
    ppo: the PPO comparison's trainings (hexdrake.experiment.ppo_runs.PPOBudget), run by `--part ppo`.
    """

    seconds: float = 6.0
    terrain_seeds: list[int] = field(default_factory=lambda: list(TRAINING))
    evals: int = 1
    search_seeds: list[int] = field(default_factory=lambda: [0])
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    sensitivity: SensitivityBudget = field(default_factory=SensitivityBudget)
    sa_gp: PolicyBudget = field(default_factory=PolicyBudget)
    sa_th: PolicyBudget = field(default_factory=PolicyBudget)
    sa_lh: PolicyBudget = field(default_factory=PolicyBudget)
    lsa: PolicyBudget = field(default_factory=PolicyBudget)
    lua: PolicyBudget = field(default_factory=PolicyBudget)
    lua_reward: RewardConfig = field(default_factory=RewardConfig)
    evaluation: EvaluationBudget = field(default_factory=EvaluationBudget)
    ppo: PPOBudget = field(default_factory=PPOBudget)

    def __post_init__(self) -> None:
        check_number("seconds", self.seconds, 0.0, 600.0, low_open=True)
        check_seeds("terrain_seeds", self.terrain_seeds)
        if any(s >= EVALUATION_BASE for s in self.terrain_seeds):
            raise ValueError(
                f"terrain_seeds: must stay below the held-out seeds ({EVALUATION_BASE} and up), "
                f"got {self.terrain_seeds}"
            )
        check_int("evals", self.evals, 1, MAX_EVALS)
        check_seeds("search_seeds", self.search_seeds)
        if not self.search_seeds or len(set(self.search_seeds)) != len(self.search_seeds):
            raise ValueError(f"search_seeds: give one or more distinct CMA-ES seeds, got {self.search_seeds}")

    def for_policy(self, policy: str) -> PolicyBudget:
        return getattr(self, policy)


@dataclass
class ExperimentConfig:
    small: Budget = field(default_factory=Budget)
    full: Budget = field(default_factory=Budget)


@dataclass(frozen=True)
class Job:
    policy: str
    terrain: str
    speed: float
    search_seed: int = 0
    feedback: str = DEFAULT_FEEDBACK

    @property
    def name(self) -> str:
        """The file name without suffix; a sensitivity training's sits in a folder named for its feedback."""
        stem = policy_file_name(self.policy, self.terrain, self.speed, self.search_seed)[: -len(".npz")]
        return stem if self.feedback == DEFAULT_FEEDBACK else f"{self.feedback}/{stem}"


def plan(
    policies: list[str],
    terrains: list[str],
    search_seeds: list[int] | None = None,
    sensitivity: SensitivityBudget | None = None,
) -> list[Job]:
    """The trainings, one per search seed (every cell at the first seed before any at the next, so a campaign
    cut short has whole replicates): every learnable policy on every terrain at speed 1, and on flat at
    SLOW_SPEED (LUA, which has no movement generator, once: the speed changes nothing for it); then the
    sensitivity trainings, if any."""
    learnable = [p for p in policies if p in LEARNABLE]
    jobs = []
    for seed in search_seeds or [0]:
        for t in terrains:
            jobs += [Job(p, t, 1.0, seed) for p in learnable]
            if t == "flat":  # Table 3.1 with Table 3.2: flat ground complete before the rough terrains
                jobs += [Job(p, "flat", SLOW_SPEED, seed) for p in learnable if uses_generator(p)]
    if sensitivity is not None:
        for seed in search_seeds or [0]:
            jobs += [
                Job(p, t, 1.0, seed, sensitivity.feedback)
                for t in sensitivity.terrains
                for p in sensitivity.policies
                if p in learnable and t in terrains
            ]
    return jobs


def train_config(job: Job, budget: Budget, workers: int) -> TrainConfig:
    walk = WalkConfig(policy=job.policy, terrain=job.terrain, seconds=budget.seconds)
    walk = dataclasses.replace(
        walk, generator=dataclasses.replace(walk.generator, speed=job.speed, feedback=job.feedback)
    )
    loops = budget.for_policy(job.policy)
    seeds, evals = list(budget.terrain_seeds), budget.evals
    selection = budget.selection
    if job.terrain == "flat":
        # Every seed is the same flat ground: as many episodes, told apart by their observation noise instead.
        seeds, evals = seeds[:1], evals * len(seeds)
        selection = dataclasses.replace(
            selection, terrain_seeds=selection.terrain_seeds[:1], evals=selection.evals * len(selection.terrain_seeds)
        )
    return TrainConfig(
        search_seed=job.search_seed,
        terrain_seeds=seeds,
        heldout_seeds=[EVALUATION_BASE],
        generations=loops.generations,
        population=loops.population,
        evals=evals,
        workers=workers,
        selection=selection,
        reward=budget.lua_reward if job.policy == "lua" else RewardConfig(),
        walk=walk,
    )


def _logged_generations(log: Path) -> int:
    """Generations a training's log.csv records (0 if there is none)."""
    return len(log.read_text().strip().splitlines()) - 1 if log.is_file() else 0


def finished(run_dir: Path, config: TrainConfig) -> bool:
    """Whether the run directory holds this training's finished result (its selection included)."""
    done = (run_dir / "best.npz").is_file() and _logged_generations(run_dir / "log.csv") >= config.generations
    return done and (not config.selection.candidates or (run_dir / SELECTION_FILE).is_file())


def _as_trained(config: TrainConfig) -> TrainConfig:
    """`config` with its walk as its episodes walk it (`as_walked` over the terrain seeds the training and its
    selection walk): a file trained on flat ground is this training's whatever the stairs' step has become since."""
    seeds = [*config.terrain_seeds, *config.selection.terrain_seeds]
    return dataclasses.replace(config, walk=as_walked(config.walk, seeds))


def shipped_result(job: Job, config: TrainConfig, ship: Path | None) -> bool:
    """Whether `ship` already holds this job's finished policy: its file was trained with this very config (all but
    the worker count, and with the physics its terrain walks: `_as_trained`) for all its generations. A campaign
    whose run directories were lost resumes from its ship."""
    if ship is None:
        return False
    npz, log = ship / f"{job.name}.npz", ship / f"{job.name}.log.csv"
    if not npz.is_file():
        return False
    try:
        stored = trained_config(npz, load_parameters(npz, policy=job.policy)["config"])
    except ValueError:
        return False
    same = _as_trained(dataclasses.replace(stored, workers=config.workers)) == _as_trained(config)
    selected = not config.selection.candidates or (ship / f"{job.name}.selection.csv").is_file()
    return same and selected and _logged_generations(log) >= config.generations


def run_training(
    job: Job,
    budget: Budget,
    out: Path,
    workers: int,
    ship: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> float:
    """Trains (or resumes, or skips) one job; returns the wall seconds spent. Raises on failure."""
    config = train_config(job, budget, workers)
    run_dir = out / "train" / job.name
    if (run_dir / "config.yaml").is_file():
        # A training of another budget (or of changed settings) is never taken for this one's; only more
        # generations (a budget that extends it) and another worker count may differ.
        stored = stored_config(run_dir, workers)
        conflicts = differences(stored, config, ignore=("workers", "generations"))
        if stored.generations > config.generations:
            conflicts.append(("generations", stored.generations, config.generations))
        if conflicts:
            name, was, asked = conflicts[0]
            raise ConfigError(
                f"{run_dir}: holds a training with {name} {was!r}, but this budget asks for "
                f"{asked!r}; give the campaign another --out"
            )
    if finished(run_dir, config):
        return 0.0
    if not (run_dir / "checkpoint.npz").is_file() and shipped_result(job, config, ship):
        assert ship is not None
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(run_dir / "best.npz", (ship / f"{job.name}.npz").read_bytes())
        atomic_write_bytes(run_dir / "log.csv", (ship / f"{job.name}.log.csv").read_bytes())
        if config.selection.candidates:
            atomic_write_bytes(run_dir / SELECTION_FILE, (ship / f"{job.name}.selection.csv").read_bytes())
        atomic_write_text(run_dir / "config.yaml", dump_yaml(config))
        return 0.0
    t0 = time.perf_counter()
    if (run_dir / "checkpoint.npz").is_file() or (run_dir / "config.yaml").is_file():  # resumed, maybe from 0
        train_run(stored_config(run_dir, workers), run_dir, resume=True, compare=False, progress=progress)
    else:
        train_run(config, run_dir, compare=False, progress=progress)
    return time.perf_counter() - t0


def run_campaign(
    budget: Budget,
    budget_name: str,
    out: Path,
    policies: list[str] | None = None,
    terrains: list[str] | None = None,
    workers: int = 2,
    ship: Path | None = None,
    plots: bool = True,
    progress: Callable[[str], None] | None = None,
    reporting: Reporting | None = None,
) -> Path | None:
    """Trains every job of `plan` (skipping finished ones, resuming interrupted ones), evaluates every policy on
    held-out seeds and writes the report; returns its path (`out`/results.md). See the module docstring."""
    say = progress if progress is not None else (lambda line: None)
    check_int("--workers", workers, 1, MAX_WORKERS)
    policies = policies or ["lua", "lsa", "sa", "sa_gp", "sa_th", "sa_lh"]
    terrains = terrains or list(PRESET_NAMES)
    evaluation = EvaluationConfig(
        policies=policies,
        terrains=terrains,
        seeds=budget.evaluation.seeds,
        evals=budget.evaluation.evals,
        seconds=budget.evaluation.seconds,
        params_dir=str(ship if ship is not None else out / "policies"),
        workers=workers,
        search_seeds=list(budget.search_seeds),
        speed_sweep=list(budget.evaluation.speed_sweep),
    )  # checks the names
    check_output_dir(out, "--out")
    if ship is not None:
        check_output_dir(ship, "--ship")
    # Wall times of the trainings, kept with the shipped policies too (they outlive a lost campaign directory).
    timing_files = [out / "timings.csv"] + ([ship / "timings.csv"] if ship is not None else [])
    timings: dict[str, float] = {}
    for path in timing_files:  # the ship's copy last: it is the one kept with the policies (and corrected by hand)
        timings.update(read_timings(path))
    jobs = plan(policies, terrains, budget.search_seeds, budget.sensitivity)
    with writing_into(out):
        return _run_locked(
            budget,
            budget_name,
            out,
            jobs,
            terrains,
            evaluation,
            workers,
            ship,
            plots,
            timing_files,
            timings,
            say,
            reporting,
        )


def _run_locked(
    budget: Budget,
    budget_name: str,
    out: Path,
    jobs: list[Job],
    terrains: list[str],
    evaluation: EvaluationConfig,
    workers: int,
    ship: Path | None,
    plots: bool,
    timing_files: list[Path],
    timings: dict[str, float],
    say: Callable[[str], None],
    reporting: Reporting | None,
) -> Path | None:
    if ship is not None:
        ship.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "experiment.yaml", dump_yaml(to_plain(budget)))
    destinations = [out / "policies"] + ([ship] if ship is not None else [])
    for k, job in enumerate(jobs, 1):
        say(f"[{k}/{len(jobs)}] {job.name}")
        seconds = run_training(job, budget, out, workers, ship, say)
        if seconds > 0:
            timings[job.name] = seconds  # for a resumed training, the part after the resume
            for path in timing_files:
                write_timings(path, timings)
        ship_run(out / "train" / job.name, job.name, job.policy, destinations, budget_name, timings.get(job.name))
        if seconds > 0:
            for destination in destinations:
                record_provenance(destination / PROVENANCE_FILE, job.name, this_code())
    policies_dir = Path(evaluation.params_dir)

    def describer(with_plots: bool) -> Describer | None:
        return reporting.describer(with_plots and plots) if reporting is not None else None

    evaluate(evaluation, out / "evaluation" / "speed1", describer=describer(True))
    grids = [out / "evaluation" / "speed1"]
    slow = None
    if "flat" in terrains:
        slow = dataclasses.replace(evaluation, terrains=["flat"], speed=SLOW_SPEED, speed_sweep=[])
        evaluate(slow, out / "evaluation" / f"speed{SLOW_SPEED:g}", describer=describer(True))
        grids.append(out / "evaluation" / f"speed{SLOW_SPEED:g}")
    learned = [p for p in evaluation.policies if p in LEARNABLE]
    if budget.evaluation.training_best_evals and learned and (policies_dir / "training_best").is_dir():
        best = dataclasses.replace(
            evaluation,
            policies=learned,
            evals=budget.evaluation.training_best_evals,
            params_dir=str(policies_dir / "training_best"),
            speed_sweep=[],
        )
        evaluate(best, out / "evaluation" / "training_best", describer=describer(False))
        grids.append(out / "evaluation" / "training_best")
    sensitivity, sensitivity_dir = budget.sensitivity, None
    chosen = [p for p in sensitivity.policies if p in evaluation.policies]
    if chosen and [t for t in sensitivity.terrains if t in terrains]:
        fk = dataclasses.replace(
            evaluation,
            policies=["sa"] + chosen,
            speed_sweep=[],
            terrains=[t for t in sensitivity.terrains if t in terrains],
            params_dir=str(policies_dir / sensitivity.feedback),
            feedback=sensitivity.feedback,
        )
        sensitivity_dir = out / "evaluation" / sensitivity.feedback
        evaluate(fk, sensitivity_dir, describer=describer(False))
        grids.append(sensitivity_dir)
    t0 = time.perf_counter()
    if budget.evaluation.attribution_seeds:
        grid_rows = read_results_csv(out / "evaluation" / "speed1" / "results.csv")
        rows = pick_rows(grid_rows, budget.evaluation.attribution_seeds)
        write_attribution_csv(attribution_rows(rows, workers), out / "attribution.csv")
    # The grids' cells over all their resumes, then the attribution, which this run did whole.
    walked = [grid_wall_seconds(grid) for grid in grids]
    if all(seconds is not None for seconds in walked):
        timings["evaluation"] = sum(s for s in walked if s is not None) + time.perf_counter() - t0
    else:  # a cell walked by code that kept no times: the grids' wall time is not known, and none is recorded
        timings.pop("evaluation", None)
    for path in timing_files:
        write_timings(path, timings)
    report = reporting.write_report(out, slow, timings, policies_dir, sensitivity_dir) if reporting else None
    say(
        f"campaign done: {len(jobs)} trainings"
        + (f", evaluation {timings['evaluation']:.0f} s" if "evaluation" in timings else "")
        + (f" -> {report}" if report is not None else "")
    )
    return report


def run_ppo_comparison(
    budget: Budget,
    out: Path,
    workers: int = 2,
    ship: Path | None = None,
    progress: Callable[[str], None] | None = None,
    reporting: Reporting | None = None,
) -> Path | None:
    """The campaign's PPO part (`--part ppo`): trains every PPO job of the budget (skipping finished ones, resuming
    an interrupted one from its last update), evaluates them on the held-out grid into DIR/evaluation/ppo and,
    when the CMA-ES part's evaluation is there, writes the report again with the PPO section; returns its path
    (None without the CMA-ES evaluation)."""
    say = progress if progress is not None else (lambda line: None)
    check_int("--workers", workers, 1, MAX_WORKERS)
    jobs = ppo_plan(budget.ppo, budget.search_seeds)
    if not jobs:
        raise ValueError("--part ppo: the budget trains no PPO policy (give ppo.policies and ppo.terrains)")
    check_output_dir(out, "--out")
    if ship is not None:
        check_output_dir(ship, "--ship")
    policies_dir = ship if ship is not None else out / "policies"
    evaluation = EvaluationConfig(
        policies=list(budget.ppo.policies),
        terrains=list(budget.ppo.terrains),
        seeds=budget.evaluation.seeds,
        evals=budget.evaluation.evals,
        seconds=budget.evaluation.seconds,
        params_dir=str(policies_dir),
        workers=workers,
        search_seeds=list(budget.search_seeds),
        speed_sweep=[],
    )
    timing_files = [out / "timings.csv"] + ([ship / "timings.csv"] if ship is not None else [])
    timings: dict[str, float] = {}
    for path in timing_files:
        timings.update(read_timings(path))
    with writing_into(out):
        atomic_write_text(out / "experiment.yaml", dump_yaml(to_plain(budget)))
        destinations = [out / "policies"] + ([ship] if ship is not None else [])
        for k, job in enumerate(jobs, 1):
            say(f"[ppo {k}/{len(jobs)}] {job.name}")
            # The experience of CMA-ES's LUA training on the terrain; the reward and terrains of the policy's own cell.
            lua = train_config(Job("lua", job.terrain, 1.0, job.seed), budget, workers)
            own = train_config(Job(job.action, job.terrain, 1.0, job.seed), budget, workers)
            seconds = budget.ppo.simulated_seconds or training_seconds(lua)
            config = ppo_config(job, own, budget.ppo, workers, seconds)
            if shipped_ppo(job, config, ship):
                say(f"  {job.name}: shipped with this config, not trained again")
                continue
            seconds_spent = run_ppo_training(job, config, out)
            if seconds_spent > 0:
                timings[job.name] = seconds_spent
                for path in timing_files:
                    write_timings(path, timings)
            publish_ppo(job, out, destinations)
            if seconds_spent > 0:
                for destination in destinations:
                    record_provenance(destination / PROVENANCE_FILE, job.name, this_code())
        evaluate(
            evaluation,
            out / "evaluation" / "ppo",
            describer=reporting.describer(False) if reporting is not None else None,
        )
        if not (out / "evaluation" / "speed1" / "results.csv").is_file():
            say("no CMA-ES evaluation in this campaign directory yet: the report waits for the CMA-ES part")
            return None
        slow_dir = out / "evaluation" / f"speed{SLOW_SPEED:g}"
        slow = (
            dataclasses.replace(evaluation, terrains=["flat"], speed=SLOW_SPEED)
            if (slow_dir / "results.csv").is_file()
            else None
        )
        sensitivity = out / "evaluation" / budget.sensitivity.feedback
        if reporting is None:
            return None
        report = reporting.write_report(
            out, slow, timings, policies_dir, sensitivity if (sensitivity / "results.csv").is_file() else None
        )
    say(f"PPO part done: {len(jobs)} trainings -> {report}")
    return report
