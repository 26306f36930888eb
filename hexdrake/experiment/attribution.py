"""What produces a policy's distance: the plan's own advance, registration's pull, stances and foot slip.

With `generator.feedback: registration` (the default, docs/fidelity.md) the movement
generator's planned torso advances on its own (Algorithm 4, at most `torso_speed`
m/s) and, once per generator step, is pulled toward the measured torso by
`registration_gain` of the error (hexdrake.control.movement.register_to_measured).
The torso's forward distance is therefore

    measured torso x travel = plan's own advance + registration's pull + lag,

the lag being how far the measured torso ends ahead of the plan (about
(1 - gain) / gain steps of the plan's motion). A plan can only advance `torso_speed`
x seconds (0.8 m in 10 s at the default), so distance beyond that comes from
registration following a torso that runs ahead of the plan -- pushed by the feet,
slipping or sliding, rather than planned.

`attribute(row)` re-simulates one episode of an evaluation's results.csv (the same
settings, seeds and parameters: the same episode) with the contact statistics system
(hexdrake.scoring.contact_stats) and reads the generator's state and the measured
torso that each update reads (a probe system updated with it, `RegistrationProbe`).
`attribution_rows` runs many in parallel; the columns are ATTRIBUTION_COLUMNS (m, counts;
NaN for LUA, which has no plan).
"""

from __future__ import annotations

import csv
import io
import math
import multiprocessing
import signal
from pathlib import Path

from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from hexdrake.common.files import atomic_write_csv, read_bounded
from hexdrake.contract.frames import quaternion_to_rpy
from hexdrake.contract.signals import CONTACT_STATS, GENERATOR_STATE, TORSO_STATE, declare_input, eval_vector
from hexdrake.experiment.episodes import parameters_of_row, walk_of_row
from hexdrake.simulation.diagram import build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.simulation.runners import DIAGRAMS_PER_WORKER

ATTRIBUTION_COLUMNS: tuple[str, ...] = (
    "policy", "terrain", "speed", "search_seed", "terrain_seed", "noise_seed", "seconds", "torso_travel",
    "plan_advance", "registration_pull", "lag", "plan_cap", "stances", "slip_per_stance", "fell")
MAX_ATTRIBUTION_BYTES = 20_000_000


class RegistrationProbe(LeafSystem):
    """Records the measured torso x that the generator's update reads, at the same instants and the same way.

    Inputs: torso_state (13). Discrete state (1): p_WB.x (m) read by the last periodic update (every
    generator period, offset 0: simultaneous with the generator's own update, so it reads what that update
    reads -- the plant's state after its step at that instant, which a caller outside the event never sees).
    """

    def __init__(self, period: float):
        super().__init__()
        self.torso_state_port = declare_input(self, "torso_state")
        self.state_index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = eval_vector(self.torso_state_port, context)[TORSO_STATE.p_WB][0]
        discrete_state.get_mutable_vector(self.state_index).SetFromVector([x])

    def read(self, root_context: Context) -> float:
        return float(self.GetMyContextFromRoot(root_context).get_discrete_state(self.state_index).value()[0])


def _plan_x(generator, root_context: Context) -> float:
    state = eval_vector(generator.generator_state_port, generator.GetMyContextFromRoot(root_context))
    return float(state[GENERATOR_STATE.torso_plan][0])


