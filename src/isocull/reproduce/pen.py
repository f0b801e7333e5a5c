"""Chapter 7 reproductions (pen): filled in by the issue 10 work."""

from __future__ import annotations

from collections.abc import Callable

from isocull.reproduce.core import Reproduction

#: id → (title, function(quick=False) -> Reproduction)
REPRODUCTIONS: dict[str, tuple[str, Callable[..., Reproduction]]] = {}
#: ids that `reproduce all` leaves out
NOT_IN_ALL: tuple[str, ...] = ()
