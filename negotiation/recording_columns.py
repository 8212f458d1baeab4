"""A column buffer: rows gathered per entity, sent to Rerun as columns (``send_columns``).

Each row is one time on the timeline and a batch of instances (the instance count may
change from row to row: plans come and go, pedestrians are several). At a flush every
entity's rows go out in one ``send_columns`` call, each field as one Arrow array built
straight from numpy and handed to Rerun's native ``send_arrow_chunk`` (what
``send_columns`` ends in): Rerun's own conversion is asked once per process and field, for
the component's descriptor and Arrow type (``component_type``), and its per-call Python
work is not repeated for every batch. Styles (names, colours, sizes) are converted once
per process and value, and so is a style's column for a given number of rows; static data
is converted by its caller once (``static_components``).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cache, lru_cache
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun_bindings as bindings

COLOUR_COMPONENT = "rerun.components.Color"
"""Colours travel as one ``uint32`` per instance, ``0xRRGGBBAA``."""


@dataclass(frozen=True, slots=True)
class ComponentType:
    """What Rerun expects for one field of an archetype: its descriptor and Arrow type."""

    descriptor: rr.ComponentDescriptor
    instance_type: pa.DataType  # the type of one instance (the column is a list of them)

    @property
    def is_colour(self) -> bool:
        """Whether the field is a colour (packed into ``uint32`` here)."""
        return self.descriptor.component_type == COLOUR_COMPONENT


_TYPES: dict[tuple[Any, str], ComponentType] = {}


def component_type(archetype: Any, name: str, sample: Any) -> ComponentType:
    """Descriptor and Arrow type of field ``name`` of ``archetype`` (asked of Rerun once).

    ``sample`` is one row's value of the field, converted by Rerun the first time only.
    """
    key = (archetype, name)
    known = _TYPES.get(key)
    if known is None:
        count = len(sample)
        (column,) = archetype.columns(**{name: sample}).partition([count])
        known = _TYPES[key] = ComponentType(
            column.component_descriptor(), column.as_arrow_array().type.value_type)
    return known


def _offsets(counts: Iterable[int]) -> np.ndarray:
    lengths = np.fromiter(counts, dtype=np.int32)
    offsets = np.zeros(lengths.size + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    return offsets


def instances(values: list[Any], kind: pa.DataType, colour: bool = False) -> pa.Array:
    """``values`` (every instance, in order) as an Arrow array of ``kind``.

    Numbers come as one array with an instance per row (or as a list of numbers); a list
    type (a line strip) as a list of point arrays; colours as ``(r, g, b, a)`` rows of
    0-255 packed into ``uint32``.
    """
    if pa.types.is_string(kind):
        return pa.array(values, kind)
    if pa.types.is_list(kind):
        points = (np.concatenate(values) if values
                  else np.zeros((0, kind.value_type.list_size)))
        inner = instances([points], kind.value_type)
        return pa.ListArray.from_arrays(pa.array(_offsets(len(v) for v in values)), inner,
                                        type=kind)
    if not values:
        flat = np.zeros(0)
    elif isinstance(values[0], np.ndarray):
        flat = np.concatenate(values, axis=None)
    else:
        flat = np.asarray(values).reshape(-1)
    if colour:
        rgba = flat.astype(np.uint32).reshape(-1, 4)
        packed = (rgba[:, 0] << 24) | (rgba[:, 1] << 16) | (rgba[:, 2] << 8) | rgba[:, 3]
        return pa.array(packed, kind)
    if pa.types.is_fixed_size_list(kind):
        scalar = kind.value_type
        return pa.FixedSizeListArray.from_arrays(
            pa.array(flat.astype(scalar.to_pandas_dtype()), scalar), type=kind)
    return pa.array(flat.astype(kind.to_pandas_dtype()), kind)


def _frozen(values: Iterable[Any]) -> tuple[Any, ...]:
    """A style's values as a key: lists (sizes, colours) become tuples."""
    return tuple(tuple(v) if isinstance(v, list | tuple | np.ndarray) else v for v in values)


