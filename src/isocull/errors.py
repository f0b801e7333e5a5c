"""Exception hierarchy: one root, leaves that carry the offending field and value."""

from __future__ import annotations

from typing import Any

__all__ = [
    "CheckpointError",
    "ExpressionError",
    "IsocullError",
    "RobotNotFound",
    "ShapeError",
    "StudyError",
]


class IsocullError(Exception):
    """Root of every error raised by isocull."""


class StudyError(IsocullError, ValueError):
    """Invalid user input; ``field`` is a dotted path into the study, ``value`` the bad value."""

    def __init__(self, field: str, value: Any, reason: str):
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field} = {value!r}: {reason}")


class ShapeError(StudyError):
    """An array or matrix of the wrong shape."""

    def __init__(self, field: str, shape: Any, expected: str):
        super().__init__(field, tuple(shape) if shape is not None else shape, f"expected {expected}")


class ExpressionError(StudyError):
    """A derived-parameter or constraint expression that is not allowed or names an unknown symbol."""


class RobotNotFound(StudyError):
    """Unknown robot name; the message lists the registered ones."""

    def __init__(self, name: str, known: list[str]):
        super().__init__("robot", name, "unknown robot; known robots: " + ", ".join(sorted(known)))


class CheckpointError(IsocullError):
    """A checkpoint file that cannot be read or belongs to another study."""
