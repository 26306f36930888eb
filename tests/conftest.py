import glob
import os
import shutil
import sys
import tempfile

import numpy as np
import pytest

from hexdrake.robot.hexapod import HexapodParams


@pytest.fixture(scope="session", autouse=True)
def ray_sessions_in_a_scratch_folder():
    """Ray writes each local session under $RAY_TMPDIR (default /tmp/ray) and never removes it: the suite's go to
    a folder of its own, removed at the end. The path stays short: Ray's socket paths must fit 107 characters."""
    folder = tempfile.mkdtemp(prefix="hxray")
    before = os.environ.get("RAY_TMPDIR")
    os.environ["RAY_TMPDIR"] = folder
    yield folder
    if before is None:
        os.environ.pop("RAY_TMPDIR", None)
    else:
        os.environ["RAY_TMPDIR"] = before
    # Ray's driver in this process would write its session folder again at exit (its atexit shutdown): shut it
    # down first.
    ray = sys.modules.get("ray")
    if ray is not None and hasattr(ray, "shutdown"):
        ray.shutdown()
    shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="session")
def params() -> HexapodParams:
    return HexapodParams()


@pytest.fixture(scope="session")
def other_params() -> HexapodParams:
    """A robot with other link lengths, mounting positions and DH offsets."""
    return HexapodParams(
        coxa_positions=[
            [0.15, 0.08, 0.01],
            [0.02, 0.12, -0.01],
            [-0.14, 0.07, 0.0],
            [0.16, -0.07, 0.0],
            [-0.01, -0.11, 0.01],
            [-0.13, -0.08, -0.02],
        ],
        coxa_yaws=list(np.radians([30, 85, 150, -40, -95, -140])),
        dh_a=[0.05, 0.12, 0.19],
        dh_theta=[0.1, -0.2, np.pi / 2 + 0.15],
        dh_d=[0.01, 0.0, 0.0],
        range_center_distance=0.2,
    )


def reachable_configurations(params: HexapodParams, n: int, seed: int) -> np.ndarray:
    """Random joint angles (n, 6, 3) on the IK's branch: within limits, knee up, foot outward."""
    rng = np.random.default_rng(seed)
    lo = np.array(params.joint_lower, dtype=float)
    hi = np.array(params.joint_upper, dtype=float)
    theta = params.dh[:, 0]
    out = []
    while sum(len(o) for o in out) < n:
        q = rng.uniform(lo, hi, (4 * n, 6, 3))
        g2 = q[..., 1] + theta[1]
        g3 = q[..., 2] + theta[2]
        a1, a2, a3 = params.dh_a
        x1 = a1 + a2 * np.cos(g2) + a3 * np.cos(g2 + g3)
        keep = np.all((g3 > 0.05) & (g3 < np.pi - 0.05) & (x1 > 0.01), axis=1)
        out.append(q[keep])
    return np.concatenate(out)[:n]


def _scratch_entries() -> set[str]:
    return set(glob.glob(os.path.join(tempfile.gettempdir(), "hexdrake_*")))


def pytest_sessionstart(session: pytest.Session) -> None:
    session.config.stash[_SCRATCH_BEFORE] = _scratch_entries()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """The suite fails if it left hexdrake_* entries in the temporary folder (every test writes under tmp_path)."""
    left = sorted(_scratch_entries() - session.config.stash.get(_SCRATCH_BEFORE, set()))
    if left:
        print(f"\nthe suite left {len(left)} temporary entries behind: {', '.join(left)}")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


_SCRATCH_BEFORE = pytest.StashKey[set]()
