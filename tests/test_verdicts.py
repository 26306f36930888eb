"""The report's inference: log-ratio comparisons, pooling, intersection-union claims, Holm, verdict kinds, power."""

import math

import numpy as np
import pytest
from scipy import stats

from hexdrake.report.claims import Check
from hexdrake.report.inference import (
    pooled_log_variance,
    ratio_of_means,
    ratio_of_runs,
    ratio_to_constant,
    runs_for_power,
)
from hexdrake.report.primary import comparison_key, primary_claims
from hexdrake.report.verdicts import (
    BY_CONSTRUCTION,
    CONTRADICTED,
    OPPOSITE,
    REPRODUCED,
    UNDECIDED,
    UNTESTABLE,
    Judged,
    judge_family,
)


def _runs(mean: float, spread: float, n: int, seed: int) -> list[float]:
    return list(mean * np.exp(np.random.default_rng(seed).normal(0.0, spread, n)))


def test_a_ratio_interval_is_a_ratio_and_holds_the_estimate():
    for seed in range(20):
        a, b = _runs(1.0, 0.8, 3, seed), _runs(1.2, 0.8, 3, seed + 100)
        r = ratio_of_runs(a, b)
        low, high = r.interval()
        assert 0 < low < r.ratio < high
        assert r.ratio == pytest.approx(stats.gmean(a) / stats.gmean(b))


def test_a_clear_gain_is_reproduced_and_a_clear_loss_contradicted():
    a, b = _runs(2.0, 0.05, 5, 1), _runs(1.0, 0.05, 5, 2)
    gain = Judged(Check("t", "", "x", "y", "flat", "D"), ratio_of_runs(a, b))
    loss = Judged(Check("t", "", "y", "x", "flat", "D"), ratio_of_runs(b, a))
    # P_d: smaller is better, so a / b < 1 is the claim's side.
    cheaper = Judged(Check("t", "", "y", "x", "flat", "P_d"), ratio_of_runs(b, a))
    verdicts = judge_family(["gain", "loss", "cheaper"], [[gain], [loss], [cheaper]], ["", "", ""])
    assert [v.verdict for v in verdicts] == [REPRODUCED, CONTRADICTED, REPRODUCED]


def test_a_conjunction_is_as_strong_as_its_weakest_comparison():
    strong = Judged(
        Check("t", "", "x", "y", "flat", "D"), ratio_of_runs(_runs(2.0, 0.05, 5, 3), _runs(1.0, 0.05, 5, 4))
    )
    weak = Judged(Check("t", "", "x", "y", "rocks", "D"), ratio_of_runs(_runs(1.05, 0.3, 5, 5), _runs(1.0, 0.3, 5, 6)))
    both, alone = judge_family(["both", "strong"], [[strong, weak], [strong]], ["", ""])
    assert both.p == pytest.approx(max(strong.p_for, weak.p_for))
    assert alone.verdict == REPRODUCED and both.verdict in (UNDECIDED, OPPOSITE)
    assert both.weakest() is weak
    assert both.minimum_detectable(0.05) > 1.0


def test_identical_runs_are_a_constant_not_evidence():
    sa_th = [1.518, 1.518 * (1 + 1e-9), 1.518 * (1 - 1e-9)]
    ratio = ratio_to_constant(sa_th, 1.504)
    assert ratio.deterministic and not ratio.testable and math.isnan(ratio.p_greater())
    judged = Judged(Check("t", "", "sa_th", "sa", "flat", "D"), ratio)
    [verdict] = judge_family(["constant"], [[judged]], [""])
    assert verdict.verdict == UNTESTABLE and "constant +0.93 %" in verdict.note


def test_a_claim_by_construction_is_never_counted():
    judged = Judged(
        Check("t", "", "x", "y", "flat", "D"), ratio_of_runs(_runs(2.0, 0.05, 5, 1), _runs(1.0, 0.05, 5, 2))
    )
    by, counted = judge_family(["by", "counted"], [[judged], [judged]], ["follows from the method", ""])
    assert by.verdict == BY_CONSTRUCTION and math.isnan(by.p_holm)
    # Holm over one tested claim: the adjusted p equals the raw one.
    assert counted.p_holm == pytest.approx(counted.p)


def test_negative_terrain_seeds_go_through_the_ratio_of_means():
    per_seed = [0.5, -0.03, 0.4, 0.6, 0.2]
    r = ratio_of_means(per_seed, [1.0])
    low, high = r.interval()
    assert r.ratio == pytest.approx(np.mean(per_seed)) and 0 < low < high


def test_run_variance_is_pooled_only_where_bartlett_allows():
    even = [_runs(1.0, 0.1, 5, s) for s in range(4)]
    uneven = [_runs(1.0, 0.01, 5, 10), _runs(1.0, 0.5, 5, 11), _runs(1.0, 0.02, 5, 12)]
    assert pooled_log_variance(even).pooled and pooled_log_variance(even).df == 16
    assert not pooled_log_variance(uneven).pooled
    constant = even + [[1.0, 1.0, 1.0]]
    assert not pooled_log_variance(constant).pooled


def test_the_power_tables_runs_reach_the_power_they_promise():
    sd, effect, alpha = 0.2, math.log(1.3), 0.01
    n = runs_for_power(sd, sd, effect, alpha)
    assert n is not None and n > 2
    rng = np.random.default_rng(0)

    def power(runs: int) -> float:
        hits = 0
        for _ in range(3000):
            a, b = rng.normal(effect, sd, runs), rng.normal(0.0, sd, runs)
            hits += stats.ttest_ind(a, b, alternative="greater").pvalue < alpha
        return hits / 3000

    assert power(n) >= 0.77 and power(n - 1) < 0.8
    assert runs_for_power(sd, sd, 2 * effect, alpha) < n
    assert runs_for_power(sd, sd, -effect, alpha) is None


def test_the_primary_family_judges_no_comparison_twice():
    keys = [comparison_key(c) for claim in primary_claims() for c in claim.comparisons]
    assert len(keys) == len(set(keys))
    counted = [c for c in primary_claims() if c.counted]
    assert 12 <= len(counted) <= 20


def test_a_claim_that_holds_says_whether_its_effect_is_the_thesiss_size():
    from hexdrake.report.claims import Check
    from hexdrake.report.conclusions import _effect_size_sentence
    from hexdrake.report.inference import LogRatio
    from hexdrake.report.verdicts import Judged

    check = Check("f", "", "sa_th", "sa", "flat", "D")

    def judged(ratio: float, se: float) -> Judged:
        return Judged(check, LogRatio(math.log(ratio), se, 10.0, 5, 5, "log runs"))

    assert _effect_size_sentence(judged(1.01, 0.001), 1.14).startswith(
        " The effect is smaller than the thesis's: its 1.14"
    )
    assert _effect_size_sentence(judged(6.4, 0.03), 2.19).startswith(" The effect is larger than the thesis's")
    assert _effect_size_sentence(judged(1.15, 0.1), 1.14) == ""  # the interval holds the thesis's number
    assert "on the other side of 1" in _effect_size_sentence(judged(1.2, 0.01), 0.9)
    assert _effect_size_sentence(judged(1.2, 0.01), math.nan) == ""
