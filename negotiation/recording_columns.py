"""A column buffer: rows gathered per entity, sent to Rerun as columns (``send_columns``).

One ``send_columns`` per entity for a whole batch of steps costs about as much as a single
``rr.log`` (README, Benchmarks). Each row is one time on the
timeline and a batch of instances (the instance count may change from row to row: plans
come and go, pedestrians are several).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import rerun as rr


@dataclass(slots=True)
class _Column:
    archetype: Any  # an archetype class with a ``columns`` constructor, e.g. ``rr.Scalars``
    times: list[float] = field(default_factory=list)
    counts: list[int] = field(default_factory=list)
    fields: dict[str, list[Any]] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class _Style:
    archetype: Any
    count: int  # instances per row
    fields: dict[str, Any]  # ``count`` instances of each field (an array, or strings)


def _joined(rows: list[Any]) -> Any:
    """Concatenate the rows' instances: arrays along their first axis, else as one list."""
    if isinstance(rows[0], np.ndarray):
        return np.concatenate(rows)
    return list(itertools.chain.from_iterable(rows))


def _as_array(name: str, values: list[Any]) -> Any:
    """Numbers as one numpy array (converted once, not on every flush); strings as given.

    Colours become ``uint8`` rows (r, g, b, a), the layout Rerun reads as channels.
    """
    if values and isinstance(values[0], str):
        return values
    return np.asarray(values, dtype=np.uint8 if name == "colors" else None)


def _repeated(value: Any, rows: int) -> Any:
    """``value``'s instances once per row."""
    if isinstance(value, np.ndarray):
        return np.tile(value, (rows,) + (1,) * (value.ndim - 1))
    return value * rows


class ColumnBuffer:
    """Rows per entity path, flushed as one ``send_columns`` call per entity."""

    def __init__(self, stream: rr.RecordingStream, timeline: str) -> None:
        self.stream = stream
        self.timeline = timeline
        self._columns: dict[str, _Column] = {}
        self._styles: dict[str, list[_Style]] = {}
        self.rows = 0  # rows buffered since the last flush, over all entities

    def style(self, path: str, archetype: Any, count: int, **fields: Any) -> None:
        """Components that stay the same on every row of ``path`` (names, colours, sizes).

        They are sent in the same call as the rows, repeated per row, rather than logged as
        static data in calls of their own. ``count`` instances per row; each field's value
        is a list of ``count`` items.
        """
        arrays = {name: _as_array(name, value) for name, value in fields.items()}
        self._styles.setdefault(path, []).append(_Style(archetype, count, arrays))

    def clear_styles(self) -> None:
        """Forget every style (a new episode sets its own)."""
        self._styles.clear()

    def add(self, path: str, archetype: Any, time: float, count: int, **fields: Any) -> None:
        """Buffer one row at ``time`` [s]: ``count`` instances of each of ``fields``.

        Every row of an entity must give the same fields; each field's value holds ``count``
        instances (an array with ``count`` rows, or a list of ``count`` items).
        """
        column = self._columns.get(path)
        if column is None:
            column = self._columns[path] = _Column(archetype, fields={name: [] for name in fields})
        column.times.append(time)
        column.counts.append(count)
        for name, value in fields.items():
            column.fields[name].append(value)
        self.rows += 1

    def flush(self) -> None:
        """Send every buffered row, one call per entity, and empty the buffer."""
        for path, column in self._columns.items():
            if not column.times:
                continue
            data = {name: _joined(values) for name, values in column.fields.items()}
            columns = list(column.archetype.columns(**data).partition(column.counts))
            n_rows = len(column.times)
            for style in self._styles.get(path, ()):
                repeated = {name: _repeated(value, n_rows) for name, value in style.fields.items()}
                columns += style.archetype.columns(**repeated).partition([style.count] * n_rows)
            self.stream.send_columns(
                path, indexes=[rr.TimeColumn(self.timeline, duration=np.asarray(column.times))],
                columns=columns,
            )
            column.times.clear()
            column.counts.clear()
            for values in column.fields.values():
                values.clear()
        self.rows = 0
