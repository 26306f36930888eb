"""Bad and hostile input at every edge: exit 2, the message names the field, nothing is left behind.

Each CLI is called in process (its `main(argv)`), from an empty working directory, so "nothing left
behind" is checked by listing that directory before and after.
"""

import io
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hexdrake.commands import compare, hexapod, terrain, train, walk
from hexdrake.common.files import load_parameters, save_parameters
from hexdrake.common.limits import MAX_WORKERS
from hexdrake.learning.rundir import RunDirectory


def listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def refused(main, argv: list[str], root: Path, capsys, message: str) -> str:
    before = listing(root)
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert message in err, err
    assert listing(root) == before, "a refused command left files behind"
    return err


@pytest.fixture
def workdir(tmp_path, monkeypatch) -> Path:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_dir").mkdir()
    (tmp_path / "random.npz").write_bytes(os.urandom(2000))
    return tmp_path


# --------------------------------------------------------------- CLI values
@pytest.mark.parametrize("argv, message", [
    (["--seed", "-1"], "seed: must be an integer in [0, 2**32), got -1"),
    (["--seed", "4294967296"], "seed: must be an integer in [0, 2**32)"),
    (["--noise-seed", "-5"], "--noise-seed: must be an integer in [0, 2**32), got -5"),
    (["--seconds", "inf"], "seconds: must be a finite number in (0, 600], got inf"),
    (["--seconds", "1e12"], "seconds: must be a finite number in (0, 600]"),
    (["--seconds", "nan"], "seconds: must be a finite number"),
    (["--speed", "nan"], "generator.speed: must be in (0, 5]"),
    (["--physics", "ode"], "physics.engine: 'ode' is not one of ['drake', 'bullet']"),
    (["--record", "missing/dir/r.html"], "--record: the directory missing/dir does not exist"),
    (["--record", "a_dir"], "--record: expected a .html path"),
    (["--record", "replay.txt"], "--record: expected a .html path, got replay.txt"),
    (["--policy", "sa_lh", "--params", "random.npz"], "random.npz: not a parameter file"),
    (["--policy", "sa_lh", "--params", "nothing.npz"], "nothing.npz: no such parameter file"),
])
def test_walk_refuses_bad_values(workdir, capsys, argv, message):
    refused(walk.main, argv, workdir, capsys, message)


def test_walk_refuses_a_record_path_that_is_a_directory(workdir, capsys):
    (workdir / "x.html").mkdir()
    refused(walk.main, ["--record", "x.html"], workdir, capsys, "--record: x.html is a directory")


@pytest.mark.parametrize("argv, message", [
    (["--search-seed", "-1"], "search_seed: must be an integer in [0, 2**32), got -1"),
    (["--search-seed", str(2**70)], "search_seed: must be an integer in [0, 2**32)"),
    (["--terrain-seeds", "-1"], "terrain_seeds[0]: must be an integer in [0, 2**32), got -1"),
    (["--workers", "100000"], f"workers: must be an integer in [1, {MAX_WORKERS}], got 100000"),
    (["--population", "1"], "population: must be >= 2 for CMA-ES"),
    (["--seconds", "inf"], "seconds: must be a finite number in (0, 600], got inf"),
    (["--backend", "mpi"], "backend: 'mpi' is not one of ['local', 'ray']"),
    (["--ray-address", "127.0.0.1:6379"], "ray_address: only used with backend 'ray'"),
    (["--backend", "ray", "--ray-address", "nowhere"], "ray_address: expected HOST:PORT"),
    (["--out", "a_file"], "--out: a_file exists and is not a directory"),
    (["--out", "a_file/run"], "--out: a_file is not a directory"),
    (["--resume", "--out", "a_dir"], "--resume: no checkpoint in a_dir"),
])
def test_train_refuses_bad_values(workdir, capsys, argv, message):
    refused(train.main, [*argv, "--no-compare"], workdir, capsys, message)


