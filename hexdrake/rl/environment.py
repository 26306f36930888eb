"""`HexapodEnv`: a Gymnasium environment over the walking diagram, one step per generator period.

The diagram is the one CMA-ES trains in (hexdrake.simulation.diagram), built for policy "lua"
or "lsa" with an `ActionSource` (hexdrake.rl.actions) feeding the agent's action where the
networks' outputs went; the networks stay in the diagram and give the observations, with their
noise, exactly as they see them:

  action "lua": observation (51) = LUA's (Table 2.11, `LUA_OBSERVATION`);
  action "lsa": observation (223) = LSA's three networks' observations concatenated: GP's per leg
                (6 x 25, Table 2.5, legs lf, lm, lr, rf, rm, rr, row-major), TH's (25, Table 2.7),
                LH's per leg (6 x 8, Table 2.9).

A step holds the action for one generator period (20 ms: the period at which the networks act)
and advances the simulation by it; the updates at the start of the step read the action. The
observation is the state the step ended in. (Inside the diagram, a network's update at an
instant sees the plant's state after the plant's step at that instant, so the structured
networks decide on a state one step later than an agent can; LUA's latched target is read by
the plant's next step, which is the agent's timing: an agent repeating the LUA network's
decisions walks its episode exactly.)

Reward: the increment of the CMA-ES reward (hexdrake.scoring.reward) over the step, so an
episode's return is the reward CMA-ES scores that episode with (E = 1): by default the
increment of D, the evaluator's forward distance over the episode's planned samples (Eq. 2.26);
with `reward` weights, the shaping terms' increments too -- lateral |y - y_0|, heading
|yaw - yaw_0| (unwrapped), tilt (the running maximum of |roll|, |pitch|), power (Eq. 2.29) --
and `fall` once when the episode ends by tilt. `reward_scale` multiplies it (the increments are
O(1e-6) at the default scale 1).

Episodes: terminated when the torso's roll or pitch passes `max_tilt_deg` (checked every step;
an Episode checks every 0.1 s), truncated after the walk's `seconds`. `reset(seed=...)` sets the
observation-noise seed (the same seed gives the same episode, bit for bit); the terrain is the
`terrain` preset with seed `terrain_seed` (a keyword of its own: Gymnasium's `seed` is the
reset's). `render_mode="human"` shows the walk in Meshcat on localhost; `save_replay(path)` then
writes the episode so far as a self-contained HTML replay.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pydrake.systems.analysis import Simulator

from hexdrake.common.config import load_dataclass
from hexdrake.contract.frames import quaternion_to_rpy, wrap_angle
from hexdrake.contract.signals import EPISODE_SUMS, TORSO_STATE, eval_vector
from hexdrake.physics.config import ENGINES, physics_config_for
from hexdrake.rl.actions import ACTION_KINDS, ActionSource, action_size
from hexdrake.scoring.evaluator import planned_samples
from hexdrake.scoring.reward import RewardConfig
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.viewing.meshcat import start_meshcat, write_replay
from hexdrake.world.terrain import PRESET_NAMES

#: Observations are the networks' normalised vectors; this bounds them far outside anything a walk produces.
OBSERVATION_BOUND = 1e3


class HexapodEnv(gym.Env):
    """See the module docstring. Keyword arguments:

    action: "lua" or "lsa"; terrain: a preset name; terrain_seed: its seed; physics: "drake", "bullet" or "mujoco";
    seconds: episode length (s); reward: a RewardConfig or its fields as a mapping; reward_scale: the
    reward's factor; walk: a WalkConfig to start from (its policy, terrain, seed, seconds and physics are
    replaced by the above); render_mode: None or "human".
    """

    metadata = {"render_modes": ["human"], "render_fps": 50}

    def __init__(
        self,
        action: str = "lsa",
        terrain: str = "flat",
        terrain_seed: int = 0,
        physics: str = "drake",
        seconds: float = 10.0,
        reward: RewardConfig | dict | None = None,
        reward_scale: float = 1.0,
        walk: WalkConfig | None = None,
        render_mode: str | None = None,
    ):
        if action not in ACTION_KINDS:
            raise ValueError(f"action: {action!r} is not one of {list(ACTION_KINDS)}")
        if terrain not in PRESET_NAMES:
            raise ValueError(f"terrain: unknown preset {terrain!r}; accepted values are {list(PRESET_NAMES)}")
        if physics not in ENGINES:
            raise ValueError(f"physics: {physics!r} is not one of {list(ENGINES)}")
        if render_mode not in (None, "human"):
            raise ValueError(f"render_mode: {render_mode!r} is not one of [None, 'human']")
        if (
            isinstance(reward_scale, bool)
            or not isinstance(reward_scale, numbers.Real)
            or not (math.isfinite(reward_scale) and reward_scale > 0)
        ):
            raise ValueError(f"reward_scale: must be a finite number > 0, got {reward_scale!r}")
        if reward is not None and not isinstance(reward, (RewardConfig, dict)):
            raise ValueError(f"reward: expected a RewardConfig, a mapping of its fields or None, got {reward!r}")
        if walk is not None and not isinstance(walk, WalkConfig):
            raise ValueError(f"walk: expected a WalkConfig or None, got {type(walk).__name__}")
        if isinstance(terrain_seed, numbers.Integral) and not isinstance(terrain_seed, bool):
            terrain_seed = int(terrain_seed)  # numpy's integers too
        if isinstance(seconds, numbers.Real) and not isinstance(seconds, bool):
            seconds = float(seconds)
        base = walk if walk is not None else WalkConfig()
        self.walk = dataclasses.replace(
            base,
            policy=action,
            terrain=terrain,
            seed=terrain_seed,
            seconds=seconds,
            physics=physics_config_for(physics, base.physics),
        )
        self.reward_config = (
            load_dataclass(RewardConfig, reward, "reward") if isinstance(reward, dict) else (reward or RewardConfig())
        )
        self.reward_scale = float(reward_scale)
        self.render_mode = render_mode
        self.kind = action
        self._meshcat = start_meshcat() if render_mode == "human" else None
        self._source = ActionSource(action, self.walk.robot, self.walk.network)
        self.walking = build_walking_diagram(
            self.walk, meshcat=self._meshcat, extra_systems={"action_source": self._source}
        )
        self.simulator = Simulator(self.walking.diagram)
        self.context = self.simulator.get_mutable_context()
        self.walking.set_initial_conditions(self.context)
        self._clean = self.context.Clone()
        self._source_context = self._source.GetMyMutableContextFromRoot(self.context)
        self._torso_port = self.walking.diagram.GetOutputPort("torso_state")
        self._sums_port = self.walking.diagram.GetOutputPort("episode_sums")
        self.period = self.walk.generator.period
        self.max_steps = int(round(self.walk.seconds / self.period))
        self.planned_samples = planned_samples(self.walk.seconds, self.period)
        size = action_size(action)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
        self.observation_space = spaces.Box(
            -OBSERVATION_BOUND, OBSERVATION_BOUND, shape=(self._observation().size,), dtype=np.float32
        )
        self._steps = 0
        self._progress = 0.0
        self._was_reset = False

    # ------------------------------------------------------------ observation
    def _network_contexts(self):
        return [(net, net.GetMyContextFromRoot(self.context)) for net in self.walking.networks.values()]

    def _observation(self) -> np.ndarray:
        parts = [np.ravel(net.observation(ctx)) for net, ctx in self._network_contexts()]
        return np.clip(np.concatenate(parts), -OBSERVATION_BOUND, OBSERVATION_BOUND).astype(np.float32)

    def _progress_now(self) -> tuple[float, dict[str, float]]:
        """The episode's CMA-ES reward so far (unscaled) and its terms."""
        sums = eval_vector(self._sums_port, self.context)
        torso = eval_vector(self._torso_port, self.context)
        roll, pitch, yaw = quaternion_to_rpy(torso[TORSO_STATE.quat_WB])
        self._yaw_total += wrap_angle(yaw - self._yaw_previous)
        self._yaw_previous = yaw
        self._tilt = max(self._tilt, abs(roll), abs(pitch))
        terms = {
            "d": float(sums[EPISODE_SUMS.index("d")]),
            "lateral": abs(float(torso[1]) - self._y0),
            "heading": abs(self._yaw_total),
            "tilt": self._tilt,
            "power": float(sums[EPISODE_SUMS.index("power_sum")]),
        }
        r = self.reward_config
        shaping = (
            r.lateral * terms["lateral"]
            + r.heading * terms["heading"]
            + r.tilt * terms["tilt"]
            + r.power * terms["power"]
        )
        return (terms["d"] - shaping) / self.planned_samples, terms

    # ------------------------------------------------------------ gym API
    def close(self) -> None:
        """Ends the environment: its Meshcat scene is cleared and any further reset or step refused. The Meshcat
        server of render_mode "human" keeps its localhost port until the process exits: Drake's Meshcat has no
        call that stops it, and a diagram with Python systems is not collected (docs/reliability.md)."""
        if self._meshcat is not None:
            self._meshcat.Delete()
        self._closed = True
        super().close()

    def _check_open(self, what: str) -> None:
        if getattr(self, "_closed", False):
            raise gym.error.ClosedEnvironmentError(f"{what}: the environment was closed; make a new one")

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        self._check_open("reset")
        if isinstance(seed, numbers.Integral) and not isinstance(seed, bool):
            seed = int(seed)  # numpy's integers too
        super().reset(seed=seed)
        noise_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31))
        self.walking.set_noise_seed(self._clean, noise_seed)
        self.context.SetTimeStateAndParametersFrom(self._clean)
        self.walking.diagram.GetInputPort("command").FixValue(self.context, self.walk.command_vector())
        self.simulator.Initialize()
        torso = eval_vector(self._torso_port, self.context)
        self._y0 = float(torso[1])
        self._yaw_previous = quaternion_to_rpy(torso[TORSO_STATE.quat_WB])[2]
        self._yaw_total, self._tilt = 0.0, 0.0
        self._steps = 0
        self._was_reset = True
        self._progress, _ = self._progress_now()
        if self._meshcat is not None and self.walking.visualizer is not None:
            self.walking.visualizer.DeleteRecording()
            self.walking.visualizer.StartRecording()
        return self._observation(), {"noise_seed": noise_seed}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        self._check_open("step")
        if not self._was_reset:
            raise gym.error.ResetNeeded("step: call reset() before the first step")
        self._source.set_action(self._source_context, action)
        self._steps += 1
        error = ""
        try:
            self.simulator.AdvanceTo(self._steps * self.period)
        except RuntimeError as exc:
            error = (str(exc).splitlines() or [""])[0][:200]
        torso = eval_vector(self._torso_port, self.context)
        if error or not np.all(np.isfinite(torso)):
            # The simulation failed: the episode ends here, with the worst of what a fall would cost.
            info = {"error": error or "non-finite robot state", "reward_unscaled": -self.reward_config.fall}
            return self._observation_or_zeros(), -self.reward_config.fall * self.reward_scale, True, False, info
        progress, terms = self._progress_now()
        roll, pitch, _ = quaternion_to_rpy(torso[TORSO_STATE.quat_WB])
        max_tilt = math.radians(self.walk.max_tilt_deg)
        terminated = abs(roll) > max_tilt or abs(pitch) > max_tilt
        reward = progress - self._progress - (self.reward_config.fall if terminated else 0.0)
        self._progress = progress
        truncated = not terminated and self._steps >= self.max_steps
        info = {"distance": terms["d"], "fell": terminated, "reward_unscaled": reward, **terms}
        return self._observation(), reward * self.reward_scale, terminated, truncated, info

    def _observation_or_zeros(self) -> np.ndarray:
        try:
            obs = self._observation()
        except RuntimeError:
            return np.zeros(self.observation_space.shape, dtype=np.float32)
        return np.nan_to_num(obs, nan=0.0, posinf=OBSERVATION_BOUND, neginf=-OBSERVATION_BOUND)

    def render(self) -> None:
        """With render_mode "human" the walk is already on Meshcat: this publishes the frame of now."""
        if self._meshcat is not None:
            self.walking.diagram.ForcedPublish(self.context)

    def save_replay(self, path: str | Path) -> Path:
        """The episode so far as a self-contained HTML replay (render_mode "human" only)."""
        if self._meshcat is None or self.walking.visualizer is None:
            raise ValueError("save_replay: needs render_mode 'human' (a Meshcat to record in)")
        self.walking.visualizer.StopRecording()
        self.walking.visualizer.PublishRecording()
        return write_replay(self._meshcat, path)

    @property
    def meshcat_url(self) -> str | None:
        return self._meshcat.web_url() if self._meshcat is not None else None
