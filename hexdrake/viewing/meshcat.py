"""Meshcat: a live view on localhost, and self-contained HTML replays.

Meshcat binds to localhost unless a host is given (Drake's own default is
every interface); port 0 lets the system pick a free port.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from pathlib import Path

from pydrake.geometry import Meshcat, MeshcatParams

from hexdrake.common.files import atomic_write_text


def start_meshcat(host: str = "localhost") -> Meshcat:
    """A Meshcat server on `host` (default localhost) at a free port."""
    params = MeshcatParams()
    params.host = host
    params.port = 0
    return Meshcat(params)


@contextlib.contextmanager
def recording_meshcat() -> Iterator[Meshcat]:
    """A Meshcat for recording a replay in a batch job: on localhost at a free port, its "listening for
    connections" line kept out of the output (nobody is meant to connect to it), and deleted on exit so that the
    server closes once the last reference to it goes (pydrake keeps the diagram's visualizer alive until then)."""
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(max(level, logging.WARNING))
    try:
        meshcat = start_meshcat("localhost")
    finally:
        drake_log.setLevel(level)
    try:
        yield meshcat
    finally:
        meshcat.Delete()
        del meshcat


def write_replay(meshcat: Meshcat, path: str | Path) -> Path:
    """Writes meshcat's self-contained HTML (atomically: no half-written file)."""
    return atomic_write_text(path, meshcat.StaticHtml())