def test_train_refuses_an_unreachable_ray_cluster_quickly(workdir, capsys):
    pytest.importorskip("ray")
    import time

    t0 = time.perf_counter()
    refused(train.main, ["--backend", "ray", "--ray-address", "127.0.0.1:1", "--out", "run", "--no-compare"],
            workdir, capsys, "ray_address: nothing answers at 127.0.0.1:1")
    assert time.perf_counter() - t0 < 30


@pytest.mark.parametrize("argv, message", [
    (["--seeds", "0"], "--seeds: must be an integer in [1, 1000], got 0"),
    (["--seconds", "inf"], "seconds: must be a finite number in (0, 600], got inf"),
    (["--terrains", "moon"], "unknown preset 'moon'"),
    (["--policies", "sa_lh", "--params", "sa_lh=random.npz"], "random.npz: not a parameter file"),
    (["--out", "a_file"], "--out: a_file exists and is not a directory"),
])
def test_compare_refuses_bad_values(workdir, capsys, argv, message):
    refused(compare.main, argv, workdir, capsys, message)


def test_compare_checks_parameter_counts_before_any_episode(workdir, capsys):
    save_parameters(workdir / "lh.npz", np.zeros(5), "sa_lh")
    refused(compare.main, ["--policies", "sa", "sa_lh", "--params", "sa_lh=lh.npz", "--out", "cmp"], workdir,
            capsys, "lh.npz: policy 'sa_lh' needs 9 parameters, the file has 5")


@pytest.mark.parametrize("argv, message", [
    (["bumps", "--seed", "-1", "--out", "t.obj"], "seed: must be an integer in [0, 2**32), got -1"),
    (["bumps", "--density", "inf", "--out", "t.obj"], "TerrainParams.point_density: must be a finite number"),
    (["bumps", "--noise", "nan", "--out", "t.obj"], "TerrainParams.point_noise: must be a finite number"),
    (["bumps", "--out", "missing/t.obj"], "--out: the directory missing does not exist"),
    (["bumps", "--out", "a_dir"], "--out: expected a .obj path"),
    (["bumps", "--out", "t.obj", "--points", "missing/p.npy"], "--points: the directory missing does not exist"),
])
def test_terrain_refuses_bad_values(workdir, capsys, argv, message):
    refused(terrain.main, argv, workdir, capsys, message)


def test_hexapod_cli_has_a_real_parser(workdir, capsys):
    with pytest.raises(SystemExit) as exit_info:
        hexapod.main(["--help"])
    assert exit_info.value.code == 0
    assert "usage: python -m hexdrake.hexapod" in capsys.readouterr().out
    assert listing(workdir) == ["a_dir", "a_file", "random.npz"]


# --------------------------------------------------------------------- YAML
@pytest.mark.parametrize("text, message", [
    ("terrain_overrides:\n  point_density: lots\n", "terrain_overrides.point_density: expected a number, got 'lots'"),
    ("terrain_overrides:\n  size: [-1, 2]\n", "TerrainParams.size[0]: must be a finite number in [0.05, 100]"),
    ("terrain_overrides:\n  size: [60, 60]\n", "covers 3600 m^2; at most 100 m^2"),
    ("terrain_overrides:\n  cell_size: 0.0001\n", "mesh cells"),
    ("terrain_overrides:\n  point_density: 1.0e+9\n", "TerrainParams.point_density: must be a finite number"),
    ("terrain_overrides: 3\n", "terrain_overrides: expected a mapping"),
    ("physics:\n  terrain_friction: .nan\n", "physics.terrain_friction: must be a finite number >= 0, got nan"),
    ("network:\n  observation_noise: .nan\n", "network.observation_noise: must be a finite number in [0, 1]"),
    ("seconds: .inf\n", "seconds: must be a finite number in (0, 600], got inf"),
    ("direction: [1, .nan, 0]\n", "direction[1]: must be a finite number"),
    ("a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
     "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
     "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\nterrain_overrides: {size: *e}\n",
     "through its aliases (*name); at most 100000 are read"),
])
def test_walk_configs_are_checked_before_anything_runs(workdir, capsys, text, message):
    (workdir / "walk.yaml").write_text(text)
    refused(walk.main, ["--config", "walk.yaml"], workdir, capsys, message)


