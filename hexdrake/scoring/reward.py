"""The training reward: the thesis's sparse distance score D, optionally shaped with penalties.

    reward = D - (lateral * sum|dy| + heading * sum|dyaw| + tilt * sum(max tilt) + power * sum(power))
                 / (S E)  -  fall * (episodes that fell) / E

over a candidate's E episodes of S planned samples each, with D of Eq. 2.26,
dy the torso's sideways drift (m), dyaw its yaw change (rad), max tilt the
largest roll or pitch of the episode (rad) and power the Eq. 2.29 sum
(N m s). With every weight 0 (the default) the reward is D, the sparse
reward of Section 2.5. Shaping changes what CMA-ES optimises, never the
evaluation: held-out scores are always D, S_d and P_d.

The end-to-end LUA, which the thesis says "requires a lot of reward shaping",
gets its terms from `models/configs/train_lua.yaml`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexdrake.common.limits import check_number
from hexdrake.contract.layout import Field, Layout

#: What an episode reports for shaping, besides its EPISODE_SUMS.
SHAPING_FEATURES = Layout(
    "shaping_features",
    Field("lateral", 1, "m", "abs(final y - start y) of the torso"),
    Field("heading", 1, "rad", "abs(yaw change) of the torso"),
    Field("tilt", 1, "rad", "largest abs(roll) or abs(pitch) of the episode"),
    Field("fell", 1, "-", "1 if the episode ended by tilt"),
)


@dataclass
class RewardConfig:
    """Weights of the shaping penalties (see the module docstring); all 0 is the thesis's reward D.

    lateral: per m of sideways drift; heading: per rad of yaw change; tilt: per rad of
    maximum tilt; power: per N m s of actuation (all per planned sample, like D);
    fall: subtracted once per fallen episode (averaged over the E episodes).
    """

    lateral: float = 0.0
    heading: float = 0.0
    tilt: float = 0.0
    power: float = 0.0
    fall: float = 0.0

    def __post_init__(self) -> None:
        for name in ("lateral", "heading", "tilt", "power", "fall"):
            check_number(f"reward.{name}", getattr(self, name), 0.0, 1e3)

    @property
    def shaped(self) -> bool:
        return any((self.lateral, self.heading, self.tilt, self.power, self.fall))

    def reward(self, D: float, power_sum: float, features: np.ndarray, planned_samples: int) -> float:
        """The reward of E episodes: D, their total power sum, their features (E, SHAPING_FEATURES)."""
        if not self.shaped:
            return D
        f = np.atleast_2d(features)
        F = SHAPING_FEATURES
        E = len(f)
        penalty = (
            self.lateral * f[:, F.index("lateral")].sum()
            + self.heading * f[:, F.index("heading")].sum()
            + self.tilt * f[:, F.index("tilt")].sum()
            + self.power * power_sum
        ) / (planned_samples * E)
        return float(D - penalty - self.fall * f[:, F.index("fell")].sum() / E)
