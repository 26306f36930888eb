"""Does a minute's walk of a course stay on it, with and without course following?

Run: python bench/study_course_following.py [--courses 200 ... 214] [--search-seeds 0 1] [--seconds 60]

The movement generator walks in the measured torso's yaw frame, so yaw from slip turns the walk for good
(hexdrake.control.steering). This study walks each fitting course (hexdrake.common.seeds.COURSE_FIT: no
evaluation reads them) with the bank of `--policy`'s trained files of each training run, switched on the true
segment (the oracle: the estimate then plays no part), forward for `--seconds`, once as commanded and once held on
the line y = 0 by the course following. Per setting it prints: the walks, their falls, how many came so near a side
that a middle leg's range centre was past it (off the side; hexdrake.experiment.courses.went_off_course) and the
falls among those, the median and the largest of each walk's largest |yaw| and |y|, and the mean distance
walked along x. Pairs share course, training run and observation noise.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from hexdrake.common.seeds import COURSE_FIT, course_noise_seed
from hexdrake.control.steering import SteeringConfig
from hexdrake.experiment.courses import CourseEvaluationConfig, went_off_course
from hexdrake.learning.parameters import read_policy_bank
from hexdrake.simulation.diagram import build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.world.course import Course


def walk(course_seed: int, search_seed: int, steer: SteeringConfig | None, config: CourseEvaluationConfig) -> dict:
    switched = dataclasses.replace(config.switched_walk(course_seed, "oracle"), steer=steer)
    bank = read_policy_bank(config.params_dir, switched, search_seed)
    walking = build_walking_diagram(bank.walk)
    episode = Episode(walking)
    episode.set_parameters(bank.theta)
    result = episode.run(noise_seed=course_noise_seed(course_seed))
    assert isinstance(walking.terrain, Course)
    trajectory = result.trajectory
    return {
        "fell": result.fell,
        "off": went_off_course(walking.terrain, trajectory, bank.walk.robot.range_centers_B()),
        "yaw": float(np.abs(trajectory[:, 3]).max()),
        "y": float(np.abs(trajectory[:, 2]).max()),
        "x": float(trajectory[-1, 1]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--courses", type=int, nargs="+", default=list(COURSE_FIT[:15]))
    parser.add_argument("--search-seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--policy", default="lsa")
    args = parser.parse_args()
    config = CourseEvaluationConfig(seconds=args.seconds, policy=args.policy)
    for name, steer in (("as commanded", None), ("course following", SteeringConfig())):
        start = time.perf_counter()
        walks = [walk(c, k, steer, config) for c in args.courses for k in args.search_seeds]
        fell = [w["fell"] for w in walks]
        off = [w["off"] for w in walks]
        yaw, y = np.array([w["yaw"] for w in walks]), np.array([w["y"] for w in walks])
        print(
            f"{name}: {len(walks)} walks of {args.seconds:g} s, {sum(fell)} fell, {sum(off)} off the side "
            f"({sum(f and o for f, o in zip(fell, off))} of the falls); largest |yaw| median {np.median(yaw):.2f} "
            f"max {yaw.max():.2f} rad, largest |y| median {np.median(y):.2f} max {y.max():.2f} m; "
            f"x walked {np.mean([w['x'] for w in walks]):.2f} m  [{time.perf_counter() - start:.0f} s]",
            flush=True,
        )


if __name__ == "__main__":
    main()
