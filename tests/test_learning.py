"""Learning: networks in the context, the six policies, the evaluator's equations, the trainer."""

import logging
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from hexdrake.common.files import load_parameters, save_parameters
from hexdrake.contract.signals import EPISODE_SUMS, GENERATOR_STATE
from hexdrake.control.networks import NetworkConfig
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.trainer import WORST_REWARD, Trainer
from hexdrake.scoring.evaluator import Evaluator, Scores, planned_samples
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode, Termination
from hexdrake.simulation.runners import PoolRunner, SerialRunner, Task, make_runner


@pytest.mark.slow
def test_weights_in_the_context_change_behaviour_without_rebuild():
    walking = build_walking_diagram(WalkConfig(terrain="flat", policy="sa_gp"))
    episode = Episode(walking)
    walks = episode.run(4.0)
    never_swing = np.zeros(walking.num_parameters)
    never_swing[-1] = -1.0  # bias only: output < 0 for every leg, always stance
    episode.set_parameters(never_swing)
    stands = episode.run(4.0)
    assert walks.displacement_xy[0] > 0.2
    assert stands.displacement_xy[0] < 0.1  # the torso shifts within the legs' range, then every leg is stuck
    episode.set_parameters(walking.initial_parameters())
    again = episode.run(4.0)
    np.testing.assert_array_equal(again.trajectory, walks.trajectory)


@pytest.mark.slow
def test_leg_lift_network_raises_the_swing_feet():
    walking = build_walking_diagram(WalkConfig(terrain="flat", policy="sa_lh"))
    episode = Episode(walking)
    port = walking.diagram.GetOutputPort("generator_state")

    def highest_foot(theta):
        episode.set_parameters(theta)
        episode.reset()
        top = 0.0
        for k in range(60):
            episode.simulator.AdvanceTo(0.05 * (k + 1))
            top = max(top, port.Eval(episode.context)[GENERATOR_STATE.feet].reshape(6, 3)[:, 2].max())
        return top

    default = highest_foot(np.zeros(9))
    raised = np.zeros(9)
    raised[-1] = 0.04  # bias: +4 cm on every leg's lift (Eq. 2.2's h_i)
    assert highest_foot(raised) == pytest.approx(default + 0.04, abs=0.004)


@pytest.mark.parametrize(
    "policy, count", [("sa", 0), ("sa_gp", 26), ("sa_th", 26), ("sa_lh", 9), ("lsa", 61), ("lua", 936)]
)
def test_the_six_policies_build_and_simulate(policy, count):
    walking = build_walking_diagram(WalkConfig(terrain="bumps", policy=policy))
    assert walking.num_parameters == count  # Tables 2.4, 2.6, 2.8, 2.10
    r = Episode(walking).run(0.5)
    assert r.termination is Termination.TIME_LIMIT and r.sim_seconds == pytest.approx(0.5)
    assert r.episode_sums[EPISODE_SUMS.index("samples")] == 25  # one evaluator sample per 20 ms step


def test_lua_hidden_layer_variant_has_table_2_10_size():
    config = WalkConfig(terrain="flat", policy="lua", network=NetworkConfig(lua_hidden=[20]))
    assert build_walking_diagram(config).num_parameters == 1418


