"""Named layouts of flat vectors: the one idiom for every state, signal and observation vector.

A `Layout` is an ordered list of `Field`s (name, size, unit, meaning, and
whether observation noise is added to it). It gives each field's slice by
attribute (`GENERATOR_STATE.feet`), the total `size`, boolean masks of
flagged fields (`OBSERVATION.noisy_mask()`), and a markdown table for docs.
Vectors stay plain numpy arrays, so the hot paths pay nothing for the names.

    TORSO = Layout("torso_state", Field("p_WB", 3, "m"), Field("quat_WB", 4, "-"))
    x[TORSO.p_WB]                     # the first three entries
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Field:
    """One named block of a vector: `size` entries in `unit`; `noisy` marks observation entries with noise."""

    name: str
    size: int
    unit: str = "-"
    meaning: str = ""
    noisy: bool = False


class Layout:
    """Slices of a flat vector by field name (see the module docstring)."""

    def __init__(self, name: str, *fields: Field):
        self.name = name
        self.fields: tuple[Field, ...] = fields
        self._slices: dict[str, slice] = {}
        start = 0
        for f in fields:
            if f.name in self._slices:
                raise ValueError(f"layout {name}: field {f.name!r} appears twice")
            if f.size < 1:
                raise ValueError(f"layout {name}: field {f.name!r} has size {f.size}")
            self._slices[f.name] = slice(start, start + f.size)
            start += f.size
        self.size: int = start

    def __getattr__(self, name: str) -> slice:
        slices = self.__dict__.get("_slices", {})
        if name in slices:
            return slices[name]
        raise AttributeError(f"layout {self.__dict__.get('name')!r} has no field {name!r}; fields are {list(slices)}")

    def slice(self, name: str) -> slice:
        return getattr(self, name)

    def index(self, name: str) -> int:
        """The position of a one-entry field."""
        where = self.slice(name)
        if where.stop - where.start != 1:
            raise ValueError(f"layout {self.name}: field {name!r} has {where.stop - where.start} entries")
        return where.start

    def names(self) -> list[str]:
        return [f.name for f in self.fields]

    def noisy_mask(self) -> np.ndarray:
        """Boolean mask of the entries that carry observation noise."""
        mask = np.zeros(self.size, dtype=bool)
        for f in self.fields:
            if f.noisy:
                mask[self.slice(f.name)] = True
        return mask

    def noisy_columns(self) -> slice | np.ndarray:
        """The noisy entries as a slice when they are contiguous (cheaper indexing), else as indices."""
        columns = np.flatnonzero(self.noisy_mask())
        if len(columns) and np.all(np.diff(columns) == 1):
            return slice(int(columns[0]), int(columns[-1]) + 1)
        return columns

    def table(self) -> str:
        """Markdown table: index range, field, size, unit, noisy, meaning."""
        lines = ["| index | field | size | unit | noisy | meaning |", "|---|---|---|---|---|---|"]
        for f in self.fields:
            s = self.slice(f.name)
            where = f"{s.start}" if f.size == 1 else f"{s.start}-{s.stop - 1}"
            lines.append(f"| {where} | {f.name} | {f.size} | {f.unit} | {'yes' if f.noisy else 'no'} | {f.meaning} |")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, size={self.size}, fields={self.names()})"
