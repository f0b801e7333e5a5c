"""The one record type of the haptic loop (§8.4–§8.6): named per-tick samples, as arrays.

:class:`Trace` is what :func:`isocull.haptics.loop.run` (the closed loop: device, controller,
environment, hand) and :func:`isocull.haptics.environments.dry_run` (a kinematic playback) return:
a read-only mapping from a column name to an array whose first axis is the tick (``trace["t"]``
or ``trace.t``). :class:`Recorder` collects the rows while a loop runs.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Recorder", "Trace"]


class Trace(Mapping):
    """Per-tick samples, column name → array (n, …); immutable (a new mapping, its arrays as given).

    Columns are also attributes (``trace.t``); :meth:`arrays` is a plain dict of them.
    """

    __slots__ = ("_columns",)

    def __init__(self, columns: Mapping[str, Any]) -> None:
        object.__setattr__(self, "_columns", {k: np.asarray(v) for k, v in columns.items()})

    def __getitem__(self, key: str) -> NDArray[Any]:
        return self._columns[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    def __getattr__(self, name: str) -> NDArray[Any]:
        try:
            return self._columns[name]
        except KeyError:
            raise AttributeError(f"this trace has no column {name!r} (it has {', '.join(self._columns)})") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("a Trace is read-only")

    def __repr__(self) -> str:
        return "Trace(" + ", ".join(f"{k}{tuple(v.shape)}" for k, v in self._columns.items()) + ")"

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The columns as a plain dict (the same arrays)."""
        return dict(self._columns)


class Recorder:
    """Collects rows of named values (each copied as float64) into a :class:`Trace`."""

    def __init__(self) -> None:
        self.data: dict[str, list[NDArray[np.float64]]] = {}

    def add(self, **values: Any) -> None:
        """Append one tick's values (a column is created on first use)."""
        data = self.data
        for k, v in values.items():
            col = data.get(k)
            if col is None:
                col = data[k] = []
            col.append(np.array(v, dtype=np.float64, copy=True))

    def trace(self) -> Trace:
        """The rows so far as a :class:`Trace`."""
        return Trace({k: np.array(v) for k, v in self.data.items() if v})
