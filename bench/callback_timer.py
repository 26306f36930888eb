"""Wall time spent inside hexdrake's Python system callbacks, measured directly.

`timed_callbacks()` wraps the update and output callbacks (`_update*`, `_calc*`) of every LeafSystem class of the
walking diagram before a diagram is built (Drake binds a callback when the system declares it), so a benchmark
can read how long the simulator spent in Python per simulated second without differencing two runs. The total
counts the outermost callbacks only: a callback that evaluates another system's port (the generator reading the
tripod's gait phase) includes the nested one once. It includes what a callback's reads make Drake compute in C++
(a ContactResults evaluation), and not the simulator's own dispatch into Python. It patches classes in this process
only.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from hexdrake.control.generator import MovementGenerator
from hexdrake.control.networks import (
    EndToEndNetwork,
    GaitPhaseNetwork,
    LegLiftNetwork,
    PolicyNetwork,
    TorsoHeightNetwork,
)
from hexdrake.control.tripod import TripodController
from hexdrake.physics.drake_plant import ContactForcesPerFoot
from hexdrake.scoring.contact_stats import ContactStatistics
from hexdrake.scoring.evaluator import Evaluator
from hexdrake.world.perception import HeightmapSystem, PointCloudSource

SYSTEM_CLASSES = (
    MovementGenerator,
    TripodController,
    Evaluator,
    ContactForcesPerFoot,
    ContactStatistics,
    PolicyNetwork,
    GaitPhaseNetwork,
    TorsoHeightNetwork,
    LegLiftNetwork,
    EndToEndNetwork,
    HeightmapSystem,
    PointCloudSource,
)


@dataclass
class CallbackTimes:
    """total: s spent in the outermost callbacks."""

    total: float = 0.0


@contextmanager
def timed_callbacks() -> Iterator[CallbackTimes]:
    """Within the block, diagrams built time their Python callbacks into the yielded CallbackTimes."""
    times = CallbackTimes()
    depth = [0]
    saved = []
    for cls in SYSTEM_CLASSES:
        for name, method in list(vars(cls).items()):
            if callable(method) and (name.startswith("_update") or name.startswith("_calc")):
                saved.append((cls, name, method))
    for cls, name, method in saved:

        @functools.wraps(method)
        def timed(*args, _method=method, **kwargs):
            depth[0] += 1
            start = time.perf_counter()
            try:
                return _method(*args, **kwargs)
            finally:
                spent = time.perf_counter() - start
                depth[0] -= 1
                if depth[0] == 0:
                    times.total += spent

        setattr(cls, name, timed)
    try:
        yield times
    finally:
        for cls, name, method in saved:
            setattr(cls, name, method)
