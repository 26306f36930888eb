"""The mixed-course evaluation: switched policies against each single policy and the oracle, on held-out courses.

Each held-out course (hexdrake.common.seeds.course_evaluation_seeds) is walked forward for `seconds`, held on
its centre line by the course following of hexdrake.control.steering (without it a minute's walk turns off the
course by its side), by, per training run k of `search_seeds`:

  single  each shipped file POLICY_PRESET_sK.npz, one parameter vector over the whole course;
  switch  the bank of those files, switched by the terrain estimate (hexdrake.world.terrain_estimator);
  oracle  the same bank switched on the course's true segment under the torso.

One row per episode (COURSE_COLUMNS): the Section 2.6 scores, the fall, whether the walk was steered and whether
the torso came so near the course's side that a leg's range centre was past it (off_course; the ground ends
there), for each segment in order its preset and the time the torso's centre took to cross it (NaN where it never
reached the segment's end), and for switched walks the schedule's length and the time-sampled confusion of the
estimate and of the active policy against the truth (25 counts each, row the true preset; samples with the torso
on the start pad are not counted). Each finished episode is written at once to rows/<key>.json, so an interrupted
evaluation resumes where it stopped; results.csv is written at the end from every row.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hexdrake.common.files import atomic_write_csv, atomic_write_json, read_json, read_number_csv
from hexdrake.common.limits import check_int, check_number, check_seeds
from hexdrake.common.locks import writing_into
from hexdrake.common.seeds import course_evaluation_seeds, course_noise_seed
from hexdrake.contract.names import COURSE, PRESET_NAMES
from hexdrake.control.policies import policy_spec
from hexdrake.control.steering import SteeringConfig
from hexdrake.control.switcher import SwitchConfig
from hexdrake.learning.parameters import read_policy_bank
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode, EpisodeResult
from hexdrake.simulation.runners import runs_in_process
from hexdrake.world.course import Course
from hexdrake.world.terrain_classifier import START_PAD_CLEAR

#: Episodes a pool worker runs before it is replaced (pydrake keeps every diagram it built: hexdrake.simulation.tasks).
EPISODES_PER_WORKER = 6
MAX_SEGMENTS_RECORDED = 8
VARIANTS: tuple[str, ...] = ("single", "switch", "oracle")

COURSE_COLUMNS: tuple[str, ...] = (
    "course",
    "variant",
    "preset",
    "policy",
    "search_seed",
    "noise_seed",
    "seconds",
    "D",
    "S_d",
    "P_d",
    "distance",
    "fell",
    "termination",
    "steered",
    "off_course",
    "switches",
    "segments",
    *(f"segment_{k}" for k in range(MAX_SEGMENTS_RECORDED)),
    *(f"crossing_{k}" for k in range(MAX_SEGMENTS_RECORDED)),
    "estimate_confusion",
    "active_confusion",
)


@dataclass
class CourseEvaluationConfig:
    """courses: how many held-out courses; seconds: each walk's length (s); policy: the policy whose files are walked
    and switched; search_seeds: the training runs; params_dir: where the files are; workers: processes;
    walk: everything else of the walks (the start, the course following, the generator, the physics)."""

    courses: int = 20
    seconds: float = 60.0
    policy: str = "lsa"
    search_seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    params_dir: str = "models/policies"
    workers: int = 2
    walk: WalkConfig = field(
        default_factory=lambda: WalkConfig(terrain=COURSE, start="on_terrain", steer=SteeringConfig())
    )

    def __post_init__(self) -> None:
        check_int("courses", self.courses, 1, 1000)
        check_number("seconds", self.seconds, 0.0, 600.0, low_open=True)
        if not policy_spec(self.policy).networks:
            raise ValueError(f"policy: {self.policy!r} has no networks to switch")
        check_seeds("search_seeds", self.search_seeds)
        if len(set(self.search_seeds)) != len(self.search_seeds):
            raise ValueError(f"search_seeds: {self.search_seeds} names a training run twice")
        check_int("workers", self.workers, 1, 64)

    def switched_walk(self, course_seed: int, estimator: str) -> WalkConfig:
        return dataclasses.replace(
            self.walk,
            terrain=COURSE,
            seed=course_seed,
            seconds=self.seconds,
            policy=self.policy,
            switch=SwitchConfig(estimator=estimator),
        )


@dataclass(frozen=True)
class CourseTask:
    course: int
    variant: str
    preset: str  # a single's file ("" for switched walks)
    search_seed: int

    @property
    def key(self) -> str:
        return f"{self.course}_{self.variant}_{self.preset or 'bank'}_s{self.search_seed}"


def course_tasks(config: CourseEvaluationConfig) -> list[CourseTask]:
    tasks = []
    for course in course_evaluation_seeds(config.courses):
        for seed in config.search_seeds:
            tasks.extend(CourseTask(course, "single", preset, seed) for preset in PRESET_NAMES)
            tasks.extend(CourseTask(course, variant, "", seed) for variant in ("switch", "oracle"))
    return tasks


def run_course_task(config: CourseEvaluationConfig, task: CourseTask) -> dict:
    """One episode of `task` (module docstring), as its row."""
    switched = config.switched_walk(task.course, "oracle" if task.variant == "oracle" else "classifier")
    bank = read_policy_bank(config.params_dir, switched, task.search_seed)
    if task.variant == "single":
        k = list(switched.switch.presets).index(task.preset) if switched.switch is not None else 0
        walk, theta = dataclasses.replace(bank.walk, switch=None), bank.files[k].theta
    else:
        walk, theta = bank.walk, bank.theta
    walking = build_walking_diagram(walk)
    episode = Episode(walking)
    episode.set_parameters(theta)
    noise = course_noise_seed(task.course)
    result = episode.run(noise_seed=noise)
    assert isinstance(walking.terrain, Course)
    return course_row(task, walk, walking.terrain, result, noise)


def course_row(task: CourseTask, walk: WalkConfig, course: Course, result: EpisodeResult, noise: int) -> dict:
    """The row of one walked course (COURSE_COLUMNS)."""
    row: dict = {
        "course": task.course,
        "variant": task.variant,
        "preset": task.preset,
        "policy": walk.policy,
        "search_seed": task.search_seed,
        "noise_seed": noise,
        "seconds": walk.seconds,
        "D": result.D,
        "S_d": result.S_d,
        "P_d": result.P_d,
        "distance": result.distance,
        "fell": int(result.fell),
        "termination": result.termination.value,
        "steered": int(walk.steer is not None),
        "off_course": int(went_off_course(course, result.trajectory, walk.robot.range_centers_B())),
        "switches": len(result.switches),
        "segments": len(course.segments),
    }
    crossings = segment_crossings(course, result.trajectory)
    for k in range(MAX_SEGMENTS_RECORDED):
        row[f"segment_{k}"] = course.segments[k].preset if k < len(course.segments) else ""
        row[f"crossing_{k}"] = crossings[k] if k < len(crossings) else float("nan")
    trace = result.switch_trace[result.switch_trace[:, 1] >= START_PAD_CLEAR]  # (0, 4) for a walk not switched
    truth = course.label_at(trace[:, 1])
    for name, column in (("estimate_confusion", 2), ("active_confusion", 3)):
        matrix = np.zeros((len(PRESET_NAMES), len(PRESET_NAMES)), dtype=np.int64)
        np.add.at(matrix, (truth, trace[:, column].astype(int)), 1)
        row[name] = " ".join(str(v) for v in matrix.ravel())
    return row


def went_off_course(course: Course, trajectory: np.ndarray, range_centers_B: np.ndarray) -> bool:
    """Whether the torso came so near a side of the course that the widest leg's range centre (the middle legs',
    0.28 m out) was past it: the feet step off the ground there."""
    reach = float(np.abs(range_centers_B[:, 1]).max())
    return bool(np.any(np.abs(trajectory[:, 2]) > course.bounds_xy[1, 1] - reach))


def segment_crossings(course: Course, trajectory: np.ndarray) -> list[float]:
    """Per segment, the first sampled time (s) at which the torso's x is past its end; NaN if never."""
    out = []
    for segment in course.segments:
        past = np.flatnonzero(trajectory[:, 1] >= segment.x_end)
        out.append(float(trajectory[past[0], 0]) if len(past) else float("nan"))
    return out