@pytest.mark.parametrize("text, message", [
    ("sigma: .inf\n", "sigma: must be a finite number in (0, 10], got inf"),
    ("heldout_seeds: []\n", "heldout_seeds: expected a list of 1 to 1000 seeds, got []"),
    ("walk:\n  policy: sa\n", "policy: 'sa' has no parameters to train"),
    ("walk:\n  seed: -3\n", "seed: must be an integer in [0, 2**32), got -3"),
])
def test_train_configs_are_checked_before_anything_runs(workdir, capsys, text, message):
    (workdir / "train.yaml").write_text(text)
    refused(train.main, ["--config", "train.yaml", "--out", "run"], workdir, capsys, message)


def test_oversized_and_binary_config_files_are_refused(workdir, capsys):
    (workdir / "big.yaml").write_text("seed: 1\n" + "#" * 2_000_000 + "\n")
    refused(walk.main, ["--config", "big.yaml"], workdir, capsys, "at most 1000000 are read")
    (workdir / "binary.yaml").write_bytes(b"\xff\xfe\x00garbage")
    refused(walk.main, ["--config", "binary.yaml"], workdir, capsys, "not UTF-8 text")


# ---------------------------------------------------------- parameter files
def _npz_with_header(path: Path, shape: tuple) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": shape})
        archive.writestr("theta.npy", header.getvalue() + b"\0" * 64)
        policy = io.BytesIO()
        np.save(policy, np.array("sa_lh"))
        archive.writestr("policy.npy", policy.getvalue())
    return path


@pytest.mark.parametrize("make, message", [
    (lambda d: (d / "p.npz").write_bytes(os.urandom(500)), "not a parameter file (not an .npz archive"),
    (lambda d: (d / "p.npz").write_bytes(save_parameters(d / "full.npz", np.ones(9), "sa_lh").read_bytes()[:300]),
     "not a parameter file (not an .npz archive, or truncated)"),
    (lambda d: np.savez(d / "p.npz", theta=np.ones(9) * 1j, policy=np.array("sa_lh")),
     "'theta' has dtype complex128; expected floating point"),
    (lambda d: np.savez(d / "p.npz", theta=np.ones(9, bool), policy=np.array("sa_lh")),
     "'theta' has dtype bool; expected floating point"),
    (lambda d: np.savez(d / "p.npz", theta=np.ones(9), policy=np.array("sa_lh"), reward=np.array([1.0, 2.0])),
     "'reward' has shape (2,); expected 0 dimension(s)"),
    (lambda d: np.savez(d / "p.npz", theta=np.array([object()], dtype=object), policy=np.array("sa_lh")),
     "'theta' holds Python objects (pickle), which are refused"),
    (lambda d: _npz_with_header(d / "p.npz", (10**12,)), "'theta' declares 1e+12 elements; at most 2e+07"),
    (lambda d: np.savez(d / "p.npz", weights=np.ones(9)), "not a hexdrake parameter file (no 'theta' array"),
])
def test_corrupt_parameter_files_are_refused_with_the_reason(tmp_path, make, message):
    make(tmp_path)
    with pytest.raises(ValueError) as error:
        load_parameters(tmp_path / "p.npz", policy="sa_lh", expected_size=9)
    assert message in str(error.value) and "p.npz" in str(error.value)


