"""The three virtual environments of §8.5 for the haptic pen: pencil, scalpel and excavator.

Each is the "virtual environment" of Fig 8.8's equivalent-impedance block: every 1 kHz cycle it
takes the tips' positions and velocities (:class:`Sense`) and returns a (2, 16) command — per tip
the position error and contact mask for the PD+B law, its gains, and an extra force (layout in
:mod:`isocull.haptics.environments.base`). :func:`make_environment` builds one by name,
:func:`demo_script` gives its scripted hand path and :func:`dry_run` plays a path kinematically.

* :mod:`~isocull.haptics.environments.pencil` — §8.5.1: lead, eraser, marks, the reset button;
* :mod:`~isocull.haptics.environments.scalpel` — §8.5.2: a brain on the floor, tissue damping, cuts;
* :mod:`~isocull.haptics.environments.excavator` — §8.5.3: bucket, boom limits, digging [13], soil;
* :mod:`~isocull.haptics.environments.box` — §8.6: the stiff box of the hard-contact test
  (``make_environment("box")``), a compiled force law.
"""

from __future__ import annotations

from collections.abc import Callable

from isocull.haptics.control import pd_force
from isocull.haptics.environments import excavator, pencil, scalpel
from isocull.haptics.environments.base import BoundingBox, PointTrail, ResetButton, Script, dry_run
from isocull.haptics.environments.box import StiffBox
from isocull.haptics.environments.excavator import Excavator, ExcavatorEnvironment
from isocull.haptics.environments.pencil import PencilEnvironment
from isocull.haptics.environments.scalpel import Brain, ScalpelEnvironment
from isocull.haptics.protocol import STIFF_BOX, Environment, Gains, Sense, empty_command

__all__ = [
    "BoundingBox", "Brain", "ENVIRONMENTS", "Environment", "Excavator", "ExcavatorEnvironment", "Gains",
    "PencilEnvironment", "PointTrail", "ResetButton", "STIFF_BOX", "ScalpelEnvironment", "Script", "Sense",
    "StiffBox", "demo_script", "dry_run", "empty_command", "make_environment", "pd_force",
]

#: name → environment class
ENVIRONMENTS: dict[str, type] = {"box": StiffBox, "excavator": ExcavatorEnvironment, "pencil": PencilEnvironment,
                                  "scalpel": ScalpelEnvironment}

_DEMOS: dict[str, Callable[[], Script]] = {"excavator": excavator.demo, "pencil": pencil.demo,
                                           "scalpel": scalpel.demo}


def _check(name: str, known: dict[str, object] = ENVIRONMENTS) -> None:
    if name not in known:
        raise ValueError(f"unknown environment {name!r}; known: {', '.join(sorted(known))}")


def make_environment(name: str) -> Environment:
    """A fresh environment with its default geometry: "pencil", "scalpel", "excavator" or "box"."""
    _check(name)
    return ENVIRONMENTS[name]()


def demo_script(env_name: str) -> Script:
    """The scripted hand path t → (centre, axis) demonstrating ``env_name`` (its ``duration`` in s):

    * pencil: write a stroke, erase part of it, press the reset button;
    * scalpel: cut through the brain, lift out, press the reset button;
    * excavator: dig a trench, lift the load, swing, dump it.
    """
    _check(env_name, _DEMOS)
    return _DEMOS[env_name]()
