"""Figures of the chapter 7 reproductions (pen); matplotlib is imported here only."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

#: reproduction id → function(rep, out_dir: Path) -> list[Path]
FIGURES: dict[str, Callable[..., list[Path]]] = {}
