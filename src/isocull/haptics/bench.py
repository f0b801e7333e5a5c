"""The controller's cost per cycle (§8.4's 1 kHz budget): one compiled cycle against §8.6's stiff box.

:func:`step` is :func:`~isocull.haptics.control.measure`,
:func:`~isocull.haptics.environments.box.box_command` and
:func:`~isocull.haptics.control.actuate` in one compiled call; :func:`bench_step` times it from
Python and inside one compiled loop (``isocull bench``'s ``control_step`` row).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from isocull.errors import StudyError
from isocull.haptics.control import ControllerParams, init
from isocull.haptics.environments.box import box_cycle as step
from isocull.haptics.pen import HOME, PenDesign
from isocull.haptics.protocol import THESIS_BOX_GAINS

__all__ = ["bench_step", "step"]

_P_PERIOD = 0  # ControllerParams.to_array()[0]


@njit(cache=True, error_model="numpy")
def _step_loop(state, p, geo, qs, t0, lo, hi, gains):
    """``step`` over the rows of ``qs`` at t0 + k·period inside one compiled call (the bench's kernel time)."""
    tau = np.zeros(6)
    for k in range(qs.shape[0]):
        state, tau = step(state, p, geo, qs[k], t0 + (k + 1) * p[_P_PERIOD], lo, hi, gains)
    return state, tau


def bench_step(n: int = 20000, seed: int = 0) -> dict[str, float]:
    """Time :func:`step` per call (µs, after compilation) at the home pose with small joint noise.

    Thesis box gains; the box's floor 0.05 cm above the bottom tip so the contact path is exercised.
    ``us_per_step`` is a Python loop calling ``step`` (what a Python driver pays, mostly numba's
    argument boxing); ``us_per_step_compiled`` the same cycles looped inside one compiled call.

    Returns:
        {"us_per_step", "us_per_step_compiled", "n", "compile_s", "last_max_torque_ncm", "faults"}.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise StudyError("n", n, "must be a positive integer")
    params = ControllerParams()
    p = params.to_array()
    geo = PenDesign().geometry()
    q0 = PenDesign().joints(HOME)
    lo = np.array([HOME[0] - 8.0, HOME[1] - PenDesign().l8 + 0.05, HOME[2] - 8.0])
    hi = np.array([HOME[0] + 8.0, HOME[1] + 10.0, HOME[2] + 8.0])
    gains = np.array(THESIS_BOX_GAINS)
    qs = q0 + 1e-4 * np.random.default_rng(seed).standard_normal((n + 1, 6))
    state = init(params, geo, q0, 0.0)
    t0 = time.perf_counter()
    state, tau = step(state, p, geo, qs[0], params.period, lo, hi, gains)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for k in range(1, n + 1):
        state, tau = step(state, p, geo, qs[k], (k + 1) * params.period, lo, hi, gains)
    us = (time.perf_counter() - t0) / n * 1e6
    t_end = (n + 1) * params.period
    _step_loop(state, p, geo, qs[:1], t_end, lo, hi, gains)  # compile
    t0 = time.perf_counter()
    state, tau = _step_loop(state, p, geo, qs, t_end, lo, hi, gains)
    us_compiled = (time.perf_counter() - t0) / (n + 1) * 1e6
    return {"us_per_step": us, "us_per_step_compiled": us_compiled, "n": float(n), "compile_s": compile_s,
            "last_max_torque_ncm": float(np.max(np.abs(tau))), "faults": float(state.fault_count)}
