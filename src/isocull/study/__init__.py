"""Study files and the problems built from them (the layer above the robots).

* :mod:`isocull.study.schema`: the TOML schema (pydantic): :class:`Study`, :func:`load_study`, :func:`parse_study`;
* :mod:`isocull.study.problem`: :class:`Problem`, everything a search needs (robot kernel, design space,
  workspace, normalization), from its builders.
"""

from isocull.study.problem import Problem
from isocull.study.schema import Study, StudyValidationError, load_study, parse_study

__all__ = ["Problem", "Study", "StudyValidationError", "load_study", "parse_study"]
