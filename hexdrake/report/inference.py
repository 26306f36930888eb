"""Ratios between cells on the log scale: estimates, intervals, one-sided tests, power.

A comparison of cell a with cell b is a ratio of a score (D, |S_d|, P_d): every score of
a walking robot has one sign, so the ratio's natural scale is its logarithm, and an
interval computed there and exponentiated is a ratio interval (never a negative bound).

What a cell's replicates are (hexdrake.experiment.results.summarize):
  * a trained policy: its training runs, each the mean over the held-out terrain seeds.
    Its log-scale value is the mean of the runs' logs (the geometric mean of the runs),
    its spread the runs' log standard deviation -- pooled over the policy's cells where
    Bartlett's test does not reject equal variances (`pooled_log_variance`), the cell's own
    otherwise;
  * SA (no training): one controller, so no run variance. Against a trained policy on
    the same held-out terrains its mean over them is a constant (the runs are tested
    against it); against SA on another terrain its terrain seeds are the replicates and the
    ratio of the two means is taken with the delta method (a seed's D can be <= 0).
A run whose mean is <= 0 (a policy that walked backwards on average) has no logarithm: that
cell's comparisons fall back to the ratio of means with the delta method, and say so.

A pair of cells whose every replicate agrees to RELATIVE_TOLERANCE is deterministic: the
difference is a constant, and no test is made (`LogRatio.deterministic`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: Replicates whose log-scale spread is below this are taken as identical (float noise of one deterministic walk).
RELATIVE_TOLERANCE = 1e-6
#: Bartlett's test rejecting equal log variances of a policy's cells at this level keeps each cell's own variance.
POOLING_ALPHA = 0.05
#: The runs per cell a power table searches up to, and the most a campaign here trains.
MAX_RUNS_SEARCHED = 1000
RUNS_CAP = 10


@dataclass(frozen=True)
class Side:
    """One cell's contribution: the log-scale location, its variance per replicate, replicates and degrees of freedom
    of that variance (0 for a constant), and how it was obtained."""

    location: float
    variance: float
    n: int
    df: float
    how: str


@dataclass(frozen=True)
class LogRatio:
    """log(a / b) = `estimate` with standard error `se` on `df` degrees of freedom; `ratio` its exponential with the
    95 % interval [low, high]; `deterministic` when both sides are constants (then `se` is 0 and no test exists)."""

    estimate: float
    se: float
    df: float
    n_a: int
    n_b: int
    test: str

    @property
    def ratio(self) -> float:
        return math.exp(self.estimate) if math.isfinite(self.estimate) else math.nan

    @property
    def deterministic(self) -> bool:
        return math.isfinite(self.estimate) and self.se <= RELATIVE_TOLERANCE

    @property
    def testable(self) -> bool:
        return math.isfinite(self.estimate) and not self.deterministic and math.isfinite(self.df) and self.df >= 1

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        if not self.testable:
            return math.nan, math.nan
        half = float(stats.t.ppf(0.5 + level / 2, self.df)) * self.se
        return math.exp(self.estimate - half), math.exp(self.estimate + half)

    def p_greater(self) -> float:
        """One-sided p of log(a / b) > 0 (a's score larger than b's)."""
        if not self.testable:
            return math.nan
        return float(stats.t.sf(self.estimate / self.se, self.df))

    def p_less(self) -> float:
        if not self.testable:
            return math.nan
        return float(stats.t.cdf(self.estimate / self.se, self.df))

    def minimum_detectable(self, alpha: float, power: float = 0.8) -> float:
        """The smallest ratio (>= 1, either way) a one-sided test at `alpha` detects with `power` at this n."""
        if not self.testable:
            return math.nan
        return math.exp((float(stats.t.ppf(1 - alpha, self.df)) + float(stats.t.ppf(power, self.df))) * self.se)

    @staticmethod
    def none(test: str, n_a: int = 0, n_b: int = 0) -> LogRatio:
        return LogRatio(math.nan, math.nan, math.nan, n_a, n_b, test)


def _finite(values: Sequence[float]) -> np.ndarray:
    return np.asarray([v for v in values if np.isfinite(v)], dtype=float)


def log_values(values: Sequence[float]) -> np.ndarray | None:
    """The logs of |values| when all share one sign and none is 0 (None otherwise)."""
    x = _finite(values)
    if not len(x) or not (np.all(x > 0) or np.all(x < 0)):
        return None
    return np.log(np.abs(x))


def log_spread(values: Sequence[float]) -> tuple[float, int]:
    """(variance of the logs, replicates) of a trained cell's runs; NaN variance for fewer than 2 or no logs."""
    logs = log_values(values)
    if logs is None:
        return math.nan, len(_finite(values))
    return (float(logs.var(ddof=1)) if len(logs) > 1 else math.nan), len(logs)


