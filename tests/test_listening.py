"""What listens where: Meshcat on loopback only; Ray as documented (all interfaces), never outliving the trainer.

Listening sockets are read from /proc (the kernel's tables), mapped to processes by their inodes.
"""

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hexdrake.simulation.ray_runner import LISTEN_WARNING, check_reachable
from hexdrake.simulation.watchdog import descendants

LOOPBACK = ("127.", "::1", "::ffff:127.")


def _addresses(path: str, ipv6: bool) -> dict[int, tuple[str, int]]:
    out = {}
    with contextlib.suppress(OSError), open(path) as f:
        for line in f.readlines()[1:]:
            fields = line.split()
            if fields[3] != "0A":  # LISTEN
                continue
            hex_ip, hex_port = fields[1].split(":")
            raw = bytes.fromhex(hex_ip)
            if ipv6:
                raw = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
                ip = socket.inet_ntop(socket.AF_INET6, raw)
            else:
                ip = socket.inet_ntop(socket.AF_INET, raw[::-1])
            out[int(fields[9])] = (ip, int(hex_port, 16))
    return out


def listening_sockets(pids: set[int]) -> list[tuple[str, int, int]]:
    """(address, port, pid) of every TCP socket in LISTEN state held by one of `pids`."""
    by_inode = _addresses("/proc/net/tcp", False) | _addresses("/proc/net/tcp6", True)
    out = []
    for pid in pids:
        with contextlib.suppress(OSError):
            for fd in os.listdir(f"/proc/{pid}/fd"):
                with contextlib.suppress(OSError):
                    target = os.readlink(f"/proc/{pid}/fd/{fd}")
                    if target.startswith("socket:["):
                        inode = int(target[8:-1])
                        if inode in by_inode:
                            out.append((*by_inode[inode], pid))
    return out


def is_loopback(address: str) -> bool:
    return address.startswith(LOOPBACK)


def alive(processes: dict[int, int]) -> list[int]:
    """Those of {pid: start time} that still run (same pid and start time)."""
    still = []
    for pid, start in processes.items():
        with contextlib.suppress(OSError), open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
            if int(fields[19]) == start and fields[0] != "Z":
                still.append(pid)
    return still


def kill_tree(root: int) -> None:
    for pid in [*descendants(root), root]:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def test_meshcat_listens_on_loopback_only():
    from hexdrake.viewing.meshcat import start_meshcat

    meshcat = start_meshcat()
    # Only Meshcat's own port: earlier tests in this process may have started Ray, whose core worker
    # listens too (the walk test below checks a whole process).
    port = meshcat.port()
    mine = [s for s in listening_sockets({os.getpid()}) if s[1] == port]
    assert mine and all(is_loopback(address) for address, _, _ in mine), mine


def test_walk_meshcat_listens_on_loopback_only(tmp_path):
    log = tmp_path / "err.txt"
    with open(log, "w") as err:
        walk = subprocess.Popen(
            [sys.executable, "-m", "hexdrake.walk", "--terrain", "flat", "--seconds", "30", "--meshcat"],
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
    try:
        deadline = time.time() + 60
        while time.time() < deadline and "Meshcat:" not in log.read_text():
            time.sleep(0.2)
        assert "Meshcat: http://localhost:" in log.read_text()
        sockets = listening_sockets({walk.pid, *descendants(walk.pid)})
        assert sockets and all(is_loopback(address) for address, _, _ in sockets), sockets
    finally:
        walk.kill()
        walk.wait()


def _train_args(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "hexdrake.train",
        "--policy",
        "sa_lh",
        "--terrain",
        "flat",
        "--terrain-seeds",
        "0",
        "--population",
        "2",
        "--seconds",
        "0.5",
        "--out",
        str(out),
        "--no-compare",
        *extra,
    ]


@pytest.mark.slow
def test_local_ray_listens_as_documented_and_dies_with_the_trainer(tmp_path):
    pytest.importorskip("ray")
    log = tmp_path / "err.txt"
    with open(log, "w") as err:
        trainer = subprocess.Popen(
            _train_args(tmp_path / "run", "--generations", "500", "--workers", "2", "--backend", "ray"),
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
    try:
        deadline = time.time() + 180
        while time.time() < deadline and not (tmp_path / "run" / "log.csv").exists() and trainer.poll() is None:
            time.sleep(0.2)
        assert (tmp_path / "run" / "log.csv").exists(), log.read_text()
        tree = descendants(trainer.pid)
        sockets = listening_sockets({trainer.pid, *tree})
    finally:
        trainer.send_signal(signal.SIGKILL)
        trainer.wait()
    assert LISTEN_WARNING[:60] in log.read_text()
    # Documented: Ray's servers bind all interfaces; they are Ray's processes of this training, nothing else.
    exposed = [s for s in sockets if not is_loopback(s[0])]
    assert exposed, "Ray now listens on loopback only: update ray_backend's documentation and README"
    assert all(pid in tree or pid == trainer.pid for _, _, pid in exposed)
    # ... and none of them outlives the trainer, killed with SIGKILL.
    deadline = time.time() + 30
    while time.time() < deadline and alive(tree):
        time.sleep(0.5)
    assert not alive(tree), [open(f"/proc/{p}/cmdline").read()[:80] for p in alive(tree)]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_training_on_a_two_node_ray_cluster_gives_the_serial_numbers(tmp_path):
    pytest.importorskip("ray")
    ray_cli = Path(sys.executable).with_name("ray")
    port = _free_port()
    address = f"127.0.0.1:{port}"
    common = ["--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--disable-usage-stats", "--block"]
    nodes = [
        subprocess.Popen(
            [str(ray_cli), "start", "--head", "--port", str(port), "--include-dashboard", "false", *common],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.time() + 90
        while True:
            try:
                check_reachable(address, timeout=1.0)
                break
            except ValueError:
                assert time.time() < deadline, "the Ray head did not come up"
                time.sleep(0.5)
        nodes.append(
            subprocess.Popen(
                [str(ray_cli), "start", "--address", address, *common],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        count = (
            f"import ray, time\nray.init(address={address!r}, log_to_driver=False)\nfor _ in range(60):\n"
            "    alive = sum(n['Alive'] for n in ray.nodes())\n    if alive >= 2: break\n    time.sleep(0.5)\n"
            "print(alive)"
        )
        nodes_alive = subprocess.run([sys.executable, "-c", count], capture_output=True, text=True, timeout=120)
        assert nodes_alive.stdout.strip() == "2", nodes_alive.stderr[-2000:]
        on_ray = subprocess.run(
            _train_args(
                tmp_path / "ray", "--generations", "2", "--workers", "2", "--backend", "ray", "--ray-address", address
            ),
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert on_ray.returncode == 0, on_ray.stderr
        assert "listens on all network interfaces" not in on_ray.stderr  # that warning is for a local Ray
    finally:
        for node in nodes:
            kill_tree(node.pid)
            node.wait()
        marker = Path(os.environ.get("RAY_TMPDIR", "/tmp/ray")) / "ray_current_cluster"  # where `ray start` wrote
        with contextlib.suppress(OSError):
            if str(port) in marker.read_text():
                marker.unlink()
    serial = subprocess.run(
        _train_args(tmp_path / "serial", "--generations", "2", "--workers", "1"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert serial.returncode == 0, serial.stderr
    assert (tmp_path / "ray" / "log.csv").read_text() == (tmp_path / "serial" / "log.csv").read_text()
    a = np.load(tmp_path / "ray" / "best.npz")["theta"]
    b = np.load(tmp_path / "serial" / "best.npz")["theta"]
    np.testing.assert_array_equal(a, b)