def _run_job(job: tuple[CourseEvaluationConfig, CourseTask, Path]) -> str:
    return _run_in_worker(*job)


def _run_in_worker(config: CourseEvaluationConfig, task: CourseTask, rows_dir: Path) -> str:
    row = run_course_task(config, task)
    atomic_write_json(rows_dir / f"{task.key}.json", row)
    return task.key


#: The largest row file of one course walk read back (a row is about 1 kB).
MAX_ROW_BYTES = 1_000_000


def evaluate_courses(config: CourseEvaluationConfig, out: Path, progress: bool = True) -> list[dict]:
    """Runs every task of `config` not yet in out/rows (module docstring) and writes out/results.csv; returns the
    rows in task order."""
    tasks = course_tasks(config)
    for seed in config.search_seeds:  # every file exists and is what its name says, before anything runs
        read_policy_bank(config.params_dir, config.switched_walk(course_evaluation_seeds(1)[0], "classifier"), seed)
    with writing_into(out):
        rows_dir = out / "rows"
        rows_dir.mkdir(parents=True, exist_ok=True)
        todo = [t for t in tasks if not (rows_dir / f"{t.key}.json").is_file()]
        if progress:
            print(
                f"{len(tasks)} course walks of {config.seconds:g} s ({len(tasks) - len(todo)} done), "
                f"{config.workers} worker(s), into {out}",
                flush=True,
            )
        if runs_in_process(config.workers, len(todo), EPISODES_PER_WORKER):
            for k, task in enumerate(todo, 1):
                _run_in_worker(config, task, rows_dir)
                if progress:
                    print(f"[{k}/{len(todo)}] {task.key}", flush=True)
        else:
            # A pool of one too, past a worker's share of walks (each course walk's diagram keeps about 56 MB).
            # multiprocessing's Pool retires its workers reliably; concurrent.futures' max_tasks_per_child can hang
            # replacing them on Python 3.11.
            context = multiprocessing.get_context("spawn")
            with context.Pool(config.workers, maxtasksperchild=EPISODES_PER_WORKER) as pool:
                jobs = [(config, task, rows_dir) for task in todo]
                for k, key in enumerate(pool.imap(_run_job, jobs), 1):
                    if progress:
                        print(f"[{k}/{len(todo)}] {key}", flush=True)
        rows = [read_json(rows_dir / f"{t.key}.json", "course walk row", MAX_ROW_BYTES) for t in tasks]
        atomic_write_csv(out / "results.csv", COURSE_COLUMNS, rows)
    return rows


