"""The studies shipped with the package: the thesis's optimizations as study files (``NAME.toml``).

``isocull run "$(python -c 'import isocull.studies as s; print(s.study_path("table-5.5"))')"`` runs one.
"""

from __future__ import annotations

from importlib import resources

__all__ = ["names", "study_path"]


def study_path(name: str) -> str:
    """Path of a study shipped with the package (``isocull/studies/NAME.toml``)."""
    return str(resources.files("isocull") / "studies" / f"{name}.toml")


def names() -> list[str]:
    """The shipped studies' names, sorted."""
    return sorted(p.name[:-5] for p in (resources.files("isocull") / "studies").iterdir() if p.name.endswith(".toml"))
