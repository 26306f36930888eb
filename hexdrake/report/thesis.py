"""The thesis's Chapter-3 numbers (Tables 3.1-3.6), as data the report compares against.

Each table gives, per policy, the distance score D, the smoothness per distance S_d and the
power per distance P_d (Section 2.6) on one terrain of Table 2.12: Table 3.1 flat at generator
speed 0.3, Tables 3.2-3.6 flat, bumps, big bumps, rocks and stairs at speed 1.0. The thesis's D
is in its own units (its simulator's step and scale); only ratios between its numbers are
compared with ours (hexdrake.report.secondary), never the numbers themselves.
"""

from __future__ import annotations

import math

THESIS_METRICS: tuple[str, ...] = ("D", "S_d", "P_d")

#: (terrain, speed) -> policy -> (D, S_d, P_d), transcribed from Tables 3.1-3.6.
THESIS_TABLES: dict[tuple[str, float], dict[str, tuple[float, float, float]]] = {
    ("flat", 0.3): {
        "lua": (135.21, -339.17, 61.88),
        "lsa": (32.58, -9.19, 86.67),
        "sa": (28.58, -7.40, 94.85),
        "sa_gp": (31.76, -11.66, 86.65),
        "sa_th": (29.41, -8.93, 93.32),
        "sa_lh": (30.89, -14.14, 96.19),
    },
    ("flat", 1.0): {
        "lua": (135.21, -339.17, 61.88),
        "lsa": (56.59, -68.52, 75.54),
        "sa": (46.50, -36.65, 84.64),
        "sa_gp": (62.01, -35.31, 64.00),
        "sa_th": (52.86, -30.50, 74.81),
        "sa_lh": (54.25, -41.26, 76.20),
    },
    ("bumps", 1.0): {
        "lua": (50.46, -653.42, 162.68),
        "lsa": (43.98, -98.36, 97.75),
        "sa": (28.34, -87.13, 143.19),
        "sa_gp": (37.24, -85.34, 114.46),
        "sa_th": (30.17, -118.68, 137.81),
        "sa_lh": (28.34, -105.33, 139.05),
    },
    ("big_bumps", 1.0): {
        "lua": (26.36, -839.74, 318.13),
        "lsa": (32.03, -160.51, 135.52),
        "sa": (20.83, -173.52, 194.49),
        "sa_gp": (32.79, -168.71, 132.49),
        "sa_th": (20.64, -193.89, 196.69),
        "sa_lh": (22.37, -174.81, 184.01),
    },
    ("rocks", 1.0): {
        "lua": (15.31, -1906.96, 643.16),
        "lsa": (23.03, -210.42, 190.03),
        "sa": (16.31, -202.74, 262.66),
        "sa_gp": (19.62, -228.30, 236.77),
        "sa_th": (17.11, -249.76, 261.26),
        "sa_lh": (20.17, -164.65, 192.82),
    },
    ("stairs", 1.0): {
        "lua": (9.37, -2374.00, 818.58),
        "lsa": (8.24, -481.10, 588.32),
        "sa": (6.97, -251.06, 603.37),
        "sa_gp": (9.96, -219.38, 419.85),
        "sa_th": (6.98, -373.71, 651.10),
        "sa_lh": (15.29, -139.04, 259.58),
    },
}

#: The table number of each (terrain, speed).
THESIS_TABLE_NUMBER: dict[tuple[str, float], str] = {
    ("flat", 0.3): "3.1",
    ("flat", 1.0): "3.2",
    ("bumps", 1.0): "3.3",
    ("big_bumps", 1.0): "3.4",
    ("rocks", 1.0): "3.5",
    ("stairs", 1.0): "3.6",
}


def thesis_value(policy: str, terrain: str, metric: str, speed: float = 1.0) -> float:
    """The thesis's `metric` of `policy` on `terrain` at `speed` (NaN where the thesis has no such number)."""
    row = THESIS_TABLES.get((terrain, speed), {}).get(policy)
    if row is None or metric not in THESIS_METRICS:
        return math.nan
    return row[THESIS_METRICS.index(metric)]


def thesis_ratio(
    a: str, b: str, terrain_a: str, terrain_b: str, metric: str, speed_a: float = 1.0, speed_b: float = 1.0
) -> float:
    """The thesis's `metric` of `a` (on `terrain_a` at `speed_a`) over that of `b` (NaN where it has none)."""
    return thesis_value(a, terrain_a, metric, speed_a) / thesis_value(b, terrain_b, metric, speed_b)


def thesis_retention(terrain: str, policy: str = "sa") -> float:
    """The fraction of its flat-ground D that `policy` keeps on `terrain` in the thesis (Tables 3.2-3.6)."""
    return thesis_ratio(policy, policy, terrain, "flat", "D")