@cache
def _style_field(
    archetype: Any, name: str, values: tuple[Any, ...]
) -> tuple[ComponentType, pa.Array]:
    """A style field's type and instances, converted once per process and value."""
    kind = component_type(archetype, name, list(values))
    return kind, instances(list(values), kind.instance_type, kind.is_colour)


StaticComponents = dict[rr.ComponentDescriptor, pa.Array]
"""One row of static data: each component's instances as a one-row Arrow list."""


def static_components(*archetypes: Any) -> StaticComponents:
    """The components of ``archetypes`` as one static row (Rerun converts them).

    Build them once for data that does not change (``ColumnBuffer.log_static`` sends them).
    """
    components: StaticComponents = {}
    for archetype in archetypes:
        for batch in archetype.as_component_batches():
            array = batch.as_arrow_array()
            components[batch.component_descriptor()] = pa.ListArray.from_arrays(
                pa.array(np.array([0, len(array)], dtype=np.int32)), array)
    return components


@lru_cache(maxsize=1024)
def _repeated_style(
    archetype: Any, name: str, values: tuple[Any, ...], n_rows: int
) -> tuple[rr.ComponentDescriptor, pa.Array]:
    """A style field repeated on ``n_rows`` rows, as its column (built once per value and size)."""
    kind, array = _style_field(archetype, name, values)
    offsets = pa.array(np.arange(n_rows + 1, dtype=np.int32) * len(values))
    return kind.descriptor, pa.ListArray.from_arrays(offsets, pa.concat_arrays([array] * n_rows))


@dataclass(slots=True)
class _Column:
    archetype: Any  # an archetype class with a ``columns`` constructor, e.g. ``rr.Scalars``
    times: list[float] = field(default_factory=list)
    counts: list[int] = field(default_factory=list)
    fields: dict[str, list[Any]] = field(default_factory=dict)
    types: dict[str, ComponentType] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class _Style:
    archetype: Any
    fields: tuple[tuple[str, tuple[Any, ...]], ...]  # (name, instances) of each field


