"""isocull: certified worst-case isotropy (GII) robot design optimization by culling.

Implements L. Stocco, *Robot Design Optimization with Haptic Interface Applications*
(PhD thesis, UBC, 1999): the Global Isotropy Index (§3), task/actuator normalization
(§4) and the culling algorithm (§5), with robot models from Appendix A.
"""

from __future__ import annotations

from isocull.search.culling import CullingSolver, Progress, cull, exhaustive, solve
from isocull.model.designspace import Axis, DesignSpace
from isocull.errors import IsocullError, StudyError
from isocull.result import LoopRow, Result, Status
from isocull.robots import get_robot, known_robots, register
from isocull.study.problem import Problem, Study, load_study, parse_study
from isocull.model.workspace import Workspace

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
