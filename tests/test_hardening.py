"""Bad and hostile input at every edge: exit 2, the message names the field, nothing is left behind.

Each CLI is called in process (its `main(argv)`), from an empty working directory, so "nothing left
behind" is checked by listing that directory before and after.
"""

import dataclasses
import io
import os
import re
import shlex
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hexdrake.commands import compare, evaluate, hexapod, terrain, train, walk
from hexdrake.common.config import dump_yaml
from hexdrake.common.files import load_parameters, save_parameters
from hexdrake.common.limits import MAX_WORKERS
from hexdrake.control.movement import GeneratorConfig
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.rundir import RunDirectory
from hexdrake.simulation.diagram import WalkConfig


def listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def refused(main, argv: list[str], root: Path, capsys, message: str) -> str:
    before = listing(root)
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors exit from inside the parser
        code = exc.code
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
@pytest.mark.parametrize(
    "argv, message",
    [
        (["--seed", "-1"], "seed: must be an integer in [0, 2**32), got -1"),
        (["--seed", "4294967296"], "seed: must be an integer in [0, 2**32)"),
        (["--noise-seed", "-5"], "--noise-seed: must be an integer in [0, 2**32), got -5"),
        (["--seconds", "inf"], "seconds: must be a finite number in (0, 600], got inf"),
        (["--seconds", "1e12"], "seconds: must be a finite number in (0, 600]"),
        (["--seconds", "nan"], "seconds: must be a finite number"),
        (["--speed", "nan"], "generator.speed: must be in (0, 5]"),
        (["--physics", "ode"], "physics.engine: 'ode' is not one of ['drake', 'bullet', 'mujoco']"),
        (["--record", "missing/dir/r.html"], "--record: the directory missing/dir does not exist"),
        (["--record", "a_dir"], "--record: expected a .html path"),
        (["--record", "replay.txt"], "--record: expected a .html path, got replay.txt"),
        (["--policy", "sa_lh", "--params", "random.npz"], "random.npz: not a parameter file"),
        (["--policy", "sa_lh", "--params", "nothing.npz"], "nothing.npz: no such parameter file"),
    ],
)
def test_walk_refuses_bad_values(workdir, capsys, argv, message):
    refused(walk.main, argv, workdir, capsys, message)


def test_walk_refuses_a_record_path_that_is_a_directory(workdir, capsys):
    (workdir / "x.html").mkdir()
    refused(walk.main, ["--record", "x.html"], workdir, capsys, "--record: x.html is a directory")


@pytest.mark.parametrize(
    "argv, message",
    [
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
        (["--resume", "--out", "a_dir"], "--resume: no run in a_dir (neither checkpoint.npz nor config.yaml)"),
    ],
)
def test_train_refuses_bad_values(workdir, capsys, argv, message):
    refused(train.main, [*argv, "--no-compare"], workdir, capsys, message)


def test_train_refuses_an_unreachable_ray_cluster_quickly(workdir, capsys):
    pytest.importorskip("ray")
    import time

    t0 = time.perf_counter()
    refused(
        train.main,
        ["--backend", "ray", "--ray-address", "127.0.0.1:1", "--out", "run", "--no-compare"],
        workdir,
        capsys,
        "ray_address: nothing answers at 127.0.0.1:1",
    )
    assert time.perf_counter() - t0 < 30


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--seeds", "0"], "--seeds: must be an integer in [1, 1000], got 0"),
        (["--seconds", "inf"], "seconds: must be a finite number in (0, 600], got inf"),
        (["--terrains", "moon"], "unknown terrain 'moon'"),
        (["--policies", "sa_lh", "--params", "sa_lh=random.npz"], "random.npz: not a parameter file"),
        (["--out", "a_file"], "--out: a_file exists and is not a directory"),
    ],
)
def test_compare_refuses_bad_values(workdir, capsys, argv, message):
    refused(compare.main, argv, workdir, capsys, message)


def test_compare_checks_parameter_counts_before_any_episode(workdir, capsys):
    save_parameters(workdir / "lh.npz", np.zeros(5), "sa_lh")
    refused(
        compare.main,
        ["--policies", "sa", "sa_lh", "--params", "sa_lh=lh.npz", "--out", "cmp"],
        workdir,
        capsys,
        "lh.npz: policy 'sa_lh' needs 9 parameters, the file has 5",
    )


@pytest.mark.slow
def test_compare_walks_a_parameter_file_in_the_networks_it_was_trained_in(workdir, capsys):
    pytest.importorskip("pybullet")
    from hexdrake.control.networks import NetworkConfig

    walk = WalkConfig(policy="sa_lh", terrain="flat", seconds=0.5, network=NetworkConfig(lh_hidden=[4]))
    theta = np.random.default_rng(3).normal(0.0, 0.3, 4 * 9 + 1 * 5)  # 8 inputs -> 4 -> 1
    save_parameters(workdir / "lh4.npz", theta, "sa_lh", dump_yaml(TrainConfig(walk=walk)))
    assert (
        compare.main(
            [
                "--policies",
                "sa_lh",
                "--terrains",
                "flat",
                "--seeds",
                "1",
                "--seconds",
                "0.5",
                "--params",
                "sa_lh=lh4.npz",
                "--out",
                "cmp",
            ]
        )
        == 0
    )
    import csv

    with open(workdir / "cmp" / "results.csv") as f:
        drake = next(r for r in csv.DictReader(f) if r["engine"] == "drake")
    capsys.readouterr()
    assert walk_main_json(
        ["--policy", "sa_lh", "--terrain", "flat", "--seed", "0", "--seconds", "0.5", "--params", "lh4.npz"], capsys
    )["distance"] == float(drake["distance"])
    assert compare.main(["--policies", "sa_lh", "--params", "sa_lh=lh4.npz", "sa_lh=lh4.npz", "--out", "c2"]) == 2
    assert "--params: sa_lh given twice" in capsys.readouterr().err


