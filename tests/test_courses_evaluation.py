"""The mixed-course evaluation and its report section, on a small run of real walks and on constructed rows."""

import csv
import math

import numpy as np
import pytest

from hexdrake.contract.names import PRESET_NAMES
from hexdrake.experiment.courses import (
    COURSE_COLUMNS,
    CourseEvaluationConfig,
    course_tasks,
    evaluate_courses,
    read_confusion,
    read_course_csv,
    segment_crossings,
    went_off_course,
)
from hexdrake.report.courses import (
    accuracy_intervals,
    accuracy_sentence,
    best_single,
    courses_markdown,
    crossing_seconds,
    paired_crossings,
    paired_d,
    slower_sentence,
    verdict,
)
from hexdrake.report.inference import LogRatio
from hexdrake.report.verdicts import CONTRADICTED, REPRODUCED, UNDECIDED
from hexdrake.robot.hexapod import HexapodParams
from hexdrake.world.course import make_course


def test_segment_crossings_read_the_trajectory():
    course = make_course(0, order=["flat", "rocks"], segment_length=[1.0, 1.0])
    trajectory = np.array([[0.0, 0.0, 0, 0], [5.0, 0.6, 0, 0], [9.0, 1.05, 0, 0], [20.0, 1.6, 0, 0]])
    assert segment_crossings(course, trajectory)[0] == 9.0
    assert math.isnan(segment_crossings(course, trajectory)[1])


def test_a_walk_is_off_the_course_once_its_middle_legs_reach_past_the_side():
    course = make_course(0, order=["flat", "rocks"], segment_length=[1.0, 1.0])
    centers = HexapodParams().range_centers_B()
    half_width, reach = course.bounds_xy[1, 1], abs(centers[:, 1]).max()
    along = np.array([[0.0, 0.0, 0.0, 0.0], [9.0, 1.0, half_width - reach - 0.01, 0.3]])
    assert not went_off_course(course, along, centers)
    along[1, 2] = -(half_width - reach + 0.01)
    assert went_off_course(course, along, centers)


def _row(course, variant, preset, seed, d, crossings=(10.0, 30.0)):
    row = {
        "course": course,
        "variant": variant,
        "preset": preset,
        "search_seed": seed,
        "D": d,
        "S_d": -1.0,
        "P_d": 40.0,
        "distance": d * 500,
        "fell": 0,
        "steered": 1,
        "off_course": 0,
        "switches": 1,
        "seconds": 60.0,
        "policy": "lsa",
        "noise_seed": 7,
        "termination": "time_limit",
        "segments": 2,
        "segment_0": "flat",
        "segment_1": "rocks",
        "crossing_0": crossings[0],
        "crossing_1": crossings[1],
    }
    for k in range(2, 8):
        row[f"segment_{k}"], row[f"crossing_{k}"] = "", float("nan")
    eye = " ".join(str(v) for v in (np.eye(5, dtype=int) * 10).ravel())
    row["estimate_confusion"] = row["active_confusion"] = eye
    return row


def test_the_section_names_the_best_single_and_judges_both_claims():
    rows = []
    rng = np.random.default_rng(0)
    for course in range(10):
        for seed in (0, 1, 2):
            base = 0.002 * (1 + 0.2 * rng.standard_normal())
            for k, preset in enumerate(PRESET_NAMES):
                rows.append(_row(course, "single", preset, seed, base * (0.8 if k else 1.0)))
            switch = base * 1.3 * (1 + 0.02 * rng.standard_normal())  # not a constant ratio: a testable pair
            rows.append(_row(course, "switch", "", seed, switch, crossings=(10.0, 25.0)))
            rows.append(_row(course, "oracle", "", seed, base * 1.35 * (1 + 0.02 * rng.standard_normal())))
    assert best_single(rows) == "flat"
    text = courses_markdown(rows)
    assert "| single (flat) (best single) |" in text
    claims = [line for line in text.splitlines() if line.startswith("| switch's D above")]
    assert claims[0].endswith(f"| {REPRODUCED} |") and claims[1].endswith(f"| {REPRODUCED} |")
    assert crossing_seconds(rows, "switch")["rocks"] == [15.0] * 30
    every = ", ".join(f"{p} (100 % [100.0, 100.0])" for p in PRESET_NAMES)
    assert f"met on {every} and on every" in text
    assert "rocks -5.0 [-5.0, -5.0] (30). The switcher loses time on no preset and gains it on rocks." in text
    assert "held on the centre line by the course following" in text
    rows[0]["steered"], rows[1]["off_course"] = 0, 1
    text = courses_markdown(rows)
    assert "some steered and some not" in text
    assert "| single (bumps) | " in text and text.split("| single (bumps) | ")[1].split(" | ")[5] == "0.03"  # 1 of 30


