"""The one reader of parameter files: a file walks in the networks it was trained in, and is refused for others."""

import dataclasses

import numpy as np
import pytest

from hexdrake.common.config import dump_yaml
from hexdrake.common.files import save_parameters
from hexdrake.control.networks import NetworkConfig, policy_parameter_count
from hexdrake.learning.config import TrainConfig
from hexdrake.learning.parameters import read_policy_file
from hexdrake.simulation.diagram import WalkConfig


def _file(tmp_path, walk: WalkConfig, size: int | None = None):
    config = TrainConfig(walk=walk, workers=1)
    theta = np.full(size if size is not None else policy_parameter_count(walk.policy, walk.network), 0.01)
    return save_parameters(tmp_path / "p.npz", theta, walk.policy, dump_yaml(config))


def test_a_file_walks_in_the_networks_it_was_trained_in(tmp_path):
    trained = WalkConfig(policy="sa_th", network=NetworkConfig(th_hidden=[4]))
    path = _file(tmp_path, trained)
    read = read_policy_file(path, WalkConfig(policy="sa_th", terrain="rocks"))
    assert read.walk.network == trained.network and read.walk.terrain == "rocks"
    assert (
        read.theta.size
        == policy_parameter_count("sa_th", trained.network)
        != policy_parameter_count("sa_th", NetworkConfig())
    )
    assert read.trained is not None and len(read.sha256) == 16


def test_a_file_is_refused_for_another_speed_terrain_policy_or_size(tmp_path):
    walk = WalkConfig(policy="sa_lh", terrain="stairs")
    path = _file(tmp_path, walk)
    slower = dataclasses.replace(walk, generator=dataclasses.replace(walk.generator, speed=0.3))
    with pytest.raises(ValueError, match="speed"):
        read_policy_file(path, slower)
    with pytest.raises(ValueError, match="stairs"):
        read_policy_file(path, dataclasses.replace(walk, terrain="rocks"), terrain="rocks")
    with pytest.raises(ValueError, match="not 'lsa'"):
        read_policy_file(path, dataclasses.replace(walk, policy="lsa"))
    short = _file(tmp_path, walk, size=3)
    with pytest.raises(ValueError, match=r"needs \d+ parameters, the file has 3"):
        read_policy_file(short, walk)


def test_a_ppo_export_is_read_by_the_same_reader_and_a_cma_es_file_is_no_ppo_file(tmp_path):
    from pathlib import Path

    from hexdrake.common.files import load_parameters
    from hexdrake.experiment.ppo_runs import shipped_ppo_config

    shipped = Path(__file__).resolve().parents[1] / "models" / "policies" / "ppo_lsa_flat_s0.npz"
    data = load_parameters(shipped, policy="ppo_lsa")
    assert data["trainer"] == "ppo" and "n_steps" in data["trainer_config"]
    config = shipped_ppo_config(shipped)
    assert config.policy == "lsa" and config.walk.terrain == "flat"
    cma_es = _file(tmp_path, WalkConfig(policy="lsa"))
    assert load_parameters(cma_es)["trainer_config"] == ""
    with pytest.raises(ValueError, match=r"p\.npz: not a PPO policy file \(it records no trainer_config\)"):
        shipped_ppo_config(cma_es)