def test_refusing_an_oversized_parameter_file_or_terrain_takes_little_memory(tmp_path):
    _npz_with_header(tmp_path / "huge.npz", (10**12,))
    code = f"""
import resource
from hexdrake.common.files import load_parameters
from hexdrake.world.terrain import terrain_params
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
for attempt in (lambda: load_parameters({str(tmp_path / "huge.npz")!r}),
                lambda: terrain_params("bumps", 0, {{"size": [99, 99], "cell_size": 0.001}}),
                lambda: terrain_params("bumps", 0, {{"point_density": 1e6, "size": [10, 10]}})):
    try:
        attempt()
        raise SystemExit("accepted")
    except ValueError:
        pass
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024)
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert float(run.stdout) < 100  # MB of peak memory added by the three refusals


# ------------------------------------------------ checkpoints, lock, resume
@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "run"
    code = train.main(["--policy", "sa_lh", "--terrain", "flat", "--terrain-seeds", "0", "--generations", "1",
                       "--population", "2", "--seconds", "0.4", "--workers", "1", "--out", str(out), "--no-compare"])
    assert code == 0
    return out


def _copy_run(run: Path, to: Path) -> Path:
    to.mkdir()
    for f in run.iterdir():
        (to / f.name).write_bytes(f.read_bytes())
    return to


def _rewrite_checkpoint(path: Path, **changes) -> None:
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(changes)
    np.savez(path, **arrays)


@pytest.mark.parametrize("corrupt, message", [
    (lambda p: p.write_bytes(p.read_bytes()[:200]), "checkpoint.npz: not a checkpoint (not an .npz archive"),
    (lambda p: _rewrite_checkpoint(p, loss=np.zeros((1, 3))), "inconsistent checkpoint: 1 x 2 candidates but 1 x 3"),
    (lambda p: _rewrite_checkpoint(p, z=np.full((1, 2, 9), np.nan)), "the checkpoint contains NaN or inf"),
    (lambda p: _rewrite_checkpoint(p, best_theta=np.zeros(4)), "best_theta has 4 values; the policy has 9"),
    (lambda p: _rewrite_checkpoint(p, config=np.array("other: settings")), "made with other settings"),
])
def test_corrupt_checkpoints_are_refused_on_resume(finished_run, tmp_path, capsys, corrupt, message):
    run = _copy_run(finished_run, tmp_path / "copy")
    corrupt(run / "checkpoint.npz")
    refused(train.main, ["--resume", "--out", str(run), "--generations", "2", "--no-compare"], tmp_path, capsys,
            message)


def test_a_second_trainer_is_refused_while_the_first_holds_the_directory(finished_run, tmp_path, capsys):
    run = _copy_run(finished_run, tmp_path / "copy")
    holder = RunDirectory(run)
    holder.lock()
    try:
        refused(train.main, ["--resume", "--out", str(run), "--generations", "2", "--no-compare"], tmp_path,
                capsys, "is running in this directory (it holds the")
    finally:
        holder.unlock()


def test_resume_reads_the_runs_config_and_refuses_flags_that_disagree(finished_run, tmp_path, capsys):
    run = _copy_run(finished_run, tmp_path / "copy")
    refused(train.main, ["--resume", "--out", str(run), "--seconds", "2", "--no-compare"], tmp_path, capsys,
            "--resume: walk.seconds is 0.4 in")
    refused(train.main, ["--resume", "--out", str(run), "--search-seed", "7", "--no-compare"], tmp_path, capsys,
            "--resume: search_seed is 0 in")
    # Only the run directory and more generations: everything else comes from its config.yaml.
    assert train.main(["--resume", "--out", str(run), "--generations", "2", "--no-compare"]) == 0
    assert len((run / "log.csv").read_text().splitlines()) == 3


def test_a_failed_start_leaves_no_run_directory(workdir, capsys):
    pytest.importorskip("ray")
    code = train.main(["--backend", "ray", "--ray-address", "127.0.0.1:1", "--out", "deep/run", "--no-compare"])
    assert code == 2 and "nothing answers" in capsys.readouterr().err
    assert not (workdir / "deep").exists()


def test_a_write_that_fails_midway_leaves_no_temporary_and_names_the_file(tmp_path, monkeypatch):
    import errno

    from hexdrake.common.files import FileWriteError, atomic_write_text

    target = tmp_path / "log.csv"
    atomic_write_text(target, "old")

    def disk_full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(FileWriteError, match=r"cannot write .*log.csv: No space left on device"):
        atomic_write_text(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["log.csv"]
