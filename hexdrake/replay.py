"""Meshcat: a live view on localhost, and self-contained HTML replays of episodes.

Meshcat binds to localhost unless a host is given (Drake's own default is
every interface); port 0 lets the system pick a free port.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

from hexdrake.files import atomic_write_text

if TYPE_CHECKING:
    from hexdrake.diagram import WalkConfig


def start_meshcat(host: str = "localhost") -> Meshcat:
    """A Meshcat server on `host` (default localhost) at a free port."""
    params = MeshcatParams()
    params.host = host
    params.port = 0
    return Meshcat(params)


def write_replay(meshcat: Meshcat, path: str | Path) -> Path:
    """Writes meshcat's self-contained HTML (atomically: no half-written file)."""
    return atomic_write_text(path, meshcat.StaticHtml())


def record_episode(walk: WalkConfig, theta: np.ndarray, path: str | Path, noise_seed: int = 0,
                   meshcat: Meshcat | None = None) -> Path:
    """Simulates one episode of `walk` with parameters `theta` and writes it as an HTML replay at `path`."""
    from hexdrake.diagram import build_walking_diagram
    from hexdrake.episode import Episode

    if walk.physics.engine != "drake":
        raise ValueError("a Meshcat replay needs physics.engine 'drake'")
    meshcat = meshcat if meshcat is not None else start_meshcat()
    walking = build_walking_diagram(walk, meshcat=meshcat)
    episode = Episode(walking)
    if np.asarray(theta).size:
        episode.set_parameters(theta)
    walking.visualizer.StartRecording()
    episode.run(noise_seed=noise_seed)
    walking.visualizer.StopRecording()
    walking.visualizer.PublishRecording()
    return write_replay(meshcat, path)