def test_evaluator_matches_a_hand_computation_on_a_scripted_trajectory():
    period, c = 0.02, 0.15
    times = np.arange(0, 2.0 + 1e-9, 0.005)
    rng = np.random.default_rng(0)
    torso = np.zeros((len(times), 13))
    torso[:, 0] = 0.3 * times + 0.02 * np.sin(3 * times)
    torso[:, 3] = 1.0
    torso[:, 7:10] = np.column_stack([0.3 + 0.06 * np.cos(3 * times), 0.1 * np.sin(5 * times), 0 * times])
    torso[:, 10:13] = np.column_stack([np.sin(2 * times), 0.5 * np.cos(times), 0.2 * times])
    torque = rng.normal(0, 0.5, (len(times), 18))
    builder = DiagramBuilder()
    evaluator = builder.AddSystem(Evaluator(period, angular_weight=c))
    torso_src = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, torso.T)))
    torque_src = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, torque.T)))
    builder.Connect(torso_src.get_output_port(), evaluator.torso_state_port)
    builder.Connect(torque_src.get_output_port(), evaluator.joint_torque_port)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    sums = evaluator.GetOutputPort("episode_sums").Eval(evaluator.GetMyContextFromRoot(simulator.get_context()))
    # By hand: samples at t_j = j * period, j = 0..49 (AdvanceTo(1.0) stops before the update at t = 1.0).
    t = np.arange(50) * period
    x = np.interp(t, times, torso[:, 0])
    v = np.column_stack([np.interp(t, times, torso[:, 7 + k]) for k in range(3)])
    w = np.column_stack([np.interp(t, times, torso[:, 10 + k]) for k in range(3)])
    tau = torque[np.searchsorted(times, t + 1e-12) - 1]
    a = np.diff(v, axis=0) / period + c * np.diff(w, axis=0) / period
    acc_sum = np.sum(a * a)
    power_sum = np.sum(np.abs(tau[:-1])) * period
    np.testing.assert_allclose(sums, [x[-1] - x[0], acc_sum, power_sum, 50], rtol=1e-9)
    scores = Scores.from_sums([sums, sums], planned_samples=50)
    assert scores.D == pytest.approx((x[-1] - x[0]) / 50)  # Eq. 2.26, E = 2 identical runs
    assert scores.S_d == pytest.approx(-acc_sum / (x[-1] - x[0]))
    assert scores.P_d == pytest.approx(power_sum / (x[-1] - x[0]))


def _small_train_config(**overrides) -> TrainConfig:
    base = dict(generations=2, population=4, workers=1, walk=WalkConfig(policy="sa_lh", terrain="bumps", seconds=1.5))
    base.update(overrides)
    return TrainConfig(**base)


def _train(config: TrainConfig, tmp_path, runner) -> Trainer:
    trainer = Trainer(config, tmp_path, runner, progress=False)
    trainer.run()
    runner.close()
    return trainer


@pytest.mark.slow
def test_same_seed_same_result_with_1_and_2_workers(tmp_path):
    config = _small_train_config()
    one = _train(config, tmp_path / "one", SerialRunner(config.walk))
    two = _train(config, tmp_path / "two", PoolRunner(config.walk, 2))
    np.testing.assert_array_equal(one.best_theta, two.best_theta)
    assert (tmp_path / "one" / "log.csv").read_text() == (tmp_path / "two" / "log.csv").read_text()
    other = _train(_small_train_config(search_seed=1), tmp_path / "three", SerialRunner(config.walk))
    assert not np.array_equal(one.best_theta, other.best_theta)


@pytest.mark.slow
def test_same_seed_same_result_on_ray(tmp_path):
    pytest.importorskip("ray")
    config = _small_train_config()
    serial = _train(config, tmp_path / "serial", SerialRunner(config.walk))
    ray_run = _train(config, tmp_path / "ray", make_runner(config.walk, 2, backend="ray"))
    np.testing.assert_array_equal(serial.best_theta, ray_run.best_theta)


def _train_cli(out, *extra, wait=True):
    cmd = [
        sys.executable,
        "-m",
        "hexdrake.train",
        "--policy",
        "sa_lh",
        "--terrain",
        "bumps",
        "--generations",
        "3",
        "--population",
        "4",
        "--seconds",
        "1.5",
        "--workers",
        "1",
        "--out",
        str(out),
        "--no-compare",
        *extra,
    ]
    if wait:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.slow
