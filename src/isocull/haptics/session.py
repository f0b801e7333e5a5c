"""Kept for :mod:`isocull.bench.suite`: the closed loop now lives in :mod:`isocull.haptics.loop`."""

from __future__ import annotations

from isocull.haptics.loop import Simulation

__all__ = ["Simulation"]
