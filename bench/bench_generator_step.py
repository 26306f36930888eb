"""Generator-step benchmark: one movement-generator step (Algorithm 1) in the library's compiled stages against
the numpy oracle of tests/reference/movement.py, for each feedback and IK, on the same states and inputs.

Run: python bench/bench_generator_step.py [--terrain bumps] [--ticks 100] [--repeats 3]

The states and inputs are those of the first `--ticks` generator ticks of an SA walk (seed 0) under each
setting; both paths step every one of them, timed in one run (the least of `--repeats` passes, us per step), and
their new states are compared bit for bit.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
from bench_foundation import best_of  # bench/ is the script's directory

from hexdrake.simulation.diagram import WalkConfig
from hexdrake.world.terrain import PRESET_NAMES

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the oracle and the tick stepper live in tests/
from tests.reference.movement import generator_step  # noqa: E402
from tests.ticks import between_ticks  # noqa: E402

SETTINGS = (
    ("registration", "analytic"),
    ("joint_fk", "analytic"),
    ("joint_fk_stance", "analytic"),
    ("registration", "ccd"),
    ("joint_fk_stance", "ccd"),
)


def recorded_ticks(walk: WalkConfig, ticks: int):
    """(generator, [(state, inputs, joint_state)]) at the first `ticks` generator ticks of `walk`."""
    calls = []
    generator = None
    for walking, root in between_ticks(walk, (ticks + 1) * walk.generator.period):
        generator = walking.generator
        c = generator.GetMyContextFromRoot(root)
        x = c.get_discrete_state(generator._state_index).value().copy()
        inputs, joint_state = generator.step_inputs(c)
        inputs = tuple(v.copy() if isinstance(v, np.ndarray) else v for v in inputs)
        calls.append((x, inputs, None if joint_state is None else joint_state.copy()))
    return generator, calls


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--terrain", default="bumps", choices=PRESET_NAMES)
    parser.add_argument("--ticks", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    print(
        f"generator step, SA on {args.terrain} (seed 0), the first {args.ticks} ticks; us per step, least of "
        f"{args.repeats}"
    )
    print(f"{'feedback':16s} {'ik':9s} {'numpy oracle':>13s} {'compiled':>9s} {'ratio':>7s} {'same bits':>10s}")
    for feedback, ik in SETTINGS:
        walk = WalkConfig(terrain=args.terrain, policy="sa", seed=0)
        walk = dataclasses.replace(walk, generator=dataclasses.replace(walk.generator, feedback=feedback, ik=ik))
        generator, calls = recorded_ticks(walk, args.ticks)
        step = generator._step
        step.step(calls[0][0], *calls[0][1], calls[0][2])  # compiled and loaded outside the timing

        def library(step=step, calls=calls):
            return [step.step(x, *inputs, joints) for x, inputs, joints in calls]

        def oracle(generator=generator, calls=calls):
            return [
                generator_step(generator.params, generator.config, x, *inputs, joint_state=joints)
                for x, inputs, joints in calls
            ]

        t_oracle, t_library = best_of(oracle, args.repeats), best_of(library, args.repeats)
        same = all(np.array_equal(a, b) for a, b in zip(library(), oracle()))
        n = len(calls)
        print(
            f"{feedback:16s} {ik:9s} {t_oracle / n * 1e6:13.1f} {t_library / n * 1e6:9.1f} "
            f"{t_oracle / t_library:7.1f} {str(same):>10s}",
            flush=True,
        )


if __name__ == "__main__":
    main()
