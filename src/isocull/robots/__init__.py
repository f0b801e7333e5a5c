"""Robot models (Appendix A) and the explicit registry.

To add a mechanism, write one module with a frozen dataclass like
:class:`~isocull.robots.planar_elbow.PlanarElbow` (class metadata + Numba matrix
kernels) and pass the class to :func:`register`.
"""

from __future__ import annotations

from isocull.errors import RobotNotFound
from isocull.robots.base import MatrixSpec, Robot, RobotBase
from isocull.robots.five_bar import FiveBar
from isocull.robots.five_bar_3dof import FiveBar3
from isocull.robots.planar_elbow import PlanarElbow, margin_forearm
from isocull.robots.planar_parallel import PlanarParallel
from isocull.robots.planar_rpr import PlanarRPR
from isocull.robots.planar_rr import PlanarRR
from isocull.robots.planar_rrr import PlanarRRR
from isocull.robots.stewart import Stewart

__all__ = [
    "FiveBar",
    "FiveBar3",
    "MatrixSpec",
    "PlanarElbow",
    "PlanarParallel",
    "PlanarRPR",
    "PlanarRR",
    "PlanarRRR",
    "Robot",
    "RobotBase",
    "Stewart",
    "get_robot",
    "known_robots",
    "margin_forearm",
    "register",
]

_REGISTRY: dict[str, type] = {}


def register(cls: type) -> type:
    """Add a robot class to the registry (usable as a decorator); returns it."""
    for attr in ("name", "parameters", "defaults", "pose", "matrices"):
        if not hasattr(cls, attr):
            raise TypeError(f"robot class {cls.__name__} lacks the class attribute {attr!r}")
    from isocull.kernels import stamp_kernel

    for spec in cls.matrices.values():
        if not spec.kernel.overloads:  # not compiled yet: cache it stamped with the sources it depends on
            stamp_kernel(spec.kernel)
    _REGISTRY[cls.name] = cls
    return cls


def get_robot(name: str) -> type:
    """The registered robot class called ``name``; the error lists the known names."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise RobotNotFound(name, list(_REGISTRY)) from None


def known_robots() -> list[str]:
    return sorted(_REGISTRY)


register(PlanarElbow)
register(PlanarRR)
register(PlanarRRR)
register(PlanarRPR)
register(PlanarParallel)
register(FiveBar)
register(FiveBar3)
register(Stewart)