def test_evaluate_refuses_a_directory_whose_plots_no_evaluation_wrote(workdir, capsys):
    out = workdir / "mine"
    out.mkdir()
    (out / "bars.png").write_bytes(b"my own figure")
    refused(
        evaluate.main,
        [
            "--policies",
            "sa",
            "--terrains",
            "flat",
            "--seeds",
            "1",
            "--evals",
            "1",
            "--seconds",
            "0.5",
            "--speed-sweep",
            "--out",
            str(out),
        ],
        workdir,
        capsys,
        "holds bars.png but no results.csv: files no evaluation wrote",
    )
    assert (out / "bars.png").read_bytes() == b"my own figure"
    assert sorted(p.name for p in out.iterdir()) == ["bars.png"]


def test_malformed_yaml_in_a_parameter_file_or_a_run_directory_is_bad_input(workdir, capsys):
    save_parameters(workdir / "bad.npz", np.zeros(9), "sa_lh", "walk: {policy: sa_lh\n  terrain: [")
    refused(
        walk.main,
        ["--policy", "sa_lh", "--params", "bad.npz", "--seconds", "0.1"],
        workdir,
        capsys,
        "bad.npz: its stored training config cannot be read: malformed YAML at line",
    )
    run = workdir / "run"
    run.mkdir()
    (run / "config.yaml").write_text("search_seed: [0\n")
    refused(
        train.main,
        ["--resume", "--out", str(run), "--no-compare"],
        workdir,
        capsys,
        "config.yaml: malformed YAML at line",
    )


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--policies", "sa", "sa"], "--policies: 'sa' given more than once; list each once"),
        (["--terrains", "flat", "rocks", "flat"], "--terrains: 'flat' given more than once"),
        (["--speed-sweep", "0.5", "0.5"], "--speed-sweep: 0.5 given more than once"),
        (["--search-seeds", "0", "0"], "--search-seeds: 0 given more than once; list each once"),
    ],
)
def test_evaluate_refuses_a_run_terrain_or_speed_given_twice(workdir, capsys, argv, message):
    refused(evaluate.main, [*argv, "--out", "ev"], workdir, capsys, message)


def test_experiment_refuses_a_policy_given_twice(workdir, capsys):
    from hexdrake.commands import experiment

    refused(
        experiment.main,
        ["--budget", "small", "--policies", "sa_lh", "sa_lh", "--out", "exp"],
        workdir,
        capsys,
        "--policies: 'sa_lh' given more than once",
    )


def test_a_write_sweeps_the_temporaries_a_killed_writer_left(tmp_path):
    from hexdrake.common.files import atomic_write_text

    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()  # its pid names no process now
    stale = tmp_path / f".log.csv.{gone.pid}.0123abcd.part"
    alive = tmp_path / f".log.csv.{os.getppid()}.4567cdef.part"  # a writer still running keeps its temporary
    other = tmp_path / f".best.npz.{gone.pid}.89abcdef.part"  # another file's: swept by that file's next write
    for path in (stale, alive, other):
        path.write_text("half")
    atomic_write_text(tmp_path / "log.csv", "generation\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["log.csv", alive.name, other.name])


def test_an_out_that_is_a_broken_link_or_not_utf8_is_named_as_such(workdir, capsys):
    (workdir / "dangling").symlink_to(workdir / "nowhere")
    (workdir / "loop_a").symlink_to(workdir / "loop_b")
    (workdir / "loop_b").symlink_to(workdir / "loop_a")
    refused(train.main, ["--out", "dangling", "--no-compare"], workdir, capsys, "--out: dangling is a symbolic link to")
    refused(
        train.main, ["--out", "loop_a/run", "--no-compare"], workdir, capsys, "is a symbolic link that leads nowhere"
    )
    refused(train.main, ["--out", "run\udcff", "--no-compare"], workdir, capsys, "is not a UTF-8 path")


def walk_main_json(argv: list[str], capsys) -> dict:
    import json

    assert walk.main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["bumps", "--seed", "-1", "--out", "t.obj"], "seed: must be an integer in [0, 2**32), got -1"),
        (["bumps", "--density", "inf", "--out", "t.obj"], "TerrainParams.point_density: must be a finite number"),
        (["bumps", "--noise", "nan", "--out", "t.obj"], "TerrainParams.point_noise: must be a finite number"),
        (["bumps", "--out", "missing/t.obj"], "--out: the directory missing does not exist"),
        (["bumps", "--out", "a_dir"], "--out: expected a .obj path"),
        (["bumps", "--out", "t.obj", "--points", "missing/p.npy"], "--points: the directory missing does not exist"),
    ],
)
def test_terrain_refuses_bad_values(workdir, capsys, argv, message):
    refused(terrain.main, argv, workdir, capsys, message)


