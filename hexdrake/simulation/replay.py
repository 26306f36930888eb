"""An episode recorded in Meshcat and written as a self-contained HTML replay."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat

from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode, EpisodeResult
from hexdrake.viewing.meshcat import start_meshcat, write_replay


def run_episode(walk: WalkConfig, theta: np.ndarray | None = None, noise_seed: int = 0,
                meshcat: Meshcat | None = None, record: str | Path | None = None) -> EpisodeResult:
    """One episode of `walk` with parameters `theta`, shown in `meshcat` if given; with `record`, also written
    as a self-contained HTML replay there (a Meshcat on localhost is started if none is given)."""
    if record is not None:
        if walk.physics.engine != "drake":
            raise ValueError("a Meshcat replay needs physics.engine 'drake'")
        meshcat = meshcat if meshcat is not None else start_meshcat()
    walking = build_walking_diagram(walk, meshcat=meshcat)
    episode = Episode(walking)
    if theta is not None and np.asarray(theta).size:
        episode.set_parameters(theta)
    if record is not None:
        walking.visualizer.StartRecording()
    result = episode.run(noise_seed=noise_seed)
    if record is not None:
        assert meshcat is not None
        walking.visualizer.StopRecording()
        walking.visualizer.PublishRecording()
        write_replay(meshcat, record)
    return result


def record_episode(walk: WalkConfig, theta: np.ndarray, path: str | Path, noise_seed: int = 0,
                   meshcat: Meshcat | None = None) -> Path:
    """Simulates one episode of `walk` with parameters `theta` and writes it as an HTML replay at `path`."""
    run_episode(walk, theta, noise_seed, meshcat, record=path)
    return Path(path)
