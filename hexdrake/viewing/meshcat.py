"""Meshcat: a live view on localhost, and self-contained HTML replays.

Meshcat binds to localhost unless a host is given (Drake's own default is
every interface); port 0 lets the system pick a free port.
"""

from __future__ import annotations

from pathlib import Path

from pydrake.geometry import Meshcat, MeshcatParams

from hexdrake.common.files import atomic_write_text


def start_meshcat(host: str = "localhost") -> Meshcat:
    """A Meshcat server on `host` (default localhost) at a free port."""
    params = MeshcatParams()
    params.host = host
    params.port = 0
    return Meshcat(params)


def write_replay(meshcat: Meshcat, path: str | Path) -> Path:
    """Writes meshcat's self-contained HTML (atomically: no half-written file)."""
    return atomic_write_text(path, meshcat.StaticHtml())
