"""Statistics of an evaluation grid: replicates per cell, intervals, comparisons, Holm's correction.

The unit of replication is the training run. A trained policy's cell (policy x
terrain x speed) has one replicate per CMA-ES search seed: the run's mean over the
held-out terrain seeds of the per-terrain-seed scores (the E observation-noise
episodes on one terrain pooled first, Eq. 2.26-2.29). SA has no training: its
replicates are the held-out terrain seeds on rough ground, and on flat ground -- one
terrain whatever the seed, the seeds differing only in sensor noise -- a single value.

Intervals are Student-t 95 % intervals of the mean over the replicates. A
comparison of two cells (`compare`) is a Welch t-test between their replicates; where
one side is a single value (SA on flat; SA against a trained policy on the same
terrains, whose mean is then the reference) it is a one-sample t-test of the other
side against it; replicates without any spread give no test (p NaN), never p = 0.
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
    """Mean, standard deviation and 95 % interval of a metric over n replicates (NaN ones left out)."""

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
    return {
        "D": scores.D,
        "S_d": scores.S_d,
        "P_d": scores.P_d,
        "distance": scores.distance,
        "falls": float(np.mean(fell)) if len(fell) else math.nan,
    }


@dataclass(frozen=True)
class Comparison:
    """a - b: mean difference with its 95 % interval, two-sided p-value, the ratio mean(a) / mean(b) with the
    interval of the difference carried over to it (b's mean taken as fixed), replicate counts and the test."""

    mean: float
    low: float
    high: float
    p_value: float
    n_a: int
    n_b: int
    ratio: float
    ratio_low: float
    ratio_high: float
    test: str

    @staticmethod
    def none(n_a: int = 0, n_b: int = 0, test: str = "none") -> Comparison:
        nan = math.nan
        return Comparison(nan, nan, nan, nan, n_a, n_b, nan, nan, nan, test)


def _finite(values: Sequence[float]) -> np.ndarray:
    return np.asarray([v for v in values if np.isfinite(v)], dtype=float)


def compare(a: Sequence[float], b: Sequence[float]) -> Comparison:
    """Compares the replicates of two cells (see the module docstring for the test chosen)."""
    x, y = _finite(a), _finite(b)
    if not len(x) or not len(y):
        return Comparison.none(len(x), len(y))
    diff = float(x.mean() - y.mean())
    if len(x) == 1 and len(y) == 1:
        return _with_ratio(diff, math.nan, math.nan, math.nan, x, y, "one value each: no test")
    if len(y) == 1 or len(x) == 1:
        sample, sign = (x - y[0], 1.0) if len(y) == 1 else (y - x[0], -1.0)
        n = len(sample)
        std = float(sample.std(ddof=1))
        if std == 0.0:
            return _with_ratio(diff, math.nan, math.nan, math.nan, x, y, "one-sample t: no spread")
        se = std / math.sqrt(n)
        half = float(stats.t.ppf(0.975, n - 1)) * se
        p = _two_sided_p(float(sample.mean()) / se, n - 1)
        low, high = sorted((sign * (float(sample.mean()) - half), sign * (float(sample.mean()) + half)))
        return _with_ratio(diff, low, high, p, x, y, "one-sample t")
    va, vb = float(x.var(ddof=1)) / len(x), float(y.var(ddof=1)) / len(y)
    if va + vb == 0.0:
        return _with_ratio(diff, math.nan, math.nan, math.nan, x, y, "Welch t: no spread")
    df = (va + vb) ** 2 / (va**2 / (len(x) - 1) + vb**2 / (len(y) - 1))
    half = float(stats.t.ppf(0.975, df)) * math.sqrt(va + vb)
    p = _two_sided_p(diff / math.sqrt(va + vb), df)
    return _with_ratio(diff, diff - half, diff + half, p, x, y, "Welch t")


def _two_sided_p(t: float, df: float) -> float:
    """The two-sided p-value of Student's t statistic `t` with `df` degrees of freedom."""
    return float(2.0 * stats.t.sf(abs(t), df))


def _with_ratio(diff: float, low: float, high: float, p: float, x: np.ndarray, y: np.ndarray, test: str) -> Comparison:
    base = float(y.mean())
    if base == 0.0:
        return Comparison(diff, low, high, p, len(x), len(y), math.nan, math.nan, math.nan, test)
    ratio = float(x.mean()) / base
    lo, hi = sorted((1.0 + low / base, 1.0 + high / base)) if math.isfinite(low) else (math.nan, math.nan)
    return Comparison(diff, low, high, p, len(x), len(y), ratio, lo, hi, test)


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error) for the finite ones; NaN stays NaN."""
    finite = [(p, i) for i, p in enumerate(p_values) if math.isfinite(p)]
    adjusted = [math.nan] * len(p_values)
    m = len(finite)
    running = 0.0
    for rank, (p, i) in enumerate(sorted(finite)):
        running = max(running, min(1.0, (m - rank) * p))
        adjusted[i] = running
    return adjusted