@dataclass(frozen=True)
class Pooling:
    """A policy's pooled run variance on the log scale over its cells, or why its cells keep their own.

    variance, df: the pooled variance and its degrees of freedom (NaN, 0 when not pooled); cells: how many cells
    entered; bartlett_p: Bartlett's p for equal variances (NaN with fewer than 2 cells); sd_range: the smallest and
    largest cell log-SD; pooled: whether comparisons use the pooled variance."""

    variance: float
    df: float
    cells: int
    bartlett_p: float
    sd_range: tuple[float, float]
    pooled: bool


def pooled_log_variance(cells: Sequence[Sequence[float]]) -> Pooling:
    """Pools the log variance of one policy's cells (each a list of run values) where Bartlett's test allows."""
    logs = [x for x in (log_values(c) for c in cells) if x is not None and len(x) > 1]
    if not logs:
        return Pooling(math.nan, 0.0, 0, math.nan, (math.nan, math.nan), False)
    sds = [float(x.std(ddof=1)) for x in logs]
    df = float(sum(len(x) - 1 for x in logs))
    variance = float(sum((len(x) - 1) * x.var(ddof=1) for x in logs)) / df
    spread = [x for x in logs if x.var(ddof=1) > RELATIVE_TOLERANCE**2]
    bartlett_p = float(stats.bartlett(*spread).pvalue) if len(spread) >= 2 else math.nan
    # A cell without any spread (every run walked the same) is deterministic, not evidence of a small variance.
    pooled = len(spread) == len(logs) and len(logs) >= 2 and math.isfinite(bartlett_p) and bartlett_p >= POOLING_ALPHA
    return Pooling(variance, df, len(logs), bartlett_p, (min(sds), max(sds)), pooled)


def trained_side(values: Sequence[float], pooling: Pooling | None = None) -> Side | None:
    """A trained cell's side: the mean of its runs' logs; its variance pooled (`pooling`) or its own."""
    logs = log_values(values)
    if logs is None:
        return None
    n = len(logs)
    if pooling is not None and pooling.pooled:
        return Side(float(logs.mean()), pooling.variance, n, pooling.df, "pooled")
    variance = float(logs.var(ddof=1)) if n > 1 else math.nan
    if n > 1 and variance <= RELATIVE_TOLERANCE**2:
        return Side(float(logs.mean()), 0.0, n, 0.0, "constant")
    return Side(float(logs.mean()), variance, n, float(n - 1), "own")


def constant_side(value: float) -> Side | None:
    if not math.isfinite(value) or value == 0.0:
        return None
    return Side(math.log(abs(value)), 0.0, 1, 0.0, "constant")


def _combine(a: Side, b: Side, test: str) -> LogRatio:
    va, vb = a.variance / a.n, b.variance / b.n
    if not (math.isfinite(va) and math.isfinite(vb)):
        return LogRatio(a.location - b.location, math.nan, math.nan, a.n, b.n, f"{test}: one run, no spread")
    total = va + vb
    if total <= RELATIVE_TOLERANCE**2:
        return LogRatio(a.location - b.location, 0.0, math.inf, a.n, b.n, "identical in every run")
    # Welch-Satterthwaite over the two variances' own degrees of freedom (a constant side adds none).
    df = total**2 / sum(v**2 / d for v, d in ((va, a.df), (vb, b.df)) if v > 0)
    return LogRatio(a.location - b.location, math.sqrt(total), df, a.n, b.n, test)


def ratio_of_runs(
    a: Sequence[float], b: Sequence[float], pooling_a: Pooling | None = None, pooling_b: Pooling | None = None
) -> LogRatio:
    """Two trained cells: the difference of their runs' mean logs (runs as the unit)."""
    side_a, side_b = trained_side(a, pooling_a), trained_side(b, pooling_b)
    if side_a is None or side_b is None:
        return ratio_of_means(a, b, "a run's mean has the other sign or is 0: ratio of means")
    how = "pooled" if "pooled" in (side_a.how, side_b.how) else "per cell"
    return _combine(side_a, side_b, f"log runs ({how})")


