"""The engine comparison's summary: each engine's walk with intervals, and each engine against Drake per seed.

From the rows of hexdrake.experiment.compare (one per policy, parameter set,
terrain, held-out seed and engine):

  per engine   mean and 95 % t-interval over the terrain seeds of the forward
               distance, S_d, P_d, slip per stance and penetration; falls; the
               closed loop's wall seconds per simulated second and the physics
               block's alone (the floor: hexdrake.simulation.physics_alone).
  vs Drake     each other engine's mean over Drake's on the same seeds, with the
               paired delta-method interval (hexdrake.report.inference.
               paired_ratio_of_means), and the per-seed ratio's median and range
               over the seeds where Drake's walk went at least WALKED_M forward
               (a stalled denominator makes a per-seed ratio meaningless).

`engine_summary` gives the markdown, `engine_plot` the bar chart.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hexdrake.common.files import atomic_write_bytes
from hexdrake.report.inference import paired_ratio_of_means
from hexdrake.report.statistics import Summary

#: m, the Drake walk below which a seed's per-seed ratio is left out of the spread.
WALKED_M = 0.05
#: The reference engine the ratios divide by.
REFERENCE = "drake"


def _value(row: dict, key: str) -> float:
    value = row.get(key)
    if value is None or value == "":
        return math.nan
    if isinstance(value, str):
        return 1.0 if value == "True" else 0.0 if value == "False" else float(value)
    return float(value)


def _groups(rows: Sequence[dict]) -> dict[tuple[str, str, str], dict[str, dict[int, dict]]]:
    """(policy, params_from, terrain) -> engine -> seed -> row, in the rows' order."""
    groups: dict[tuple[str, str, str], dict[str, dict[int, dict]]] = {}
    for row in rows:
        key = (str(row["policy"]), str(row["params_from"]), str(row["terrain"]))
        groups.setdefault(key, {}).setdefault(str(row["engine"]), {})[int(row["seed"])] = row
    return groups


def _interval(values: Sequence[float], scale: float = 1.0, digits: int = 3) -> str:
    s = Summary.of([v * scale for v in values])
    if s.n == 0:
        return "-"
    if s.n == 1 or not math.isfinite(s.low):
        return f"{s.mean:.{digits}f}"
    return f"{s.mean:.{digits}f} [{s.low:.{digits}f}, {s.high:.{digits}f}]"


def _finite_mean(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def _of_means(a: Sequence[float], b: Sequence[float]) -> str:
    num, den = _finite_mean(a), _finite_mean(b)
    return f"{num / den:.2f}" if den and math.isfinite(num / den) else "-"


def engine_summary(rows: Sequence[dict]) -> str:
    """The markdown summary of the module docstring."""
    lines = [
        "| policy | params from | terrain | engine | seeds | distance m [95 %] | S_d | P_d | slip/stance mm | "
        "penetration mm (mean/max) | falls | wall s per s (closed loop / physics alone) |",
        "|" + " --- |" * 12,
    ]
    ratios = [
        "| policy | params from | terrain | engine / drake | distance [95 %] | per seed: median (range, seeds) "
        "| S_d | P_d | wall |",
        "|" + " --- |" * 9,
    ]
    for (policy, source, terrain), engines in _groups(rows).items():
        for engine, by_seed in engines.items():
            rs = list(by_seed.values())
            col = {
                key: [_value(r, key) for r in rs]
                for key in (
                    "distance",
                    "S_d",
                    "P_d",
                    "slip_per_stance",
                    "mean_penetration",
                    "max_penetration",
                    "fell",
                    "wall_per_second",
                    "physics_wall_per_second",
                )
            }
            physics = _finite_mean(col["physics_wall_per_second"])
            lines.append(
                f"| {policy} | {source} | {terrain} | {engine} | {len(rs)} | {_interval(col['distance'])} | "
                f"{_finite_mean(col['S_d']):.4g} | {_finite_mean(col['P_d']):.3g} | "
                f"{_finite_mean(col['slip_per_stance']) * 1e3:.2f} | "
                f"{_finite_mean(col['mean_penetration']) * 1e3:.2f} / {_finite_mean(col['max_penetration']) * 1e3:.2f}"
                f" | {int(np.nansum(col['fell']))} | {_finite_mean(col['wall_per_second']):.3f} / "
                + (f"{physics:.3f} |" if math.isfinite(physics) else "- |")
            )
        reference = engines.get(REFERENCE)
        if reference is None:
            continue
        for engine, by_seed in engines.items():
            if engine == REFERENCE:
                continue
            seeds = [s for s in by_seed if s in reference]
            pairs = {
                key: ([_value(by_seed[s], key) for s in seeds], [_value(reference[s], key) for s in seeds])
                for key in ("distance", "S_d", "P_d", "wall_per_second")
            }
            distance = paired_ratio_of_means(*pairs["distance"])
            low, high = distance.interval()
            interval = (
                f"{distance.ratio:.2f} [{low:.2f}, {high:.2f}]"
                if math.isfinite(low)
                else f"{distance.ratio:.2f}"
                if math.isfinite(distance.ratio)
                else "-"
            )
            a, b = (np.asarray(v) for v in pairs["distance"])
            walked = b >= WALKED_M
            per_seed = a[walked] / b[walked]
            spread = (
                f"{np.median(per_seed):.2f} ({per_seed.min():.2f} to {per_seed.max():.2f}, {walked.sum()})"
                if walked.any()
                else "no seed walked in drake"
            )

            ratios.append(
                f"| {policy} | {source} | {terrain} | {engine} | {interval} | {spread} | "
                f"{_of_means(*pairs['S_d'])} | {_of_means(*pairs['P_d'])} | "
                f"{_of_means(*pairs['wall_per_second'])} |"
            )
    return (
        "\n".join(lines) + "\n\nEach engine against Drake on the same terrain seeds (ratios of means; the "
        f"per-seed spread over seeds where Drake walked at least {WALKED_M:g} m):\n\n" + "\n".join(ratios) + "\n"
    )


def engine_plot(rows: Sequence[dict], path: Path) -> None:
    """Bars per (policy, parameter set, terrain): distance, P_d and wall time per simulated second, per engine."""
    groups = _groups(rows)
    keys = list(groups)
    engines = list(dict.fromkeys(str(r["engine"]) for r in rows))
    width = 0.8 / max(len(engines), 1)
    fig = Figure(figsize=(15, 4.5))
    axes = fig.subplots(1, 3)
    for ax, metric, label in zip(
        axes, ("distance", "P_d", "wall_per_second"), ("distance (m)", "P_d (N m s / m)", "wall s per simulated s")
    ):
        x = np.arange(len(keys))
        for k, engine in enumerate(engines):
            values = [_finite_mean([_value(r, metric) for r in groups[key].get(engine, {}).values()]) for key in keys]
            ax.bar(x + (k - 0.5 * (len(engines) - 1)) * width, values, width, label=engine)
        ax.set_xticks(x, ["\n".join(key) for key in keys], fontsize=7)
        ax.set_ylabel(label)
        ax.legend()
    fig.tight_layout()
    image = io.BytesIO()
    fig.savefig(image, format="png", dpi=110)
    atomic_write_bytes(path, image.getvalue())
