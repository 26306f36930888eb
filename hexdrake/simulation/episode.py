"""Running episodes of a built walking diagram: reset, simulate, terminate, summarise.

An `Episode` owns one Simulator for one built diagram. Each `run()` resets
the context from a clean clone (time, state, parameters: bit-for-bit
repeatable, nothing rebuilt) and advances in chunks of `check_period`,
ending early when the torso's pitch or roll passes the config's threshold.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from enum import StrEnum

import numpy as np
from pydrake.systems.analysis import Simulator

from hexdrake.contract.frames import quaternion_to_rpy, wrap_angle
from hexdrake.contract.signals import TORSO_STATE, eval_vector
from hexdrake.scoring.evaluator import Scores, planned_samples
from hexdrake.simulation.diagram import WalkingDiagram


class Termination(StrEnum):
    """Why an episode ended."""

    TIME_LIMIT = "time_limit"  # it ran its full length
    TILT = "tilt"  # torso pitch or roll passed max_tilt_deg
    ERROR = "error"  # the simulation failed or the state became non-finite (see EpisodeResult.error)


@dataclass
class EpisodeResult:
    """Summary of one episode (SI units, radians).

    displacement_xy: torso displacement in W; yaw_change: unwrapped yaw change;
    fell: the tilt threshold ended the episode; termination: a `Termination`;
    error: what failed when termination is ERROR ("" otherwise);
    sim_seconds, wall_seconds, real_time_factor.
    D, S_d, P_d, distance: the Section 2.6 scores of this episode (hexdrake.scoring.evaluator),
    episode_sums: the evaluator's raw sums [d, acc_sum, power_sum, S].
    trajectory: (k, 4) samples [t, x, y, yaw] every check period.
    switch_trace: a switched walk's (k, 4) samples [t, x, estimated preset, active preset] every check period
      (presets as indices into PRESET_NAMES; the estimate's most probable one), else (0, 4);
    switches: a switched walk's schedule, one [t, x, from preset, to preset] row per switch (t the switch's
      own time, x the torso's at the next check), else empty.
    """

    displacement_xy: list[float]
    yaw_change: float
    fell: bool
    termination: Termination
    sim_seconds: float
    wall_seconds: float
    real_time_factor: float
    max_tilt_deg: float
    D: float = 0.0
    S_d: float = float("nan")
    P_d: float = float("nan")
    distance: float = 0.0
    episode_sums: list[float] = field(default_factory=list)
    error: str = ""
    trajectory: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 4)))
    switch_trace: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 4)))
    switches: list[list[float]] = field(default_factory=list)

    def to_json(self) -> dict:
        out = asdict(self)
        out.pop("trajectory")
        out.pop("switch_trace")
        out["termination"] = self.termination.value
        # JSON has no NaN: undefined per-distance scores become null.
        return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in out.items()}


class Episode:
    """Reusable episode runner for one built `WalkingDiagram`."""

    def __init__(self, walking: WalkingDiagram, check_period: float = 0.1):
        self.walking = walking
        self.check_period = check_period
        self.simulator = Simulator(walking.diagram)
        self.context = self.simulator.get_mutable_context()
        walking.set_initial_conditions(self.context)
        self._clean = self.context.Clone()
        self._torso_port = walking.diagram.GetOutputPort("torso_state")
        self._sums_port = walking.diagram.GetOutputPort("episode_sums")
        diagram = walking.diagram
        self._switch_ports = (
            (diagram.GetOutputPort("terrain_estimate"), diagram.GetOutputPort("active_policy"))
            if walking.switcher is not None
            else None
        )

    def reset(self, noise_seed: int | None = None) -> None:
        """Back to the clean initial context (with `noise_seed` for the observation noise, if given)."""
        if noise_seed is not None:
            self.walking.set_noise_seed(self._clean, noise_seed)
        self.context.SetTimeStateAndParametersFrom(self._clean)
        self.simulator.Initialize()

    def set_parameters(self, theta: np.ndarray) -> None:
        """Sets the policy parameters used by every following run (no rebuild)."""
        self.walking.set_parameters(self._clean, theta)

    def run(
        self, seconds: float | None = None, command: np.ndarray | None = None, noise_seed: int = 0
    ) -> EpisodeResult:
        """One episode of `seconds` (default: the config's) under `command` [dx, dy, turn] (default: the config's)."""
        seconds = self.walking.config.seconds if seconds is None else seconds
        max_tilt = np.radians(self.walking.config.max_tilt_deg)
        self.reset(noise_seed)
        command = self.walking.config.command_vector() if command is None else np.asarray(command, dtype=float)
        self.walking.diagram.GetInputPort("command").FixValue(self.context, command)
        start_state = eval_vector(self._torso_port, self.context).copy()
        T = TORSO_STATE
        yaw0 = quaternion_to_rpy(start_state[T.quat_WB])[2]
        yaw_prev, yaw_total = yaw0, 0.0
        samples = [[0.0, start_state[0], start_state[1], 0.0]]
        trace: list[list[float]] = []
        switches: list[list[float]] = []
        self._trace(trace, switches, start_state[0])
        termination, error, worst_tilt = Termination.TIME_LIMIT, "", 0.0
        t0 = time.perf_counter()
        t, chunk = 0.0, 0
        try:
            while t < seconds - 1e-12:
                # Multiply, never accumulate: the same chunk boundaries in every run and in callers' loops.
                chunk += 1
                t = min(chunk * self.check_period, seconds)
                self.simulator.AdvanceTo(t)
                state = eval_vector(self._torso_port, self.context)
                if not np.all(np.isfinite(state)):
                    termination, error = Termination.ERROR, "non-finite robot state"
                    break
                roll, pitch, yaw = quaternion_to_rpy(state[T.quat_WB])
                yaw_total += wrap_angle(yaw - yaw_prev)
                yaw_prev = yaw
                samples.append([t, state[0], state[1], yaw_total])
                self._trace(trace, switches, state[0])
                worst_tilt = max(worst_tilt, abs(roll), abs(pitch))
                if abs(roll) > max_tilt or abs(pitch) > max_tilt:
                    termination = Termination.TILT
                    break
        except RuntimeError as exc:
            termination, error = Termination.ERROR, (str(exc).splitlines() or [""])[0][:200]
        wall = time.perf_counter() - t0
        sim_t = self.context.get_time()
        end = eval_vector(self._torso_port, self.context)
        sums = eval_vector(self._sums_port, self.context).copy()
        scores = Scores.from_sums(sums, planned_samples(seconds, self.walking.config.generator.period))
        return EpisodeResult(
            displacement_xy=[float(end[0] - start_state[0]), float(end[1] - start_state[1])],
            yaw_change=float(yaw_total),
            fell=termination is Termination.TILT,
            termination=termination,
            sim_seconds=float(sim_t),
            wall_seconds=float(wall),
            real_time_factor=float(sim_t / wall) if wall > 0 else float("inf"),
            max_tilt_deg=float(np.degrees(worst_tilt)),
            D=scores.D,
            S_d=scores.S_d,
            P_d=scores.P_d,
            distance=scores.distance,
            episode_sums=sums.tolist(),
            error=error,
            trajectory=np.asarray(samples),
            switch_trace=np.asarray(trace).reshape(-1, 4),
            switches=switches,
        )

    def _trace(self, trace: list[list[float]], switches: list[list[float]], x: float) -> None:
        """A switched walk's sample now: the estimate and the active policy, and a schedule row if it switched."""
        switcher = self.walking.switcher
        if self._switch_ports is None or switcher is None:
            return
        estimate_port, active_port = self._switch_ports
        estimate = eval_vector(estimate_port, self.context)
        active = float(eval_vector(active_port, self.context)[0])
        if trace and active != trace[-1][3]:
            when = switcher.last_switch(switcher.GetMyContextFromRoot(self.context))
            switches.append([when, float(x), trace[-1][3], active])
        trace.append([self.context.get_time(), float(x), float(np.argmax(estimate)), active])
