"""Terrain estimation and policy switching: the classifier, the estimator, the switcher's hysteresis, and a switched
walk over a boundary."""

import dataclasses
import json

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from hexdrake.common.seeds import course_evaluation_seeds
from hexdrake.contract.names import PRESET_NAMES
from hexdrake.contract.signals import GENERATOR_STATE
from hexdrake.control.movement import GeneratorConfig
from hexdrake.control.switcher import PolicySwitcher, SwitchConfig
from hexdrake.learning.parameters import read_policy_bank
from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode
from hexdrake.world.terrain_classifier import (
    confusion,
    course_windows,
    fit_classifier,
    load_classifier,
)

SHIPPED = "models/estimator/terrain_classifier.npz"
TILE = GeneratorConfig().tile_size


def test_the_shipped_classifier_tells_the_presets_apart_on_held_out_courses():
    """Window by window on four held-out courses: far above chance (20 %) on every preset; flat ground, rocks and
    stairs recognised in most windows (bumps and big bumps, one noise at two amplitudes, are the hard pair)."""
    matrix = confusion(load_classifier(SHIPPED), course_evaluation_seeds(4), TILE)
    recall = matrix.diagonal() / matrix.sum(axis=1)
    assert np.all(recall > 0.5), dict(zip(PRESET_NAMES, recall.round(2)))
    for name in ("flat", "rocks", "stairs"):
        assert recall[PRESET_NAMES.index(name)] > 0.75, dict(zip(PRESET_NAMES, recall.round(2)))


def test_a_fit_learns_from_its_windows_and_a_stale_file_is_refused(tmp_path):
    features, labels = course_windows([200, 201, 202], TILE, windows_per_metre=30)
    fitted = fit_classifier(features, labels, TILE, steps=300)
    untrained = fit_classifier(features, labels, TILE, steps=0)

    def accuracy(c):
        return np.mean([np.argmax(c.probabilities(f)) == k for f, k in zip(features, labels)])

    assert accuracy(fitted) > 0.7 > accuracy(untrained) + 0.3
    path = fitted.save(tmp_path / "c.npz")
    np.testing.assert_array_equal(load_classifier(path).weights, fitted.weights)
    stale = dict(np.load(path, allow_pickle=False))
    stale["window"] = stale["window"] * 2
    np.savez(tmp_path / "stale.npz", **stale)
    with pytest.raises(ValueError, match="fit it again"):
        load_classifier(tmp_path / "stale.npz")
    fitted.check_tile_size(TILE, "a heightmap")
    with pytest.raises(ValueError, match=f"fitted on a heightmap of {TILE:g} m tiles, a heightmap is 0.05 m"):
        fitted.check_tile_size(0.05, "a heightmap")


def _switcher_run(
    estimates: list[np.ndarray], phases: list[np.ndarray], config: SwitchConfig, period: float = 0.02
) -> list[float]:
    """The active preset index after each tick of a lone switcher fed `estimates` and `phases` tick by tick."""
    switcher = PolicySwitcher(config, entry_size=2, period=period)
    simulator = Simulator(switcher)
    context = simulator.get_mutable_context()
    switcher.set_bank(context, np.arange(2.0 * len(config.presets)))
    generator_state = np.zeros(GENERATOR_STATE.size)
    active = []
    for k, (estimate, phase) in enumerate(zip(estimates, phases)):
        switcher.terrain_estimate_port.FixValue(context, estimate)
        generator_state[GENERATOR_STATE.phase] = phase
        switcher.generator_state_port.FixValue(context, generator_state)
        simulator.AdvanceTo((k + 0.5) * period)  # the tick at k * period has run
        active.append(switcher.active_policy_port.Eval(context)[0])
    return active


def _onehot(name: str, p: float = 0.9) -> np.ndarray:
    out = np.full(len(PRESET_NAMES), (1 - p) / (len(PRESET_NAMES) - 1))
    out[PRESET_NAMES.index(name)] = p
    return out