def test_hexapod_cli_has_a_real_parser(workdir, capsys):
    with pytest.raises(SystemExit) as exit_info:
        hexapod.main(["--help"])
    assert exit_info.value.code == 0
    assert "usage: python -m hexdrake.hexapod" in capsys.readouterr().out
    assert listing(workdir) == ["a_dir", "a_file", "random.npz"]


# --------------------------------------------------------------------- YAML
@pytest.mark.parametrize(
    "text, message",
    [
        (
            "terrain_overrides:\n  point_density: lots\n",
            "terrain_overrides.point_density: expected a number, got 'lots'",
        ),
        ("terrain_overrides:\n  size: [-1, 2]\n", "TerrainParams.size[0]: must be a finite number in [0.05, 100]"),
        ("terrain_overrides:\n  size: [60, 60]\n", "covers 3600 m^2; at most 100 m^2"),
        ("terrain_overrides:\n  cell_size: 0.0001\n", "mesh cells"),
        ("terrain_overrides:\n  point_density: 1.0e+9\n", "TerrainParams.point_density: must be a finite number"),
        ("terrain_overrides: 3\n", "terrain_overrides: expected a mapping"),
        ("physics:\n  terrain_friction: .nan\n", "physics.terrain_friction: must be a finite number >= 0, got nan"),
        ("network:\n  observation_noise: .nan\n", "network.observation_noise: must be a finite number in [0, 1]"),
        ("seconds: .inf\n", "seconds: must be a finite number in (0, 600], got inf"),
        ("direction: [1, .nan, 0]\n", "direction[1]: must be a finite number"),
        (
            "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
            "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
            "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\nterrain_overrides: {size: *e}\n",
            "through its aliases (*name); at most 100000 are read",
        ),
    ],
)
def test_walk_configs_are_checked_before_anything_runs(workdir, capsys, text, message):
    (workdir / "walk.yaml").write_text(text)
    refused(walk.main, ["--config", "walk.yaml"], workdir, capsys, message)


@pytest.mark.parametrize(
    "text, message",
    [
        ("sigma: .inf\n", "sigma: must be a finite number in (0, 10], got inf"),
        ("heldout_seeds: []\n", "heldout_seeds: expected a list of 1 to 1000 seeds, got []"),
        ("walk:\n  policy: sa\n", "policy: 'sa' has no parameters to train"),
        ("walk:\n  seed: -3\n", "seed: must be an integer in [0, 2**32), got -3"),
    ],
)
def test_train_configs_are_checked_before_anything_runs(workdir, capsys, text, message):
    (workdir / "train.yaml").write_text(text)
    refused(train.main, ["--config", "train.yaml", "--out", "run"], workdir, capsys, message)


def test_oversized_and_binary_config_files_are_refused(workdir, capsys):
    (workdir / "big.yaml").write_text("seed: 1\n" + "#" * 2_000_000 + "\n")
    refused(walk.main, ["--config", "big.yaml"], workdir, capsys, "at most 1000000 are read")
    (workdir / "binary.yaml").write_bytes(b"\xff\xfe\x00garbage")
    refused(walk.main, ["--config", "binary.yaml"], workdir, capsys, "not UTF-8 text")


# ---------------------------------------------------------- parameter files
def _npz_with_header(path: Path, shape: tuple, member: str = "theta", descr: str = "<f8") -> Path:
    """An .npz whose `member` declares `shape` of `descr` in its header, with 64 bytes of data after it."""
    with zipfile.ZipFile(path, "w") as archive:
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(header, {"descr": descr, "fortran_order": False, "shape": shape})
        archive.writestr(f"{member}.npy", header.getvalue() + b"\0" * 64)
        if member != "theta":
            theta = io.BytesIO()
            np.save(theta, np.ones(9))
            archive.writestr("theta.npy", theta.getvalue())
        policy = io.BytesIO()
        np.save(policy, np.array("sa_lh"))
        archive.writestr("policy.npy", policy.getvalue())
    return path


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: (d / "p.npz").write_bytes(os.urandom(500)), "not a parameter file (not an .npz archive"),
        (
            lambda d: (d / "p.npz").write_bytes(
                save_parameters(d / "full.npz", np.ones(9), "sa_lh").read_bytes()[:300]
            ),
            "not a parameter file (not an .npz archive, or truncated)",
        ),
        (
            lambda d: np.savez(d / "p.npz", theta=np.ones(9) * 1j, policy=np.array("sa_lh")),
            "'theta' has dtype complex128; expected floating point",
        ),
        (
            lambda d: np.savez(d / "p.npz", theta=np.ones(9, bool), policy=np.array("sa_lh")),
            "'theta' has dtype bool; expected floating point",
        ),
        (
            lambda d: np.savez(d / "p.npz", theta=np.ones(9), policy=np.array("sa_lh"), reward=np.array([1.0, 2.0])),
            "'reward' has shape (2,); expected 0 dimension(s)",
        ),
        (
            lambda d: np.savez(d / "p.npz", theta=np.array([object()], dtype=object), policy=np.array("sa_lh")),
            "'theta' holds Python objects (pickle), which are refused",
        ),
        (lambda d: _npz_with_header(d / "p.npz", (10**12,)), "'theta' declares 1e+12 elements; at most 2e+07"),
        (lambda d: _npz_with_header(d / "p.npz", (15_000_000,)), "'theta' declares 1.2e+08 bytes; at most 6.71e+07"),
        (
            lambda d: _npz_with_header(d / "p.npz", (), "config", "<U2000000"),
            "'config' declares 2e+06 characters of text; at most 1e+06",
        ),
        (lambda d: _npz_with_header(d / "p.npz", (), "config", "<U250000000"), "'config' declares 1e+09 bytes"),
        (lambda d: np.savez(d / "p.npz", weights=np.ones(9)), "not a hexdrake parameter file (no 'theta' array"),
    ],
)
def test_corrupt_parameter_files_are_refused_with_the_reason(tmp_path, make, message):
    make(tmp_path)
    with pytest.raises(ValueError) as error:
        load_parameters(tmp_path / "p.npz", policy="sa_lh", expected_size=9)
    assert message in str(error.value) and "p.npz" in str(error.value)


