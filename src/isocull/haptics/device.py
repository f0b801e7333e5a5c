"""Kept for :mod:`isocull.bench.suite`: the simulated pen now lives in :mod:`isocull.haptics.sim`."""

from __future__ import annotations

from isocull.haptics.sim.weight import realtime_factor

__all__ = ["realtime_factor"]