def attribute(row: dict) -> dict:
    """The attribution of one results.csv episode (see the module docstring)."""
    walk, theta = walk_of_row(row), parameters_of_row(row)
    probe = RegistrationProbe(walk.generator.period)
    walking = build_walking_diagram(walk, contact_stats=True, extra_systems={"registration_probe": probe})
    episode = Episode(walking)  # the evaluation's own reset: clean context, parameters, noise seed
    if theta.size:
        episode.set_parameters(theta)
    episode.reset(int(row["noise_seed"]))
    simulator, context = episode.simulator, episode.context
    walking.diagram.GetInputPort("command").FixValue(context, walk.command_vector())
    torso_port = walking.diagram.GetOutputPort("torso_state")
    generator = walking.generator
    period = walk.generator.period
    gain = walk.generator.registration_gain
    max_tilt = math.radians(walk.max_tilt_deg)
    x_start = float(eval_vector(torso_port, context)[TORSO_STATE.p_WB][0])
    has_plan = generator is not None
    plan_start = plan_x = _plan_x(generator, context) if has_plan else math.nan
    advance = pull = 0.0
    measured_x = x_start
    fell = 0
    for k in range(1, int(round(walk.seconds / period)) + 1):
        simulator.AdvanceTo(k * period)  # the updates at (k - 1) * period have run
        torso = eval_vector(torso_port, context)
        measured_x = float(torso[TORSO_STATE.p_WB][0])
        if has_plan:
            # That update pulled the plan by gain x the error it read, then advanced it on its own.
            plan_now = _plan_x(generator, context)
            step_pull = gain * (probe.read(context) - plan_x)
            pull += step_pull
            advance += plan_now - plan_x - step_pull
            plan_x = plan_now
        roll, pitch, _ = quaternion_to_rpy(torso[TORSO_STATE.quat_WB])
        if abs(roll) > max_tilt or abs(pitch) > max_tilt:
            fell = 1
            break
    travel = measured_x - x_start
    stats = eval_vector(walking.diagram.GetOutputPort("contact_stats"), context)
    # How far the torso leads the plan at the end, less how far it led it at the start: the rest of travel.
    lag = (measured_x - plan_x) - (x_start - plan_start) if has_plan else math.nan
    nan = math.nan
    return {"policy": row["policy"], "terrain": row["terrain"], "speed": float(row["speed"]),
            "search_seed": int(row["search_seed"]), "terrain_seed": int(row["terrain_seed"]),
            "noise_seed": int(row["noise_seed"]), "seconds": walk.seconds, "torso_travel": travel,
            "plan_advance": advance if has_plan else nan, "registration_pull": pull if has_plan else nan,
            "lag": lag, "plan_cap": walk.generator.torso_speed * walk.generator.speed * walk.seconds if has_plan
            else nan, "stances": float(stats[CONTACT_STATS.index("stances")]),
            "slip_per_stance": float(stats[CONTACT_STATS.index("slip_per_stance")]), "fell": fell}


def attribution_rows(rows: list[dict], workers: int = 2) -> list[dict]:
    """`attribute` for every row, in parallel processes (the order of `rows`; results do not depend on workers)."""
    if workers <= 1:
        return [attribute(row) for row in rows]
    # multiprocessing's Pool replaces a retired worker reliably; concurrent.futures' ProcessPoolExecutor with
    # max_tasks_per_child stops scheduling once one has retired on Python 3.11 (CPython gh-115634).
    context = multiprocessing.get_context("spawn")
    with context.Pool(workers, initializer=_ignore_interrupts, maxtasksperchild=DIAGRAMS_PER_WORKER) as pool:
        return list(pool.imap(attribute, rows))


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def pick_rows(rows: list[dict], terrain_seeds: int) -> list[dict]:
    """The grid rows of the first `terrain_seeds` held-out terrains, first noise seed of each, every run."""
    grid = [r for r in rows if r["group"] == "grid"]
    seeds = sorted({r["terrain_seed"] for r in grid})[:terrain_seeds]
    first_noise: dict[tuple, int] = {}
    for r in grid:
        key = (r["policy"], r["terrain"], r["speed"], r["search_seed"], r["terrain_seed"])
        first_noise.setdefault(key, r["noise_seed"])
    return [r for r in grid if r["terrain_seed"] in seeds and
            r["noise_seed"] == first_noise[(r["policy"], r["terrain"], r["speed"], r["search_seed"],
                                            r["terrain_seed"])]]


def write_attribution_csv(rows: list[dict], path: Path) -> Path:
    return atomic_write_csv(path, ATTRIBUTION_COLUMNS, rows)


def read_attribution_csv(path: Path) -> list[dict]:
    """The rows of an attribution.csv, numbers as numbers (ValueError naming the file and what is wrong)."""
    text = read_bounded(path, "attribution", MAX_ATTRIBUTION_BYTES).decode("utf-8", errors="replace")
    reader = csv.DictReader(io.StringIO(text))
    missing = [c for c in ATTRIBUTION_COLUMNS if c not in (reader.fieldnames or [])]
    if missing:
        raise ValueError(f"{path}: not an attribution.csv (missing column(s) {missing})")
    out = []
    for line, row in enumerate(reader, 2):
        for k in ATTRIBUTION_COLUMNS[2:]:
            try:
                row[k] = float(row[k])
            except ValueError:
                raise ValueError(f"{path}, line {line}: column {k!r} holds {row[k]!r}, not a number") from None
        out.append(row)
    return out
