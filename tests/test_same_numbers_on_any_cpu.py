"""The same episodes give the same bits whichever CPU kernels the machine's libraries pick.

A machine differs from another in which kernels OpenBLAS runs (`OPENBLAS_CORETYPE`), which SIMD loops numpy
dispatches to (`NPY_DISABLE_CPU_FEATURES`) and which CPU numba compiles for (`NUMBA_CPU_NAME`). Each of these
is forced here, one at a time, on the machine the suite runs on, and the episodes' JSON must be identical to
the last bit. The episodes are the ones where a last-bit change shows most: LUA and PPO's end-to-end network
on rocks (chaotic: a last bit becomes a percent of distance), LSA on the stairs, LSA with the numpy generator
of the joint-FK feedback, and SA.

What this cannot force: glibc's libm and Drake pick FMA code paths on CPUs that have FMA (docs/physics.md,
"The same numbers on any machine"); a CPU without FMA walks other numbers.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "models" / "policies"
SECONDS = "4"
EPISODES = [
    ["--policy", "lua", "--terrain", "rocks", "--params", str(POLICIES / "lua_rocks_s0.npz")],
    # The flat-ground file on rocks: what is compared is the network's arithmetic in a chaotic walk, not its gait.
    ["--policy", "ppo_lua", "--terrain", "rocks", "--params", str(POLICIES / "ppo_lua_flat_s0.npz")],
    ["--policy", "lsa", "--terrain", "stairs", "--params", str(POLICIES / "lsa_stairs_s0.npz")],
    [
        "--policy",
        "lsa",
        "--terrain",
        "rocks",
        "--feedback",
        "joint_fk_stance",
        "--params",
        str(POLICIES / "joint_fk_stance" / "lsa_rocks_s0.npz"),
    ],
    ["--policy", "sa", "--terrain", "big_bumps"],
]
#: Walks every episode of argv[1] (a JSON list of argument lists) through the walk command, one JSON line each.
_WALK_ALL = """
import json, sys
from hexdrake.commands.walk import main
for arguments in json.loads(sys.argv[1]):
    assert main([*arguments, "--json"]) == 0
"""
#: The fields of a walk's JSON that are wall-clock measurements, not the episode's numbers.
TIMING = ("wall_seconds", "real_time_factor")
#: OpenBLAS's x86-64 kernels with the CPU flags each needs (its DYNAMIC_ARCH names).
OPENBLAS_CORES = {
    "Prescott": {"sse3"},
    "Nehalem": {"sse4_2"},
    "Sandybridge": {"avx"},
    "Haswell": {"avx2", "fma"},
    "SkylakeX": {"avx512f"},
}


def _cpu_flags() -> set[str]:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def _walk(environment: dict[str, str]) -> list[dict]:
    seeded = [[*e, "--seed", "1000", "--noise-seed", "94000", "--seconds", SECONDS] for e in EPISODES]
    run = subprocess.run(
        [sys.executable, "-c", _WALK_ALL, json.dumps(seeded)],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=ROOT,
        env={**_base_environment(), **environment},
    )
    assert run.returncode == 0, run.stderr[-2000:]
    walks = [json.loads(line) for line in run.stdout.strip().splitlines()]
    assert len(walks) == len(EPISODES)
    return [{k: v for k, v in walk.items() if k not in TIMING} for walk in walks]


def _base_environment() -> dict[str, str]:
    import os

    keep = {
        k: v
        for k, v in os.environ.items()
        if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")
    }
    return keep


def _variants() -> dict[str, dict[str, str]]:
    flags = _cpu_flags()
    variants = {
        f"OPENBLAS_CORETYPE={core}": {"OPENBLAS_CORETYPE": core}
        for core, needs in OPENBLAS_CORES.items()
        if needs <= flags
    }
    variants["NPY_DISABLE_CPU_FEATURES=X86_V3 X86_V4"] = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"}
    variants["NUMBA_CPU_NAME=generic"] = {"NUMBA_CPU_NAME": "generic"}
    return variants


@pytest.fixture(scope="module")
def reference_walks() -> list[dict]:
    return _walk({})


def test_the_cpu_runs_at_least_two_openblas_kernels():
    assert sum(needs <= _cpu_flags() for needs in OPENBLAS_CORES.values()) >= 2


@pytest.mark.slow
@pytest.mark.parametrize("variant", list(_variants()))
def test_episodes_are_bit_identical_whichever_kernels_the_cpu_runs(variant, reference_walks):
    walks = _walk(_variants()[variant])
    for arguments, got, want in zip(EPISODES, walks, reference_walks):
        assert got == want, (variant, " ".join(arguments[:4]))


@pytest.mark.slow
def test_a_training_asks_the_same_candidates_whichever_kernel_the_machine_would_pick(tmp_path):
    # pycma's covariance adaptation goes through BLAS; unpinned, the Haswell and Sandybridge kernels make its
    # candidates differ from the third generation on. The command pins one kernel (hexdrake.common.blas).
    zs = []
    for core in ("Haswell", "Sandybridge") if {"avx2", "fma"} <= _cpu_flags() else ("Sandybridge", "Nehalem"):
        out = tmp_path / core
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "hexdrake.train",
                "--policy",
                "lsa",
                "--terrain",
                "flat",
                "--search-seed",
                "1",
                "--terrain-seeds",
                "0",
                "--generations",
                "5",
                "--population",
                "6",
                "--seconds",
                "0.3",
                "--workers",
                "1",
                "--no-compare",
                "--out",
                str(out),
            ],
            capture_output=True,
            text=True,
            timeout=600,
            cwd=ROOT,
            env={**_base_environment(), "OPENBLAS_CORETYPE": core},
        )
        assert run.returncode == 0, run.stderr[-2000:]
        import numpy as np

        with np.load(out / "checkpoint.npz") as checkpoint:
            zs.append(checkpoint["z"])
    assert zs[0].shape == (5, 6, 61)
    assert zs[0].tobytes() == zs[1].tobytes()