def test_refusing_an_oversized_parameter_file_or_terrain_takes_little_memory(tmp_path):
    _npz_with_header(tmp_path / "huge.npz", (10**12,))
    np.savez_compressed(tmp_path / "deflated.npz", theta=np.zeros(15_000_000), policy=np.array("sa_lh"))
    assert (tmp_path / "deflated.npz").stat().st_size < 1_000_000  # 120 MB of zeros in a small file
    code = f"""
import resource
from hexdrake.common.files import load_parameters
from hexdrake.world.terrain import terrain_params
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
for attempt in (lambda: load_parameters({str(tmp_path / "huge.npz")!r}),
                lambda: load_parameters({str(tmp_path / "deflated.npz")!r}),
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
    assert float(run.stdout) < 100  # MB of peak memory added by the four refusals


# ------------------------------------------------ checkpoints, lock, resume
@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "run"
    code = train.main(
        [
            "--policy",
            "sa_lh",
            "--terrain",
            "flat",
            "--terrain-seeds",
            "0",
            "--generations",
            "1",
            "--population",
            "2",
            "--seconds",
            "0.4",
            "--workers",
            "1",
            "--out",
            str(out),
            "--no-compare",
        ]
    )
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


def _encrypt_flag(path: Path) -> None:
    """Marks the archive's first member encrypted (bit 0 of its general-purpose flags), as an encrypting zip tool
    would; zipfile then refuses to read it."""
    data = bytearray(path.read_bytes())
    local = data.index(b"PK\x03\x04")
    data[local + 6] |= 1
    central = data.index(b"PK\x01\x02")
    data[central + 8] |= 1
    path.write_bytes(bytes(data))


@pytest.mark.parametrize(
    "corrupt, message",
    [
        (lambda p: p.write_bytes(p.read_bytes()[:200]), "checkpoint.npz: not a checkpoint (not an .npz archive"),
        (
            lambda p: _rewrite_checkpoint(p, loss=np.zeros((1, 3))),
            "inconsistent checkpoint: 1 x 2 candidates but 1 x 3",
        ),
        (lambda p: _rewrite_checkpoint(p, z=np.full((1, 2, 9), np.nan)), "the checkpoint contains NaN or inf"),
        (lambda p: _rewrite_checkpoint(p, best_theta=np.zeros(4)), "best_theta has 4 values; the policy has 9"),
        (lambda p: _rewrite_checkpoint(p, config=np.array("other: settings")), "made with other settings"),
        (lambda p: _rewrite_checkpoint(p, best_reward=np.array(np.nan)), "best_reward is nan after 1 generation(s)"),
        (
            lambda p: _rewrite_checkpoint(p, z=np.ones((1, 2, 9))),
            "generation 0's candidates are not the ones this search",
        ),
        (lambda p: _rewrite_checkpoint(p, episodes=np.zeros((1, 2, 3, 2))), "records 3 episodes per candidate"),
        (lambda p: _encrypt_flag(p), "cannot be read (File"),
    ],
)
def test_corrupt_checkpoints_are_refused_on_resume(finished_run, tmp_path, capsys, corrupt, message):
    run = _copy_run(finished_run, tmp_path / "copy")
    corrupt(run / "checkpoint.npz")
    refused(
        train.main, ["--resume", "--out", str(run), "--generations", "2", "--no-compare"], tmp_path, capsys, message
    )


def test_a_second_trainer_is_refused_while_the_first_holds_the_directory(finished_run, tmp_path, capsys):
    run = _copy_run(finished_run, tmp_path / "copy")
    holder = RunDirectory(run)
    holder.lock()
    try:
        refused(
            train.main,
            ["--resume", "--out", str(run), "--generations", "2", "--no-compare"],
            tmp_path,
            capsys,
            "is running in this directory (it holds the",
        )
    finally:
        holder.unlock()


def test_resume_reads_the_runs_config_and_refuses_flags_that_disagree(finished_run, tmp_path, capsys):
    run = _copy_run(finished_run, tmp_path / "copy")
    refused(
        train.main,
        ["--resume", "--out", str(run), "--seconds", "2", "--no-compare"],
        tmp_path,
        capsys,
        "--resume: walk.seconds is 0.4 in",
    )
    refused(
        train.main,
        ["--resume", "--out", str(run), "--search-seed", "7", "--no-compare"],
        tmp_path,
        capsys,
        "--resume: search_seed is 0 in",
    )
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


# -------------------------------------------------- special files, YAML, names
@pytest.fixture
def fifo(workdir) -> Path:
    path = workdir / "pipe.yaml"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--config", "/dev/zero"], "config file /dev/zero: not a regular file"),
        (["--config", "a_dir"], "config file a_dir: is a directory"),
        (["--policy", "sa_lh", "--params", "/dev/urandom"], "/dev/urandom: not a regular file"),
    ],
)
def test_special_files_are_refused_before_any_read(workdir, capsys, argv, message):
    refused(walk.main, argv, workdir, capsys, message)


def test_a_fifo_is_refused_instead_of_waiting_for_a_writer(workdir, fifo, capsys):
    refused(walk.main, ["--config", fifo.name], workdir, capsys, "not a regular file (a device, FIFO or socket)")
    refused(walk.main, ["--policy", "sa_lh", "--params", fifo.name], workdir, capsys, "not a regular file")


@pytest.mark.parametrize(
    "text, message",
    [
        ("seed: " + "[" * 5000 + "]" * 5000 + "\n", "nests collections deeper than 64 levels"),
        ("seed: " + "[" * 100 + "]" * 100 + "\n", "nests collections 101 levels deep; at most 64"),
        ("terrain: flat\nseed: 1\nterrain: rocks\n", "line 3: the key 'terrain' is given twice (first on line 1)"),
        ("seconds: 1e400\n", "'1e400' is read by YAML as text, not a number; write it with a decimal point (1.0e400)"),
        ("max_tilt_deg: 3e1\n", "(3.0e1)"),
        ("terrain: [flat\nseed: 3\n", "config file walk.yaml: malformed YAML at line 2, column 5: expected ','"),
    ],
)
def test_yaml_that_would_crash_or_pass_silently_is_refused(workdir, capsys, text, message):
    (workdir / "walk.yaml").write_text(text)
    err = refused(walk.main, ["--config", "walk.yaml"], workdir, capsys, message)
    assert len(err.strip().splitlines()) == 1 and "<unicode string>" not in err


def test_tracebacks_become_exit_2_with_the_name(workdir, capsys, monkeypatch):
    refused(
        walk.main,
        ["--meshcat", "--meshcat-host", "bad host", "--seconds", "0.1"],
        workdir,
        capsys,
        "--meshcat-host: Meshcat could not listen on 'bad host'",
    )
    refused(hexapod.main, ["missing/h.urdf"], workdir, capsys, "the directory missing does not exist")
    refused(hexapod.main, ["a_dir"], workdir, capsys, "a_dir is a directory")
    refused(train.main, ["--out", "x" * 300, "--no-compare"], workdir, capsys, "a file or directory name takes at most")
    # A .npy header cut off inside its dictionary (numpy would raise tokenize's TokenError).
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("theta.npy", b"\x93NUMPY\x01\x00\x10\x00{'descr': '<f8',  \n")
    (workdir / "cut.npz").write_bytes(buffer.getvalue())
    refused(
        walk.main, ["--policy", "sa_lh", "--params", "cut.npz"], workdir, capsys, "'theta' has a corrupt .npy header"
    )

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device", "t.obj")

    monkeypatch.setattr("hexdrake.world.terrain.atomic_write_text", disk_full)
    refused(terrain.main, ["flat", "--out", "t.obj"], workdir, capsys, "t.obj: No space left on device")


def test_a_record_name_too_long_for_its_temporary_fails_before_the_episode(workdir, capsys):
    name = "r" * 236 + ".html"  # legal (241 bytes), but the temporary beside it would pass 255
    refused(walk.main, ["--record", name, "--seconds", "0.1"], workdir, capsys, "--record: the file name rrrr")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--meshcat-host", "0.0.0.0"], "--meshcat-host: only used with --meshcat"),
        (["--meshcat", "--teleop", "--record", "r.html"], "--record: not with --teleop"),
        (["--terrain", "flat", "--config", "flat.yaml"], "does not hold the robot's start"),
    ],
)
def test_options_that_would_be_ignored_are_refused(workdir, capsys, argv, message):
    (workdir / "flat.yaml").write_text("terrain_overrides: {size: [0.05, 0.05]}\n")
    refused(walk.main, argv, workdir, capsys, message)


def test_silent_nonsense_in_training_flags_is_refused(workdir, capsys):
    refused(
        train.main,
        ["--terrain-seeds", "1", "1", "--no-compare"],
        workdir,
        capsys,
        "terrain_seeds: 1 given more than once; list each once",
    )
    refused(train.main, ["--out", "", "--no-compare"], workdir, capsys, "--out: an empty path")
    save_parameters(workdir / "huge.npz", np.full(9, 1e308), "sa_lh")
    refused(
        walk.main,
        ["--policy", "sa_lh", "--params", "huge.npz"],
        workdir,
        capsys,
        "theta holds 1e+308; network weights of a trained policy stay within +-1e+06",
    )


@pytest.mark.parametrize(
    "text, message",
    [
        ("physics: {time_step: 1.0e-9}\n", "physics.time_step: 1e-09 s over a 20 s episode is 2e+10 physics steps"),
        (
            "terrain: rocks\nterrain_overrides: {size: [10.0, 10.0], cell_size: 0.00708}\n",
            "TerrainParams.cell_size: 0.00708 m gives 1.99e+06 mesh cells",
        ),
        (
            "terrain: stairs\nterrain_overrides: {step_count: 1000, step_height: 1.0}\n",
            "TerrainParams.step_count: 1000 steps of 1 m rise 1000 m; at most 10 m",
        ),
    ],
)
def test_what_an_episode_may_cost_is_bounded_before_it_starts(workdir, capsys, text, message):
    (workdir / "walk.yaml").write_text(text)
    refused(walk.main, ["--config", "walk.yaml"], workdir, capsys, message)


# ------------------------------------------------------------------- findings
def _evaluation(directory: Path, text: str) -> Path:
    directory.mkdir()
    (directory / "results.csv").write_text(text)
    return directory


def test_findings_names_the_file_and_the_problem(workdir, capsys):
    from hexdrake.commands import findings
    from hexdrake.experiment.results import RESULT_COLUMNS

    header = ",".join(RESULT_COLUMNS) + "\n"
    _evaluation(workdir / "header_only", header)
    _evaluation(workdir / "columns", "group,policy\ngrid,sa\n")
    row = dict.fromkeys(RESULT_COLUMNS, "1")
    row.update(group="grid", policy="sa", terrain="flat", physics="drake", termination="time_limit", error="", D="fast")
    _evaluation(workdir / "number", header + ",".join(row[c] for c in RESULT_COLUMNS) + "\n")
    for name, message in (
        ("header_only", "header_only/results.csv: no episodes (only a header)"),
        ("columns", "columns/results.csv: not a results.csv of python -m hexdrake.evaluate (missing column(s)"),
        ("number", "number/results.csv, line 2: column 'D' holds 'fast', not a number"),
    ):
        refused(findings.main, ["--evaluation", name, "--out", "r.md"], workdir, capsys, message)


def test_findings_writes_nothing_when_an_output_or_option_is_wrong(workdir, capsys):
    from hexdrake.commands import findings

    shipped = Path(__file__).resolve().parents[1] / "docs" / "results" / "results_speed1.csv"
    _evaluation(workdir / "ev", shipped.read_text())
    refused(
        findings.main,
        ["--evaluation", "ev", "--figures", "F", "--out", "missing/r.md"],
        workdir,
        capsys,
        "--out: the directory missing does not exist",
    )
    refused(
        findings.main,
        ["--evaluation", "ev", "--attribution", "typo.csv", "--out", "r.md"],
        workdir,
        capsys,
        "--attribution typo.csv: no such file",
    )
    (workdir / "other.csv").write_text("a,b\n1,2\n")
    refused(
        findings.main,
        ["--evaluation", "ev", "--timings", "other.csv", "--out", "r.md"],
        workdir,
        capsys,
        "other.csv: not a timings file",
    )


def test_findings_refuses_inputs_that_do_not_belong_together_and_a_directory_being_written(workdir, capsys):
    from hexdrake.commands import findings
    from hexdrake.common.locks import DirectoryLock

    shipped = Path(__file__).resolve().parents[1] / "docs" / "results"
    _evaluation(workdir / "ev", (shipped / "results_speed1.csv").read_text())
    _evaluation(workdir / "fast", (shipped / "results_speed1.csv").read_text())  # speed 1, given as the slow one
    refused(
        findings.main,
        ["--evaluation", "ev", "--slow", "fast", "--out", "r.md"],
        workdir,
        capsys,
        "--slow: its episodes were walked at speed 1, the --evaluation's",
    )
    lines = (shipped / "attribution.csv").read_text().splitlines()
    columns = lines[0].split(",")
    other = lines[1].split(",")
    other[columns.index("terrain_seed")] = "4242"
    (workdir / "other_attribution.csv").write_text("\n".join([lines[0], ",".join(other), *lines[2:]]) + "\n")
    refused(
        findings.main,
        ["--evaluation", "ev", "--attribution", "other_attribution.csv", "--out", "r.md"],
        workdir,
        capsys,
        f"--attribution: 1 of its {len(lines) - 1} episodes are not in the --evaluation's results",
    )
    with DirectoryLock(workdir / "ev").held():  # an evaluation writing into it
        refused(findings.main, ["--evaluation", "ev", "--out", "ev/r.md"], workdir, capsys, "another hexdrake process")


# -------------------------------------------------------------- runs, resume
def test_a_run_directory_without_a_checkpoint_is_not_overwritten(finished_run, tmp_path, capsys):
    run = _copy_run(finished_run, tmp_path / "shipped")
    (run / "checkpoint.npz").unlink()  # what a campaign restores from its shipped policies
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    refused(
        train.main,
        ["--policy", "sa_lh", "--terrain", "flat", "--out", str(run), "--no-compare"],
        tmp_path,
        capsys,
        "already holds a run (config.yaml, log.csv, best.npz",
    )
    refused(
        train.main,
        ["--resume", "--out", str(run), "--no-compare"],
        tmp_path,
        capsys,
        "but no checkpoint.npz; there is nothing to resume",
    )
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_a_resume_rewrites_what_a_kill_after_the_checkpoint_left_behind(finished_run, tmp_path, capsys):
    run = _copy_run(finished_run, tmp_path / "killed")
    whole = {name: (run / name).read_bytes() for name in ("log.csv", "episodes.csv", "best.npz")}
    # As if killed between writing the checkpoint and the files derived from it.
    (run / "log.csv").write_text((run / "log.csv").read_text().splitlines()[0] + "\n")
    (run / "episodes.csv").write_text("generation,candidate,terrain_seed,eval,termination,distance\n")
    save_parameters(run / "best.npz", np.zeros(9), "sa_lh")
    assert train.main(["--resume", "--out", str(run), "--no-compare"]) == 0
    assert {name: (run / name).read_bytes() for name in whole} == whole


def test_a_resume_is_not_refused_by_the_worker_count_of_a_bigger_machine(finished_run, tmp_path, capsys):
    run = _copy_run(finished_run, tmp_path / "big")
    text = (run / "config.yaml").read_text()
    (run / "config.yaml").write_text(text.replace("workers: 1", f"workers: {MAX_WORKERS * 5}"))
    refused(
        train.main,
        ["--resume", "--out", str(run), "--no-compare"],
        tmp_path,
        capsys,
        f"asks for {MAX_WORKERS * 5} workers; this machine allows at most {MAX_WORKERS}: pass --workers",
    )
    assert train.main(["--resume", "--out", str(run), "--workers", "1", "--generations", "2", "--no-compare"]) == 0
    assert len((run / "log.csv").read_text().splitlines()) == 3


def test_one_rule_for_parameter_files_their_stored_config_is_the_truth(workdir, capsys):
    from hexdrake.commands import evaluate

    slow_walk = WalkConfig(
        policy="sa_lh", terrain="flat", seconds=1.0, generator=dataclasses.replace(GeneratorConfig(), speed=0.5)
    )
    save_parameters(workdir / "slow.npz", np.zeros(9), "sa_lh", dump_yaml(TrainConfig(walk=slow_walk)))
    message = "slow.npz: trained at generator speed 0.5, not the requested --speed 1"
    refused(walk.main, ["--policy", "sa_lh", "--params", "slow.npz"], workdir, capsys, message)
    refused(
        compare.main, ["--policies", "sa_lh", "--params", "sa_lh=slow.npz", "--out", "cmp"], workdir, capsys, message
    )
    # A flat-trained file renamed to another terrain's name is refused by the grid.
    flat = WalkConfig(policy="sa_lh", terrain="flat", seconds=1.0)
    (workdir / "policies").mkdir()
    save_parameters(
        workdir / "policies" / "sa_lh_stairs_s0.npz", np.zeros(9), "sa_lh", dump_yaml(TrainConfig(walk=flat))
    )
    refused(
        evaluate.main,
        ["--policies", "sa_lh", "--terrains", "stairs", "--params-dir", "policies", "--out", "ev"],
        workdir,
        capsys,
        "sa_lh_stairs_s0.npz: trained on 'flat', not 'stairs' as its name says",
    )


# ------------------------------------------------------ concurrent processes
def _train_command(out: Path, generations: int = 3) -> list[str]:
    return [
        sys.executable,
        "-m",
        "hexdrake.train",
        "--policy",
        "sa_lh",
        "--terrain",
        "flat",
        "--seconds",
        "1",
        "--generations",
        str(generations),
        "--population",
        "4",
        "--workers",
        "1",
        "--terrain-seeds",
        "0",
        "--out",
        str(out),
        "--no-compare",
    ]


def _wait_for(path: Path, process: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert process.poll() is None, process.communicate()[1][-2000:]
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.05)


@pytest.mark.slow
def test_a_training_stopped_before_its_first_checkpoint_resumes_with_the_command_it_printed(tmp_path):
    full = subprocess.run(_train_command(tmp_path / "full", generations=2), capture_output=True, text=True, timeout=600)
    assert full.returncode == 0, full.stderr[-2000:]
    out = tmp_path / "stopped"
    stopped = subprocess.Popen(
        _train_command(out, generations=2), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    _wait_for(out / "config.yaml", stopped)
    stopped.send_signal(signal.SIGTERM)
    _, stderr = stopped.communicate(timeout=120)
    assert stopped.returncode == 130, stderr[-2000:]
    assert not (out / "checkpoint.npz").exists()  # stopped before its first generation ended
    printed = re.search(r"resume with `python -m hexdrake\.train (.*)`", stderr)
    assert printed, stderr[-2000:]
    resumed = subprocess.run(
        [sys.executable, "-m", "hexdrake.train", *shlex.split(printed.group(1))],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert (out / "log.csv").read_text() == (tmp_path / "full" / "log.csv").read_text()


@pytest.mark.slow
def test_a_second_trainer_started_beside_a_running_one_touches_nothing(tmp_path):
    out = tmp_path / "L"
    first = subprocess.Popen(_train_command(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(out / "config.yaml", first)
        config_before = (out / "config.yaml").read_bytes()
        second = subprocess.run(_train_command(out), capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        assert "already holds a run" in second.stderr or "is running in this directory" in second.stderr
        assert (out / "config.yaml").read_bytes() == config_before
        _, err = first.communicate(timeout=300)
        assert first.returncode == 0, err[-2000:]
    finally:
        if first.poll() is None:
            first.kill()
    assert len((out / "log.csv").read_text().splitlines()) == 4  # the first run finished all 3 generations
    again = subprocess.run(
        _train_command(out, generations=4)[:-1] + ["--resume", "--no-compare"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert again.returncode == 0, again.stderr[-2000:]


def _sigint_as_from_a_terminal() -> None:
    """A shell starts a background job with SIGINT ignored, and its children inherit that (Python then installs
    no KeyboardInterrupt handler); a command run from a terminal has SIGINT at its default, as here."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_ctrl_c_and_sigterm_end_training_with_a_resume_hint_and_no_traceback(tmp_path):
    for signum in (signal.SIGINT, signal.SIGTERM):
        out = tmp_path / f"run_{signum}"
        command = _train_command(out, generations=50)
        command[command.index("--workers") + 1] = "2"
        process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_sigint_as_from_a_terminal
        )
        _wait_for(out / "checkpoint.npz", process, timeout=300)
        process.send_signal(signum)
        _, err = process.communicate(timeout=120)
        assert process.returncode == 130, err[-2000:]
        assert f"interrupted: resume with `python -m hexdrake.train --resume --out {out}`" in err
        assert "Traceback" not in err and "BrokenPipeError" not in err, err[-3000:]


