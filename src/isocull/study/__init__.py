"""Study files and the problems built from them (the layer above the robots).

* :mod:`isocull.study.problem`: the TOML schema (pydantic) and :class:`Problem`, everything a search
  needs: robot kernel, design space, workspace, normalization.
"""

from isocull.study.problem import Problem, Study, StudyValidationError, load_study, parse_study

__all__ = ["Problem", "Study", "StudyValidationError", "load_study", "parse_study"]
