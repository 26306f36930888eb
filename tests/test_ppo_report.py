"""The PPO section's reading of its numbers: the claims' verdicts, the crossover of the learning curves, the fall
times. Synthetic episode rows and curve points, so each case is one the section must get right."""

from __future__ import annotations

import math

import pytest

from hexdrake.report.ppo import crossover_seconds, fall_times, optimizer_claims, ppo_claims
from hexdrake.report.summary import summarize


def _episode(policy: str, run: int, seed: int, distance: float, fell: bool, samples: int = 500) -> dict:
    return {
        "group": "grid",
        "policy": policy,
        "terrain": "flat",
        "speed": 1.0,
        "search_seed": run,
        "terrain_seed": seed,
        "noise_seed": 0,
        "seconds": 10.0,
        "error": "",
        "d": distance,
        "acc_sum": 1.0e3 * distance + 10.0 * run,
        "power_sum": 40.0 * distance + run,
        "samples": samples,
        "fell": int(fell),
    }


def _cells(lua_falls: list[bool]) -> dict:
    rows = []
    for run in range(3):
        for seed in (1000, 1001):
            rows.append(_episode("ppo_lsa", run, seed, 0.8 + 0.01 * run + 0.001 * (seed - 1000), False))
            rows.append(_episode("ppo_lua", run, seed, 3.0 + 0.5 * run, lua_falls[run], 300 if lua_falls[run] else 500))
            rows.append(_episode("lsa", run, seed, 0.9 + 0.02 * run, False))
            rows.append(_episode("lua", run, seed, 2.0 + 0.3 * run, False))
    return summarize(rows)


def _curve(policy: str, points: list[tuple[float, float]], seeds=(0, 1)) -> list[dict]:
    return [
        {
            "policy": policy,
            "terrain": "flat",
            "search_seed": s,
            "trainer": "ppo",
            "simulated_seconds": x,
            "exploring": y,
            "shipped": y,
        }
        for s in seeds
        for x, y in points
    ]


def test_the_crossover_is_the_first_point_where_end_to_end_passes_structured():
    structured = _curve("ppo_lsa", [(10.0, 1.0), (20.0, 1.0), (30.0, 1.0), (40.0, 1.0)])
    passes = _curve("ppo_lua", [(10.0, 0.2), (20.0, 0.9), (30.0, 1.5), (40.0, 0.8)])
    assert crossover_seconds(structured + passes, "flat") == 30.0
    never = _curve("ppo_lua", [(10.0, 0.2), (20.0, 0.9), (30.0, 0.95), (40.0, 0.99)])
    assert math.isnan(crossover_seconds(structured + never, "flat"))


def test_a_fall_ends_at_its_share_of_the_planned_samples():
    rows = [
        _episode("ppo_lua", 0, 1000, 3.0, True, samples=300),
        _episode("ppo_lua", 0, 1001, 3.0, False),
        _episode("ppo_lsa", 0, 1000, 1.0, True, samples=100),
    ]
    assert fall_times(rows, "ppo_lua", "flat") == [pytest.approx(6.0)]  # 300 of 500 samples of 10 s


def test_falls_without_spread_are_said_so_and_never_counted_as_holding():
    claims = {c["claim"].split(" (")[0]: c for c in ppo_claims(_cells([True, True, True]), [], ["flat"])}
    falls = claims["PPO-end-to-end falls more often than PPO-structured"]
    assert falls["verdict"] == "untestable at this n (identical in every run, as claimed)"
    # With spread over the runs the same claim gets a t-test, and its verdict one of the tested ones.
    claims = {c["claim"].split(" (")[0]: c for c in ppo_claims(_cells([True, False, True]), [], ["flat"])}
    falls = claims["PPO-end-to-end falls more often than PPO-structured"]
    assert math.isfinite(falls["p_holm"]) and falls["verdict"] in ("reproduced", "consistent but undecided")


def test_the_same_network_under_both_optimizers_is_compared_per_metric():
    rows = optimizer_claims(_cells([True, True, True]), ["flat"])
    by = {(r["network"], r["metric"]): r for r in rows}
    assert set(by) == {("lsa", "D"), ("lsa", "falls"), ("lua", "D"), ("lua", "falls")}
    # ppo_lua walks further than lua in every run (3.0-4.0 m against 2.0-2.6 m): a positive difference.
    assert by["lua", "D"]["comparison"].mean > 0
    assert by["lua", "falls"]["verdict"] == "untestable at this n (PPO higher in every run)"
    assert by["lsa", "falls"]["verdict"] == "untestable at this n (no test)"  # neither ever falls


def test_structured_overtaken_at_cma_es_budget_is_said_so():
    curves = _curve("ppo_lsa", [(10.0, 1.0), (20.0, 1.0)], seeds=(0, 1, 2)) + _curve(
        "ppo_lua", [(10.0, 0.5), (20.0, 2.0)], seeds=(0, 1, 2)
    )
    curves += [dict(row, policy="lsa", trainer="cma_es") for row in _curve("lsa", [(20.0, 1.0)])]
    (faster,) = [c for c in ppo_claims(_cells([True, True, True]), curves, ["flat"]) if c.get("by_construction")]
    assert faster["verdict"] == "overtaken (not counted)"
    curves = [dict(row, simulated_seconds=10.0) if row["policy"] == "lsa" else row for row in curves]
    (faster,) = [c for c in ppo_claims(_cells([True, True, True]), curves, ["flat"]) if c.get("by_construction")]
    assert faster["verdict"] == "by construction (not counted)"


def test_a_cells_interval_stops_where_its_metric_does():
    from hexdrake.report.ppo import _value

    summary = _cells([True, False, False])  # one run of three falls on both seeds: a share near 0 with a wide spread
    falls = summary[("ppo_lua", "flat", 1.0)]["summary"]["falls"]
    assert falls.low < 0, "a t interval over three runs of 1, 0, 0 reaches below 0"
    text = _value(summary, "ppo_lua", "flat", "falls")
    assert text == f"{falls.mean:.4g} [0, {min(falls.high, 1.0):.4g}] (3 runs)"
    assert _value(summary, "ppo_lua", "flat", "D").startswith(
        f"{summary[('ppo_lua', 'flat', 1.0)]['summary']['D'].mean * 1000:.4g} ["
    )


def test_a_difference_of_fall_shares_stops_at_one():
    from hexdrake.report.ppo import _difference

    summary = _cells([True, True, False])  # PPO's LUA falls in two runs of three, PPO's LSA never
    row = next(c for c in ppo_claims(summary, [], ["flat"]) if c.get("metric") == "falls")
    assert row["comparison"].high > 1, "the raw t interval of 1, 1, 0 against 0, 0, 0 reaches past 1"
    assert _difference(row).startswith(f"{row['comparison'].mean:+.3g} [{row['comparison'].low:+.3g}, +1]")