@pytest.mark.slow
def test_a_second_campaign_into_the_same_directory_is_refused_and_the_first_finishes(tmp_path):
    out = tmp_path / "H"
    command = [
        sys.executable,
        "-m",
        "hexdrake.experiment",
        "--budget",
        "small",
        "--policies",
        "sa",
        "sa_lh",
        "--terrains",
        "flat",
        "--workers",
        "1",
        "--no-plots",
        "--out",
        str(out),
    ]
    first = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(out / "experiment.yaml", first, timeout=300)
        second = subprocess.run(command, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr[-2000:]
        assert "is running in this directory" in second.stderr and "Traceback" not in second.stderr
        _, err = first.communicate(timeout=900)
        assert first.returncode == 0, err[-2000:]
    finally:
        if first.poll() is None:
            first.kill()
    assert (out / "results.md").is_file()
    rerun = subprocess.run(command, capture_output=True, text=True, timeout=900)  # finished: skips, re-reports
    assert rerun.returncode == 0, rerun.stderr[-2000:]


@pytest.mark.slow
def test_an_evaluation_directory_is_locked_and_keeps_no_stale_plot(tmp_path, capsys):
    from hexdrake.commands import evaluate
    from hexdrake.common.locks import DirectoryLock

    out = tmp_path / "ev"
    out.mkdir()
    # An earlier evaluation's directory: its results and a plot this grid does not draw.
    shipped = Path(__file__).resolve().parents[1] / "docs" / "results" / "results_speed1.csv"
    (out / "results.csv").write_text(shipped.read_text())
    (out / "speed.png").write_bytes(b"a plot of an earlier grid")
    with DirectoryLock(out).held():
        assert (
            evaluate.main(
                [
                    "--policies",
                    "sa",
                    "--terrains",
                    "flat",
                    "--seeds",
                    "1",
                    "--evals",
                    "1",
                    "--seconds",
                    "0.5",
                    "--workers",
                    "1",
                    "--out",
                    str(out),
                ]
            )
            == 2
        )
        assert "is running in this directory" in capsys.readouterr().err
    assert (
        evaluate.main(
            [
                "--policies",
                "sa",
                "--terrains",
                "flat",
                "--seeds",
                "1",
                "--evals",
                "1",
                "--seconds",
                "0.5",
                "--workers",
                "1",
                "--speed-sweep",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert not (out / "speed.png").exists()  # no speed sweep this time: the old plot is gone
    assert (out / "results.csv").is_file() and (out / "bars.png").is_file()


def test_a_corrupt_timings_file_stops_a_campaign_before_it_writes_anything(workdir, capsys):
    from hexdrake.commands import experiment

    (workdir / "H").mkdir()
    (workdir / "H" / "timings.csv").write_text("part,wall_seconds\nsa_lh_flat,soon\n")
    refused(
        experiment.main,
        ["--budget", "small", "--policies", "sa_lh", "--terrains", "flat", "--out", "H"],
        workdir,
        capsys,
        "H/timings.csv, line 2: expected 'part,seconds' with seconds >= 0",
    )
    assert not (workdir / "H" / "experiment.yaml").exists()
