"""Capabilities of the human hand (thesis §6.3, Table 6.1, Fig 6.9; Table 2.1) as task scalings.

Chapter 7 scales the task space of its haptic-pen studies by what a hand in a pencil grip can
do, so that the GII measures isotropy *relative to the hand*:

* static force (Table 6.1, 20 subjects, pencil grip, mean of the static and dynamic
  high-exertion trials, normalized by the force along i): forces F_i : F_j : F_k =
  1.0 : 1.0 : 1.5 and torques τ_i : τ_j : τ_k = 3.6 : 0.5 : 3.9 cm (torque / F_i). The pen axis is
  j, so τ_j is the roll torque. (7.3) is S_T = Diag(1, 1, 1.5, 3.6, 0.5, 3.9), in the
  end-effector frame ("these forces are relative to the subject's hand");
* velocity (Fig 6.9, 10 subjects, sinusoidal motions (6.7)–(6.9)): 500 cm/s inside a 16 cm
  workspace and 30 rad/s inside ±45°, applied equally to all directions (7.6), (7.7), so
  (7.5) gives S_T = Diag(1, 1, 1, 0.06, 0.06) (7.8) for the 5-DOF pen;
* workspace (§7.2, "from Table 2.1"): 16 cm along i × 10 cm along j, k × ±45°.

A study names a preset instead of the numbers: ``[scaling] task = "hand-force"``. The 5-DOF pen
(passive roll about its j axis) drops the roll component: ``"hand-force-pen"`` and
``"hand-velocity-pen"``. Every preset is computed here from the measured values above.
"""

from __future__ import annotations

from isocull.errors import StudyError

__all__ = ["FORCE_RELATIVE", "OMEGA_MAX", "PRESETS", "TORQUE_RELATIVE_CM", "V_MAX", "WORKSPACE", "task_preset"]

#: Table 6.1: forces along (i, j, k) relative to the force along i
FORCE_RELATIVE = (1.0, 1.0, 1.5)
#: Table 6.1: torques about (i, j, k) relative to the force along i, in cm
TORQUE_RELATIVE_CM = (3.6, 0.5, 3.9)
#: Fig 6.9 (7.6): the hand's maximum linear speed inside a 16 cm workspace, cm/s, every direction
V_MAX = 500.0
#: Fig 6.9 (7.7): the hand's maximum angular speed inside ±45°, rad/s, every axis
OMEGA_MAX = 30.0
#: §7.2 from Table 2.1: (i extent cm, j and k extent cm, rotation ± deg)
WORKSPACE = (16.0, 10.0, 45.0)

_ROLL = 4  # index of τ_j / ω_j in (v_i, v_j, v_k, ω_i, ω_j, ω_k): the pen axis is j


def _velocity() -> list[float]:
    """(7.5) with (7.6), (7.7): (1, v_j/v_i, v_k/v_i, ω_i/v_i, ω_j/v_i, ω_k/v_i)."""
    return [V_MAX / V_MAX] * 3 + [OMEGA_MAX / V_MAX] * 3


def _without_roll(v: list[float]) -> list[float]:
    return [x for i, x in enumerate(v) if i != _ROLL]


PRESETS: dict[str, tuple[str, list[float]]] = {
    "hand-force": ("(7.3): Table 6.1's forces and torques, 6-DOF", [*FORCE_RELATIVE, *TORQUE_RELATIVE_CM]),
    "hand-force-pen": ("(7.3) without the roll torque τ_j: the 5-DOF pen", _without_roll([*FORCE_RELATIVE, *TORQUE_RELATIVE_CM])),
    "hand-velocity": ("(7.5)–(7.7): Fig 6.9's speeds, 6-DOF", _velocity()),
    "hand-velocity-pen": ("(7.8): Fig 6.9's speeds without roll, the 5-DOF pen", _without_roll(_velocity())),
}


def task_preset(name: str, field: str = "scaling.task") -> list[float]:
    """The S'_T diagonal of a named preset; an unknown name is a :class:`StudyError` listing the known ones."""
    if name not in PRESETS:
        raise StudyError(field, name, "unknown task preset; known: " + ", ".join(f"{k} ({v[0]})" for k, v in PRESETS.items()))
    return list(PRESETS[name][1])