def test_the_section_says_where_the_switcher_loses_time_and_on_which_policy():
    active = np.eye(5, dtype=np.int64) * 10
    active[3, 3], active[3, 1] = 6, 4
    pairs = {p: [] for p in PRESET_NAMES} | {
        "rocks": [(12.0, 10.0), (13.0, 10.5), (12.5, 10.2)],  # 2.3 s slower, every time: lost
        "flat": [(5.0, 6.0), (5.5, 6.6), (5.2, 6.1)],  # faster every time: gained
        "bumps": [(9.0, 8.0), (8.0, 9.0)],  # either way: no difference
        "stairs": [(9.0, 1.0)],  # one segment: no interval
        "big_bumps": [(5.0, 5.06), (5.0, 5.08), (5.0, 5.07)],  # a little faster every time: gained
    }
    text = slower_sentence(pairs, "big_bumps", active)
    # A bound that excludes 0 by less than 0.05 s is not printed as zero.
    assert "big_bumps -0.1 [-0.1, -0.05] (3)" in text
    assert text.startswith("Crossing the same segments as the best single (big_bumps), paired by course, ")
    assert "flat -1.0 [" in text and "bumps +0.0 [-12.7, +12.7] (2)" in text and "stairs" not in text
    assert text.endswith(
        "The switcher loses time on rocks (2.3 s a segment, on the rocks policy in 60 % of its samples there) "
        "and gains it on flat and big_bumps."
    )
    assert slower_sentence({"bumps": [(9.0, 8.0), (8.0, 9.0)]}, "flat", active).endswith("loses time on no preset.")
    # Whose loss: the oracle, on the rocks policy throughout, loses the same time (the bank's entry is slower), or
    # does not (the estimate is).
    oracle = {"rocks": [(12.1, 10.0), (12.9, 10.5), (12.4, 10.2)]}
    assert "the oracle loses there too, +2.2 s [" in slower_sentence(pairs, "big_bumps", active, oracle)
    assert "than the big_bumps policy)" in slower_sentence(pairs, "big_bumps", active, oracle)
    oracle = {"rocks": [(10.0, 10.0), (10.4, 10.5), (10.3, 10.2)]}
    assert "the oracle does not, +0.0 s [" in slower_sentence(pairs, "big_bumps", active, oracle)


def test_crossings_are_paired_by_course_run_and_segment_over_those_both_crossed():
    fast = _row(0, "switch", "", 0, 0.002, crossings=(10.0, 25.0))
    slow = _row(0, "single", "flat", 0, 0.002, crossings=(12.0, float("nan")))  # never crossed the rocks
    other_run = _row(0, "single", "flat", 1, 0.002, crossings=(1.0, 2.0))  # no switched walk of run 1
    pairs = paired_crossings([fast, slow, other_run], ("switch", ""), ("single", "flat"))
    assert pairs["flat"] == [(10.0, 12.0)] and pairs["rocks"] == []


def test_the_section_says_which_presets_miss_the_accuracy_target_and_by_how_much():
    active = np.eye(5, dtype=np.int64) * 100
    active[1, 1], active[1, 2] = 80, 20  # bumps: 80 % on its own policy, the rest on big bumps'
    active[2, 2], active[2, 1], active[2, 0] = 89, 7, 4
    active[0, 0], active[0, 3] = 896, 104  # flat: 89.6 %, short of the target though it rounds to 90
    text = accuracy_sentence(active)
    assert "met on rocks (100 %), stairs (100 %)" in text
    assert "flat 89.6 %, 0.4 points short (10 % of its samples run the rocks policy)" in text
    assert "bumps 80.0 %, 10.0 points short (20 % of its samples run the big_bumps policy)" in text
    assert "big_bumps 89.0 %, 1.0 points short (7 % of its samples run the bumps policy)" in text


def test_a_course_results_file_is_read_checked(tmp_path):
    rows = [_row(0, "switch", "", 0, 0.002)]
    path = tmp_path / "results.csv"
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, COURSE_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    assert read_course_csv(path)[0]["D"] == 0.002
    text = path.read_text().replace(",switch,", ",teleport,")
    path.write_text(text)
    with pytest.raises(ValueError, match="variant 'teleport'"):
        read_course_csv(path)
    path.write_text("course,variant\n1,switch\n")
    with pytest.raises(ValueError, match="missing column"):
        read_course_csv(path)