#: The largest results.csv of a course evaluation read (420 walks are about 0.2 MB).
MAX_COURSE_RESULTS_BYTES = 50_000_000
_NUMERIC = ("seconds", "D", "S_d", "P_d", "distance", *(f"crossing_{k}" for k in range(MAX_SEGMENTS_RECORDED)))
_INTEGER = ("course", "search_seed", "noise_seed", "fell", "steered", "off_course", "switches", "segments")


def read_course_csv(path: Path) -> list[dict]:
    """The rows of a course evaluation's results.csv, numbers as numbers (ValueError naming the file, the line and
    the column of anything that is not one)."""
    rows = read_number_csv(
        path,
        "course results",
        "a results.csv of python -m hexdrake.courses",
        COURSE_COLUMNS,
        _NUMERIC,
        _INTEGER,
        MAX_COURSE_RESULTS_BYTES,
        "no walks (only a header)",
    )
    for line, row in enumerate(rows, 2):
        if row["variant"] not in VARIANTS:
            raise ValueError(f"{path}, line {line}: variant {row['variant']!r} is not one of {list(VARIANTS)}")
        for name in ("estimate_confusion", "active_confusion"):
            read_confusion(row[name])
    return rows


def read_confusion(text: str) -> np.ndarray:
    """A row's confusion column back as a (C, C) matrix."""
    values = np.array([int(v) for v in str(text).split()], dtype=np.int64)
    if values.size != len(PRESET_NAMES) ** 2:
        raise ValueError(f"confusion: {values.size} counts; expected {len(PRESET_NAMES) ** 2}")
    return values.reshape(len(PRESET_NAMES), len(PRESET_NAMES))


def course_rows_of(rows: Sequence[dict], variant: str, preset: str = "") -> list[dict]:
    return [r for r in rows if r["variant"] == variant and (not preset or r["preset"] == preset)]
