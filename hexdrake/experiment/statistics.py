"""Statistics of an evaluation grid: per-seed scores, intervals over seeds, paired comparisons.

The unit of replication is the held-out terrain seed: the E observation-noise
episodes on one terrain share its geometry, so they are pooled first (the
Section 2.6 scores of those E episodes, Eq. 2.26-2.29) and the K terrain seeds
give the sample. Intervals are Student-t 95 % intervals of the mean over seeds;
a comparison of two policies on one terrain pairs them seed by seed (both ran on
the same K terrains), with a paired t-test and a bootstrap interval of the mean
difference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from hexdrake.scoring.evaluator import Scores

#: Metrics per terrain seed, and whether larger is better (D: distance per step; S_d: negative, closer to 0 is
#: smoother; P_d: power per distance; distance: m; falls: fraction of episodes that fell).
METRICS: dict[str, bool] = {"D": True, "S_d": True, "P_d": False, "distance": True, "falls": False}


@dataclass(frozen=True)
class Summary:
    """Mean, standard deviation and 95 % interval of a metric over n seeds (NaN seeds left out)."""

    mean: float
    std: float
    low: float
    high: float
    n: int

    @staticmethod
    def of(values: Sequence[float]) -> Summary:
        x = np.asarray([v for v in values if np.isfinite(v)], dtype=float)
        n = len(x)
        if n == 0:
            return Summary(math.nan, math.nan, math.nan, math.nan, 0)
        mean = float(x.mean())
        if n == 1:
            return Summary(mean, math.nan, math.nan, math.nan, 1)
        std = float(x.std(ddof=1))
        half = float(stats.t.ppf(0.975, n - 1)) * std / math.sqrt(n)
        return Summary(mean, std, mean - half, mean + half, n)


def seed_scores(sums: Sequence[np.ndarray], fell: Sequence[bool], planned_samples: int) -> dict[str, float]:
    """The metrics of one terrain seed's E episodes (Section 2.6 scores pooled over them)."""
    scores = Scores.from_sums(list(sums), planned_samples)
    return {"D": scores.D, "S_d": scores.S_d, "P_d": scores.P_d, "distance": scores.distance,
            "falls": float(np.mean(fell)) if len(fell) else math.nan}


@dataclass(frozen=True)
class Paired:
    """a - b over the seeds both have: mean difference, bootstrap 95 % interval, paired t-test p-value."""

    mean: float
    low: float
    high: float
    p_value: float
    n: int

    @property
    def significant(self) -> bool:
        return self.n >= 2 and self.p_value < 0.05


def paired(a: dict[int, float], b: dict[int, float], resamples: int = 10_000, seed: int = 0) -> Paired:
    """Compares two policies' per-seed values on the terrain seeds they share."""
    common = sorted(k for k in a if k in b and np.isfinite(a[k]) and np.isfinite(b[k]))
    if not common:
        return Paired(math.nan, math.nan, math.nan, math.nan, 0)
    diff = np.array([a[k] - b[k] for k in common])
    mean = float(diff.mean())
    if len(diff) < 2:
        return Paired(mean, math.nan, math.nan, math.nan, len(diff))
    rng = np.random.default_rng(seed)
    boot = diff[rng.integers(0, len(diff), size=(resamples, len(diff)))].mean(axis=1)
    low, high = (float(v) for v in np.quantile(boot, [0.025, 0.975]))
    if np.all(diff == diff[0]):
        p = 0.0 if diff[0] != 0 else 1.0
    else:
        p = float(stats.ttest_rel([a[k] for k in common], [b[k] for k in common]).pvalue)
    return Paired(mean, low, high, p, len(diff))
