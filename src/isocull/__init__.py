"""isocull: certified worst-case isotropy (GII) robot design optimization by culling.

Implements L. Stocco, *Robot Design Optimization with Haptic Interface Applications*
(PhD thesis, UBC, 1999): the Global Isotropy Index (§3), task/actuator normalization
(§4) and the culling algorithm (§5), with robot models from Appendix A.

The package root is the front door (:mod:`isocull.api`): ``cull``, ``exhaustive``, ``solve``,
``load_study`` and the types they take and return. Its names are imported on first use, so that
``import isocull.haptics`` (or any other layer) does not load the engine.
"""

from __future__ import annotations

import importlib

__all__ = [
    "Axis",
    "CullingSolver",
    "DesignSpace",
    "IsocullError",
    "LoopRow",
    "Problem",
    "Progress",
    "Result",
    "Status",
    "Study",
    "StudyError",
    "Workspace",
    "cull",
    "exhaustive",
    "get_robot",
    "known_robots",
    "load_study",
    "parse_study",
    "register",
    "solve",
]

__version__ = "0.1.0"

_WHERE = {
    "Axis": "isocull.model.designspace",
    "CullingSolver": "isocull.search.culling",
    "DesignSpace": "isocull.model.designspace",
    "IsocullError": "isocull.errors",
    "LoopRow": "isocull.result",
    "Problem": "isocull.study",
    "Progress": "isocull.search.culling",
    "Result": "isocull.result",
    "Status": "isocull.result",
    "Study": "isocull.study",
    "StudyError": "isocull.errors",
    "Workspace": "isocull.model.workspace",
    "cull": "isocull.api",
    "exhaustive": "isocull.api",
    "get_robot": "isocull.robots",
    "known_robots": "isocull.robots",
    "load_study": "isocull.study",
    "parse_study": "isocull.study",
    "register": "isocull.robots",
    "solve": "isocull.api",
}


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'isocull' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