def test_resume_after_a_kill_mid_generation_gives_the_same_log(tmp_path):
    full = _train_cli(tmp_path / "full")
    assert full.returncode == 0, full.stderr
    killed = _train_cli(tmp_path / "killed", wait=False)
    log = tmp_path / "killed" / "log.csv"
    deadline = time.time() + 300
    while time.time() < deadline and not (log.exists() and log.read_text().count("\n") >= 2):
        time.sleep(0.05)
    time.sleep(0.5)  # into generation 2
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    assert log.read_text().count("\n") == 2  # header + generation 1: it died mid-generation
    assert not list((tmp_path / "killed").glob("*.part"))
    resumed = _train_cli(tmp_path / "killed", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert log.read_text() == (tmp_path / "full" / "log.csv").read_text()
    a = load_parameters(tmp_path / "full" / "best.npz")
    b = load_parameters(tmp_path / "killed" / "best.npz")
    np.testing.assert_array_equal(a["theta"], b["theta"])
    again = _train_cli(tmp_path / "killed")
    assert again.returncode == 2 and "--resume" in again.stderr


@pytest.mark.slow
def test_the_train_command_says_what_it_trains_first_and_records_its_replay_without_a_live_server(tmp_path):
    out = tmp_path / "run"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "hexdrake.train",
            "--policy",
            "sa_lh",
            "--terrain",
            "flat",
            "--generations",
            "1",
            "--population",
            "2",
            "--seconds",
            "0.5",
            "--terrain-seeds",
            "0",
            "--workers",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    first = run.stdout.splitlines()[0]
    assert first.startswith(
        "training sa_lh on flat by CMA-ES (search seed 0): 1 generations x 2 candidates x "
        "terrain seeds 0 x 1 noise seed(s) = 2 episodes of 0.5 s"
    ), first
    assert "held-out terrain seeds 101 102 103 104" in first and first.endswith(f"writing {out}/")
    assert (out / "best_episode.html").stat().st_size > 100_000
    assert "Meshcat" not in run.stderr and "localhost:" not in run.stdout + run.stderr


@pytest.mark.slow
def test_failing_candidates_get_the_worst_reward_and_training_goes_on(tmp_path, caplog):
    config = _small_train_config(generations=1)
    trainer = Trainer(config, tmp_path, SerialRunner(config.walk), progress=False)
    good = trainer.theta0
    bad = good.copy()
    bad[0] = np.nan
    with caplog.at_level(logging.WARNING, logger="hexdrake.learning.trainer"):
        rewards, episodes = trainer.evaluate([good, bad], generation=0)
    assert rewards[1] == WORST_REWARD and rewards[0] > WORST_REWARD
    assert "worst reward" in caplog.text and "NaN" in caplog.text
    trainer.run()
    assert (tmp_path / "best.npz").exists()


@pytest.mark.slow
def test_a_crashed_worker_is_replaced(tmp_path):
    # 6 episodes of 20 s (about 1.7 s of wall time each at the 20 ms step, three per worker after a 2-3 s
    # start): the kill at 4 s lands while every worker is busy.
    walk = WalkConfig(policy="sa_lh", terrain="bumps", seconds=20.0)
    tasks = [Task(np.zeros(9) + 0.005 * k, 0, 0) for k in range(6)]
    expected = SerialRunner(walk).map(tasks)
    pool = PoolRunner(walk, 2)
    killed = []
    try:

        def kill_one_worker():
            time.sleep(4.0)
            killed.append(pool.processes[0].pid)
            os.kill(killed[0], signal.SIGKILL)

        killer = threading.Thread(target=kill_one_worker)
        killer.start()
        results = pool.map(tasks)
        killer.join()
        replacement = pool.processes[0].pid
    finally:
        pool.close()
    assert killed and replacement != killed[0]
    for got, want in zip(results, expected):
        assert got.ok, got.error
        np.testing.assert_array_equal(got.sums, want.sums)


@pytest.mark.slow
def test_a_worker_retires_after_building_its_share_of_diagrams_with_the_same_numbers():
    # Five terrain seeds, one diagram each: with two diagrams per worker, each worker is replaced after its second
    # build, and every result is the one a single process gets.
    walk = WalkConfig(policy="sa_lh", terrain="bumps", seconds=1.0)
    tasks = [Task(np.zeros(9) + 0.005 * k, k, 0) for k in range(5)]
    expected = SerialRunner(walk).map(tasks)
    pool = PoolRunner(walk, 2, diagrams_per_worker=2)
    try:
        first = [p.pid for p in pool.processes]
        results = pool.map(tasks)
        now = [p.pid for p in pool.processes]
    finally:
        pool.close()
    assert not set(first) & set(now), "every worker built two diagrams and was replaced"
    for got, want in zip(results, expected):
        assert got.ok, got.error
        np.testing.assert_array_equal(got.sums, want.sums)


def test_one_worker_runs_in_a_process_of_its_own_once_its_diagrams_would_outgrow_one_share():
    from hexdrake.simulation.runners import make_runner

    walk = WalkConfig(policy="sa_lh", terrain="bumps", seconds=1.0)
    assert isinstance(make_runner(walk, 1, diagrams=3, diagrams_per_worker=3), SerialRunner)
    runner = make_runner(walk, 1, diagrams=4, diagrams_per_worker=3)
    try:
        assert isinstance(runner, PoolRunner) and len(runner.processes) == 1
    finally:
        runner.close()


def test_parameter_files_are_checked(tmp_path):
    good = save_parameters(tmp_path / "good.npz", np.ones(9), "sa_lh")
    assert load_parameters(good, policy="sa_lh", expected_size=9)["theta"].sum() == 9
    with pytest.raises(ValueError, match="needs 61 parameters, the file has 9"):
        load_parameters(good, expected_size=61)
    with pytest.raises(ValueError, match="for policy 'sa_lh', not 'lsa'"):
        load_parameters(good, policy="lsa")
    nan = save_parameters(tmp_path / "nan.npz", np.array([1.0, np.nan]), "sa_lh")
    with pytest.raises(ValueError, match="NaN or inf"):
        load_parameters(nan)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, theta=np.array([object()], dtype=object), policy=np.array("sa_lh"))
    with pytest.raises(ValueError, match="pickle"):
        load_parameters(pickled)
    run = subprocess.run(
        [sys.executable, "-m", "hexdrake.walk", "--policy", "lsa", "--params", str(good), "--seconds", "1"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2 and "sa_lh" in run.stderr


@pytest.mark.parametrize(
    "args, message",
    [
        (["--policy", "sa"], "no parameters to train"),
        (["--policy", "xyz"], "accepted values are"),
        (["--population", "1"], "population: must be >= 2"),
        (["--generations", "0"], "generations: must be an integer in [1, "),
        (["--terrain", "moon"], "unknown terrain 'moon'"),
    ],
)
def test_train_cli_bad_input_exits_2(args, message, tmp_path, capsys):
    from hexdrake.commands.train import main

    assert main([*args, "--out", str(tmp_path / "r")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_short_training_run_writes_a_complete_run_directory(tmp_path):
    from hexdrake.commands.train import main
    from hexdrake.common.config import load_yaml

    out = tmp_path / "run"
    code = main(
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
            "0.6",
            "--workers",
            "1",
            "--out",
            str(out),
            "--no-compare",
        ]
    )
    assert code == 0
    config = load_yaml(TrainConfig, out / "config.yaml")
    assert (config.walk.policy, config.walk.terrain, config.walk.seconds, config.generations) == (
        "sa_lh",
        "flat",
        0.6,
        1,
    )
    rows = (out / "log.csv").read_text().splitlines()
    assert rows[0].startswith("generation,evaluations,best_reward") and len(rows) == 2
    best = load_parameters(out / "best.npz", policy="sa_lh", expected_size=9)
    assert best["reward"] == pytest.approx(float(rows[1].split(",")[2]))
    assert best["reward"] > 0  # the lifted legs still walk forward on flat ground
    assert sorted(p.name for p in out.iterdir()) == [
        "best.npz",
        "checkpoint.npz",
        "config.yaml",
        "episodes.csv",
        "log.csv",
    ]
    episodes = (out / "episodes.csv").read_text().splitlines()
    assert episodes[0] == "generation,candidate,terrain_seed,eval,termination,distance"
    assert len(episodes) == 1 + 2 and all(",time_limit," in row for row in episodes[1:])


@pytest.mark.slow
def test_selection_re_scores_the_best_candidates_and_ships_the_best_re_score(tmp_path):
    from hexdrake.learning.config import SelectionConfig
    from hexdrake.learning.run import train_run

    config = _small_train_config(terrain_seeds=[0], selection=SelectionConfig(candidates=3, terrain_seeds=[7, 8]))
    result = train_run(config, tmp_path / "run", compare=False)
    rows = (tmp_path / "run" / "selection.csv").read_text().strip().splitlines()
    header, rows = rows[0].split(","), [dict(zip(rows[0].split(","), r.split(","))) for r in rows[1:]]
    assert header == ["rank", "generation", "candidate", "training_reward", "rescored_reward", "chosen"]
    assert len(rows) == 3 and sum(int(r["chosen"]) for r in rows) == 1
    # The candidates are the three best training rewards, best first, as the log's generations scored them.
    training = [float(r["training_reward"]) for r in rows]
    assert training == sorted(training, reverse=True)
    log_best = max(float(line.split(",")[5]) for line in (tmp_path / "run" / "log.csv").read_text().splitlines()[1:])
    assert training[0] == pytest.approx(log_best, rel=1e-8)
    chosen = next(r for r in rows if r["chosen"] == "1")
    assert float(chosen["rescored_reward"]) == max(float(r["rescored_reward"]) for r in rows)
    shipped = load_parameters(tmp_path / "run" / "best.npz", policy="sa_lh")
    best_of_training = load_parameters(tmp_path / "run" / "training_best.npz", policy="sa_lh")
    assert shipped["reward"] == pytest.approx(float(chosen["rescored_reward"]), rel=1e-8)
    assert best_of_training["reward"] == pytest.approx(log_best, rel=1e-8)
    np.testing.assert_array_equal(shipped["theta"], result.best_theta)
    # The re-score is what the candidate does on the validation terrains: rerun it there and get the same D.
    runner = SerialRunner(config.walk)
    tasks = [Task(shipped["theta"], seed, (77_000 + 64 * seed) % 2**31) for seed in (7, 8)]
    sums = [r.sums for r in runner.map(tasks)]
    runner.close()
    assert Scores.from_sums(sums, planned_samples(1.5, config.walk.generator.period)).D == pytest.approx(
        shipped["reward"], rel=1e-12
    )
    # A resume of the finished run redoes the selection to the same files.
    before = {n: (tmp_path / "run" / n).read_bytes() for n in ("best.npz", "selection.csv", "training_best.npz")}
    train_run(config, tmp_path / "run", resume=True, compare=False)
    assert {n: (tmp_path / "run" / n).read_bytes() for n in before} == before


def test_selection_terrains_may_not_be_training_or_held_out_terrains():
    from hexdrake.learning.config import SelectionConfig

    with pytest.raises(ValueError, match=r"selection.terrain_seeds: \[0\] are training or held-out terrains"):
        _small_train_config(terrain_seeds=[0, 1], selection=SelectionConfig(candidates=2, terrain_seeds=[0, 9]))
    with pytest.raises(ValueError, match="selection.candidates"):
        SelectionConfig(candidates=-1)


@pytest.mark.parametrize("policy", ["sa", "sa_gp", "sa_th", "sa_lh", "lsa", "lua"])
def test_the_starting_parameters_are_the_diagrams_without_building_it(policy):
    from hexdrake.control.networks import NetworkConfig, initial_policy_parameters

    for network in (NetworkConfig(), NetworkConfig(gp_hidden=[4])):
        walk = WalkConfig(policy=policy, terrain="flat", network=network)
        np.testing.assert_array_equal(
            initial_policy_parameters(policy, network), build_walking_diagram(walk).initial_parameters()
        )