class ColumnBuffer:
    """Rows per entity path, flushed as one ``send_columns`` call per entity."""

    def __init__(self, timeline: str) -> None:
        self.timeline = timeline
        self._columns: dict[str, _Column] = {}
        self._styles: dict[str, list[_Style]] = {}
        self._static: dict[str, dict[rr.ComponentDescriptor, pa.Array]] = {}
        self.rows = 0  # rows buffered since the last flush, over all entities

    def style(self, path: str, archetype: Any, count: int, **fields: Any) -> None:
        """Components that stay the same on every row of ``path`` (names, colours, sizes).

        They are sent in the same call as the rows, repeated per row, rather than logged as
        static data in calls of their own. ``count`` instances per row; each field's value
        is a list of ``count`` items.
        """
        frozen = tuple((name, _frozen(value)) for name, value in fields.items())
        for name, values in frozen:
            if len(values) != count:
                raise ValueError(
                    f"style {name!r} of {path!r} needs {count} instances, got {len(values)}")
        self._styles.setdefault(path, []).append(_Style(archetype, frozen))

    def log_static(self, path: str, components: StaticComponents) -> None:
        """Static data of ``path`` (no time: valid at every time), sent with the next flush.

        ``components`` (``static_components``) go in the same kind of call as the rows: a
        ``log`` call of its own, queued ahead of the columns, can make the first of them wait.
        """
        self._static.setdefault(path, {}).update(components)

    def clear_styles(self) -> None:
        """Forget every style (a new episode sets its own)."""
        self._styles.clear()

    def add(self, path: str, archetype: Any, time: float, count: int, **fields: Any) -> None:
        """Buffer one row at ``time`` [s]: ``count`` instances of each of ``fields``.

        Every row of an entity must give the same fields; each field's value holds ``count``
        instances (an array with ``count`` rows, or a list of ``count`` items).
        """
        column = self._columns.get(path) or self._new_column(path, archetype, fields)
        column.times.append(time)
        column.counts.append(count)
        for name, value in fields.items():
            column.fields[name].append(value)
        self.rows += 1

    def add_rows(
        self, path: str, archetype: Any, times: list[float], counts: list[int],
        **fields: list[Any],
    ) -> None:
        """Buffer several rows of ``path`` at once (as :meth:`add` row by row).

        Row ``i`` at ``times[i]`` [s] holds ``counts[i]`` instances of each field,
        ``fields[name][i]``.
        """
        column = self._columns.get(path) or self._new_column(path, archetype, fields)
        column.times.extend(times)
        column.counts.extend(counts)
        for name, values in fields.items():
            column.fields[name].extend(values)
        self.rows += len(times)

    def add_block(
        self, path: str, archetype: Any, times: list[float], counts: list[int], **fields: Any,
    ) -> None:
        """Buffer several rows of ``path`` whose instances come as one value per field.

        Row ``i`` at ``times[i]`` [s] holds ``counts[i]`` instances; each field's value holds
        every row's instances in order (``sum(counts)``: an array with a row per instance,
        or a list), as :meth:`add` of each row would.
        """
        # a field's values are joined in order at the flush: one value may hold many rows
        self.add_rows(path, archetype, times, counts,
                      **{name: [value] for name, value in fields.items()})

    def _new_column(self, path: str, archetype: Any, names: Iterable[str]) -> _Column:
        column = self._columns[path] = _Column(archetype, fields={name: [] for name in names})
        return column

    @property
    def empty(self) -> bool:
        """Whether nothing is buffered (no row, no static data)."""
        return self.rows == 0 and not self._static

    def flush(self, stream: rr.RecordingStream) -> None:
        """Send every buffered row to ``stream``, one call per entity, and empty the buffer."""
        recording = stream.to_native()
        for path, components in self._static.items():
            bindings.send_arrow_chunk(path, timelines={}, components=components,
                                      recording=recording)
        self._static.clear()
        # entities logged at the same steps share their time and offset arrays
        timelines: dict[tuple[float, ...], pa.Array] = {}
        offsets: dict[tuple[int, ...], pa.Array] = {}
        for path, column in self._columns.items():
            if not column.times:
                continue
            times = tuple(column.times)
            timeline = timelines.get(times)
            if timeline is None:
                nanos = (np.asarray(times) * 1e9).astype("timedelta64[ns]")
                timeline = timelines[times] = pa.array(nanos, pa.duration("ns"))
            counts = tuple(column.counts)
            row_offsets = offsets.get(counts)
            if row_offsets is None:
                row_offsets = offsets[counts] = pa.array(_offsets(counts))
            bindings.send_arrow_chunk(
                path, timelines={self.timeline: timeline},
                components=self._components(path, column, row_offsets), recording=recording,
            )
            column.times.clear()
            column.counts.clear()
            for values in column.fields.values():
                values.clear()
        self.rows = 0

    def _components(
        self, path: str, column: _Column, offsets: pa.Array
    ) -> dict[rr.ComponentDescriptor, pa.Array]:
        """Every field's column: a list of the row's instances per row (styles repeated).

        ``offsets`` are the rows' offsets into the instances (from ``column.counts``).
        """
        components = {}
        for name, rows in column.fields.items():
            kind = column.types.get(name)
            if kind is None:
                kind = column.types[name] = component_type(column.archetype, name, rows[0])
            # arrays (an instance per row of each) join as they are; lists item by item
            arrays = all(isinstance(row, np.ndarray) for row in rows)
            values = rows if arrays else list(itertools.chain.from_iterable(
                [row] if isinstance(row, np.ndarray) else row for row in rows))
            components[kind.descriptor] = pa.ListArray.from_arrays(
                offsets, instances(values, kind.instance_type, kind.is_colour))
        n_rows = len(column.times)
        for style in self._styles.get(path, ()):
            for name, instances_of_row in style.fields:
                descriptor, repeated = _repeated_style(
                    style.archetype, name, instances_of_row, n_rows)
                components[descriptor] = repeated
        return components