def test_the_switcher_waits_for_a_held_estimate_and_a_stance_change():
    config = SwitchConfig(hold_seconds=0.1, enter_probability=0.7)
    gait = [np.array([k // 10 % 2] * 3 + [1 - k // 10 % 2] * 3, dtype=float) for k in range(200)]  # a change / 10
    flicker = [_onehot("rocks") if k % 4 == 0 else _onehot("flat") for k in range(60)]
    assert set(_switcher_run(flicker, gait, config)) == {PRESET_NAMES.index("flat")}  # never held 0.1 s
    weak = [_onehot("rocks", 0.6)] * 60
    assert set(_switcher_run(weak, gait, config)) == {PRESET_NAMES.index("flat")}  # below enter_probability
    held = [_onehot("flat")] * 12 + [_onehot("rocks")] * 60
    active = _switcher_run(held, gait, config)
    first = active.index(PRESET_NAMES.index("rocks"))
    assert first == 20  # held from tick 12, for 0.1 s by tick 17, then the stance change at tick 20
    assert set(active[first:]) == {PRESET_NAMES.index("rocks")}
    standing = [np.zeros(6)] * 72  # no leg changes phase: no switch however long the estimate holds
    assert set(_switcher_run(held, standing, config)) == {PRESET_NAMES.index("flat")}


def test_the_switcher_feeds_the_networks_the_active_entry():
    config = SwitchConfig(presets=["flat", "rocks"], hold_seconds=0.0)
    switcher = PolicySwitcher(config, entry_size=3, period=0.02)
    context = switcher.CreateDefaultContext()
    switcher.set_bank(context, np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))
    np.testing.assert_array_equal(switcher.policy_parameters_port.Eval(context), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="2 x 3 parameters"):
        switcher.set_bank(context, np.zeros(5))


def test_switched_walks_refuse_what_they_cannot_do():
    with pytest.raises(ValueError, match="policy 'sa' has no networks"):
        WalkConfig(policy="sa", switch=SwitchConfig())
    with pytest.raises(ValueError, match="'oracle' reads a course"):
        WalkConfig(policy="lsa", terrain="rocks", switch=SwitchConfig(estimator="oracle"))
    with pytest.raises(ValueError, match="switch.presets"):
        SwitchConfig(presets=["flat", "flat"])
    coarse = WalkConfig(
        terrain="course",
        policy="lsa",
        switch=SwitchConfig(presets=["flat", "rocks"]),
        terrain_overrides={"order": ["flat", "rocks"], "segment_length": [1.0, 1.0]},
    )
    coarse.generator.tile_size = 2 * TILE
    with pytest.raises(ValueError, match="generator.tile_size is 0.06 m"):
        build_walking_diagram(coarse)


def _walk_over_one_boundary(estimator: str) -> dict:
    """LSA switched between its flat and rocks files on a course of 1 m of flat ground then rocks, stepped by
    hand: per tick the commanded feet's x, the legs' phases and the active preset."""
    walk = WalkConfig(
        terrain="course",
        policy="lsa",
        start="on_terrain",
        seconds=17.0,
        terrain_overrides={"order": ["flat", "rocks"], "segment_length": [1.0, 1.0]},
        switch=SwitchConfig(presets=["flat", "rocks"], estimator=estimator),
    )
    bank = read_policy_bank("models/policies", walk, search_seed=0)
    walking = build_walking_diagram(bank.walk)
    episode = Episode(walking)
    episode.set_parameters(bank.theta)
    episode.reset()
    state_port = walking.diagram.GetOutputPort("generator_state")
    active_port = walking.diagram.GetOutputPort("active_policy")
    period = walk.generator.period
    ticks = int(round(walk.seconds / period))
    feet_x, phase, active = np.zeros((ticks, 6)), np.zeros((ticks, 6)), np.zeros(ticks)
    for k in range(ticks):
        episode.simulator.AdvanceTo((k + 1) * period)
        state = state_port.Eval(episode.context)
        feet_x[k] = state[GENERATOR_STATE.feet][0::3]
        phase[k] = state[GENERATOR_STATE.phase]
        active[k] = active_port.Eval(episode.context)[0]
    boundary = walking.terrain.segments[1].x_start
    return {"feet_x": feet_x, "phase": phase, "active": active, "period": period, "boundary": boundary}


@pytest.mark.slow
@pytest.mark.parametrize("estimator", ["classifier", "oracle"])
def test_the_active_policy_changes_once_within_a_gait_cycle_of_the_feet_crossing(estimator):
    run = _walk_over_one_boundary(estimator)
    active, feet_x, period = run["active"], run["feet_x"], run["period"]
    changes = np.flatnonzero(np.diff(active)) + 1
    assert len(changes) == 1, changes * period
    assert active[0] == PRESET_NAMES.index("flat") and active[-1] == PRESET_NAMES.index("rocks")
    first_foot = np.flatnonzero(feet_x.max(axis=1) > run["boundary"])[0]
    last_foot = np.flatnonzero(feet_x.min(axis=1) > run["boundary"])[0]
    lifts = np.flatnonzero(np.diff(run["phase"][:, 0]) > 0.5)  # left front leg's lift-offs
    cycle = np.median(np.diff(lifts))
    assert first_foot < changes[0] <= last_foot + cycle, (first_foot, changes[0], last_foot, cycle)


@pytest.mark.slow
def test_walk_cli_walks_the_shipped_files_switched(capsys):
    from hexdrake.commands.walk import main

    assert main(["--terrain", "course", "--policy", "switch", "--seconds", "3", "--start", "on_terrain", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["switched"] == list(PRESET_NAMES) and out["estimator"] == "classifier" and out["policy"] == "lsa"
    assert out["distance"] > 0.1
    assert main(["--terrain", "course", "--policy", "switch", "--params", "x.npz"]) == 2
    assert "not with --policy switch" in capsys.readouterr().err
    walk = dataclasses.replace(WalkConfig(policy="lsa", terrain="course", switch=SwitchConfig()))
    with pytest.raises(ValueError, match="no such file"):
        read_policy_bank("models/policies", walk, search_seed=7)


@pytest.mark.slow
def test_meshcat_shows_the_active_policy_over_the_robot():
    """A switched walk viewed in Meshcat: the marker of the policy switched to is the visible one afterwards."""
    from hexdrake.viewing.meshcat import start_meshcat
    from hexdrake.viewing.policy_marker import MARKER_PATH

    meshcat = start_meshcat()
    walk = WalkConfig(
        terrain="course",
        seed=3,
        policy="lsa",
        start="on_terrain",
        seconds=8.0,
        terrain_overrides={"order": ["bumps", "flat"]},
        switch=SwitchConfig(),
    )
    bank = read_policy_bank("models/policies", walk)
    walking = build_walking_diagram(bank.walk, meshcat=meshcat)
    episode = Episode(walking)
    episode.set_parameters(bank.theta)
    result = episode.run()
    assert [row[2:] for row in result.switches] == [[PRESET_NAMES.index("flat"), PRESET_NAMES.index("bumps")]]

    def visible(preset: str) -> bool:  # the packed message ends with msgpack's true (0xc3) or false (0xc2)
        return bytes(meshcat._GetPackedProperty(f"{MARKER_PATH}/{preset}", "visible"))[-1] == 0xC3

    assert visible("bumps") and not visible("flat") and not visible("rocks")
