"""An episode recorded in Meshcat and written as a self-contained HTML replay."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat

from hexdrake.simulation.diagram import WalkConfig, build_walking_diagram
from hexdrake.simulation.episode import Episode, EpisodeResult
from hexdrake.viewing.meshcat import recording_meshcat, write_replay


def run_episode(
    walk: WalkConfig,
    theta: np.ndarray | None = None,
    noise_seed: int = 0,
    meshcat: Meshcat | None = None,
    record: str | Path | None = None,
) -> EpisodeResult:
    """One episode of `walk` with parameters `theta`, shown in `meshcat` if given; with `record`, also written
    as a self-contained HTML replay there (through `recording_meshcat` if no Meshcat is given: no URL printed)."""
    if record is not None:
        if meshcat is None:
            with recording_meshcat() as own:
                return _run(walk, theta, noise_seed, own, record)
    return _run(walk, theta, noise_seed, meshcat, record)


def _run(
    walk: WalkConfig, theta: np.ndarray | None, noise_seed: int, meshcat: Meshcat | None, record: str | Path | None
) -> EpisodeResult:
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


def record_episode(
    walk: WalkConfig, theta: np.ndarray, path: str | Path, noise_seed: int = 0, meshcat: Meshcat | None = None
) -> Path:
    """Simulates one episode of `walk` with parameters `theta` and writes it as an HTML replay at `path`.

    Without a `meshcat`, the episode is recorded in a process of its own: a Meshcat server lives as long as the
    diagram that draws into it, and pydrake never frees a diagram with Python systems, so recorded here it would
    listen until this process ends. The child's server closes when the child does."""
    if meshcat is not None:
        run_episode(walk, theta, noise_seed, meshcat, record=path)
        return Path(path)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        pool.submit(_record_in_own_process, walk, theta, str(path), noise_seed).result()
    return Path(path)


def _record_in_own_process(walk: WalkConfig, theta: np.ndarray, path: str, noise_seed: int) -> None:
    run_episode(walk, theta, noise_seed, record=path)