def test_a_verdict_says_contradicted_where_the_data_oppose():
    worse = LogRatio(math.log(0.8), 0.02, 20.0, 21, 21, "t")
    assert verdict(worse, 1.0)[0] == CONTRADICTED
    assert verdict(LogRatio(math.log(1.01), 0.05, 20.0, 21, 21, "t"), 1.0)[0] == UNDECIDED


@pytest.mark.slow
def test_a_small_evaluation_writes_every_walk_and_resumes(tmp_path):
    config = CourseEvaluationConfig(courses=1, seconds=6.0, search_seeds=[0], workers=1)
    rows = evaluate_courses(config, tmp_path, progress=False)
    assert len(rows) == len(course_tasks(config)) == 7
    with open(tmp_path / "results.csv") as f:
        assert list(csv.DictReader(f).fieldnames or []) == list(COURSE_COLUMNS)
    assert all(r["distance"] > 0.05 and not r["fell"] and r["steered"] and not r["off_course"] for r in rows)
    for row in rows:  # the samples past the start pad (every 0.1 s), counted for the switched walks only
        counted = read_confusion(row["estimate_confusion"]).sum()
        assert (counted > 0) == (row["variant"] != "single"), row["variant"]
    read = read_course_csv(tmp_path / "results.csv")
    assert [(r["course"], r["variant"], r["preset"]) for r in read] == [
        (r["course"], r["variant"], r["preset"]) for r in rows
    ]
    assert [r["D"] for r in read] == pytest.approx([r["D"] for r in rows], rel=1e-8)  # the CSV's 9 digits
    (tmp_path / "rows" / f"{course_tasks(config)[0].key}.json").unlink()
    # Seven walks are more than a worker's share: they ran in a pool of one; the missing one runs in this process.
    again = evaluate_courses(config, tmp_path, progress=False)  # the same numbers
    assert again == rows


def _switch_row(course, seed, own, other):
    """A switched walk whose bumps samples are `own` on the bumps policy and `other` on big bumps'."""
    row = _row(course, "switch", "", seed, 0.002)
    active = np.eye(5, dtype=int) * 50
    active[1, 1], active[1, 2] = own, other
    row["active_confusion"] = " ".join(str(v) for v in active.ravel())
    return row


def test_the_accuracy_interval_is_over_courses_and_says_when_the_target_is_out_of_reach():
    # Every course misreads the same share: the interval is a point, wholly below the target.
    even = [_switch_row(c, s, 80, 20) for c in range(5) for s in (0, 1, 2)]
    low, high, courses = accuracy_intervals(even)["bumps"]
    assert courses == 5 and low == pytest.approx(0.8) and high == pytest.approx(0.8)
    assert "bumps 80.0 % [80.0, 80.0], 10.0 points short, the whole interval below the target" in accuracy_sentence(
        sum(read_confusion(r["active_confusion"]) for r in even), accuracy_intervals(even)
    )
    # The same pooled share from courses that differ: one course misreads everything, the rest nothing. The
    # three runs of a course are one unit, so their agreement does not narrow the interval.
    uneven = [_switch_row(c, s, 0 if c == 0 else 100, 100 if c == 0 else 0) for c in range(5) for s in (0, 1, 2)]
    low, high, courses = accuracy_intervals(uneven)["bumps"]
    assert courses == 5 and low < 0.5 and high == 1.0
    text = accuracy_sentence(sum(read_confusion(r["active_confusion"]) for r in uneven), accuracy_intervals(uneven))
    assert "bumps 80.0 % [" in text and "whole interval below" not in text
    assert "flat (100 % [100.0, 100.0])" in text
    # One course is no interval.
    assert "bumps" not in accuracy_intervals([_switch_row(0, 0, 80, 20)])


def test_d_is_paired_by_course_averaged_over_the_runs_both_walked():
    rows = [_row(c, "switch", "", s, 0.001 * (c + 1) + 0.0001 * s) for c in (0, 1) for s in (0, 1, 2)]
    rows += [_row(c, "oracle", "", s, 0.002) for c in (0, 1) for s in (0, 1)]  # run 2 walked no oracle
    switch, oracle = paired_d(rows, ("switch", ""), ("oracle", ""))
    assert switch == pytest.approx([0.00105, 0.00205]) and oracle == pytest.approx([0.002, 0.002])