def ratio_to_constant(
    runs: Sequence[float], constant: float, pooling: Pooling | None = None, runs_first: bool = True
) -> LogRatio:
    """A trained cell's runs against a constant (SA's mean on the same terrains); runs / constant, or the inverse."""
    side, fixed = trained_side(runs, pooling), constant_side(constant)
    if side is None or fixed is None or (constant > 0) != (float(np.nanmean(runs)) > 0):
        return LogRatio.none("a run's mean has the other sign or is 0: no log ratio", len(_finite(runs)), 1)
    how = "pooled" if side.how == "pooled" else "per cell"
    if runs_first:
        return _combine(side, fixed, f"log runs vs SA's mean ({how})")
    return _combine(fixed, side, f"SA's mean vs log runs ({how})")


def ratio_of_means(a: Sequence[float], b: Sequence[float], test: str = "ratio of means (delta method)") -> LogRatio:
    """log(mean a / mean b) with the delta method's variance (replicates that may be <= 0 one by one: terrain seeds)."""
    x, y = _finite(a), _finite(b)
    if not len(x) or not len(y) or x.mean() == 0 or y.mean() == 0 or (x.mean() > 0) != (y.mean() > 0):
        return LogRatio.none(f"{test}: means of other signs or 0", len(x), len(y))
    sides = []
    for v in (x, y):
        var = float(v.var(ddof=1)) / float(v.mean()) ** 2 if len(v) > 1 else 0.0
        sides.append(Side(math.log(abs(float(v.mean()))), var, len(v), float(len(v) - 1), "delta"))
    return _combine(sides[0], sides[1], test)


def paired_ratio_of_means(a: Sequence[float], b: Sequence[float]) -> LogRatio:
    """log(mean a / mean b) over pairs (a_i, b_i) of one replicate each (the same terrain seed in two engines).

    The delta method on the pairs: with R = mean a / mean b and d_i = a_i - R b_i, the standard error of log R is
    sd(d) / (sqrt(n) |mean a|) on n - 1 degrees of freedom; what the pair shares (the terrain) cancels. Pairs with a
    non-finite member are left out."""
    pairs = np.asarray([(x, y) for x, y in zip(a, b) if np.isfinite(x) and np.isfinite(y)], dtype=float).reshape(-1, 2)
    n = len(pairs)
    test = "paired ratio of means (delta method)"
    mean_a, mean_b = (float(pairs[:, 0].mean()), float(pairs[:, 1].mean())) if n else (0.0, 0.0)
    if n < 2 or mean_a == 0 or mean_b == 0 or (mean_a > 0) != (mean_b > 0):
        return LogRatio.none(f"{test}: fewer than 2 pairs, or means of other signs or 0", n, n)
    residual = pairs[:, 0] - (mean_a / mean_b) * pairs[:, 1]
    se = float(residual.std(ddof=1)) / (math.sqrt(n) * abs(mean_a))
    if se <= RELATIVE_TOLERANCE:
        return LogRatio(math.log(mean_a / mean_b), 0.0, math.inf, n, n, "identical in every pair")
    return LogRatio(math.log(mean_a / mean_b), se, float(n - 1), n, n, test)


def runs_for_power(
    sd_a: float, sd_b: float, effect: float, alpha: float, power: float = 0.8, b_constant: bool = False
) -> int | None:
    """The smallest number of runs per cell (each side alike; b a constant if `b_constant`) for which a one-sided
    t-test at `alpha` detects the log-ratio `effect` (> 0) with `power`, for run log-SDs `sd_a`, `sd_b`; None if no
    number up to MAX_RUNS_SEARCHED does (or the effect is not positive)."""
    if not (effect > 0 and math.isfinite(sd_a) and (b_constant or math.isfinite(sd_b))):
        return None
    var = sd_a**2 + (0.0 if b_constant else sd_b**2)
    if var <= RELATIVE_TOLERANCE**2:
        return 2
    for n in range(2, MAX_RUNS_SEARCHED + 1):
        se = math.sqrt(var / n)
        df = n - 1 if b_constant else 2 * (n - 1)
        # Noncentral t: the power of the one-sided test at this n.
        got = float(stats.nct.sf(stats.t.ppf(1 - alpha, df), df, effect / se))
        if got >= power:
            return n
    return None
