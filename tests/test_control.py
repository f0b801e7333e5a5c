"""The §8.4 controller (isocull.haptics.control): PD+B contact, braking pulse, velocity filter,
slow-loop Jacobians, gravity compensation, safety rules and purity."""

from __future__ import annotations

import numpy as np
import pytest

from isocull.errors import StudyError
from isocull.haptics import bench as B
from isocull.haptics import control as C
from isocull.haptics import protocol as P
from isocull.haptics.environments.box import box_command
from isocull.haptics.pen import HOME, PenDesign, joints_from_tips, tip_jacobian, tips_from_joints

DESIGN = PenDesign()
GEO = DESIGN.geometry()
GAINS = np.array(P.THESIS_BOX_GAINS)
KP_H, KP_V, KD_H, KD_V, KB_H, KB_V = P.THESIS_BOX_GAINS
DT = 1e-3


def q_at(centre, axis=(0.0, 1.0, 0.0)):
    return DESIGN.joints(centre, axis)


def tips(q):
    t1, t2 = np.empty(3), np.empty(3)
    assert tips_from_joints(GEO, np.asarray(q, dtype=float), t1, t2)
    return t1, t2


def jac(which, q):
    J = np.empty((3, 3))
    assert tip_jacobian(GEO, which, np.asarray(q, dtype=float), J)
    return J


def big_box():
    """A box holding the pen well inside at and around HOME."""
    return np.array([-10.0, -12.0, 10.0]), np.array([10.0, 12.0, 30.0])


def params(**kw):
    return C.ControllerParams(**kw).to_array()


def snapshot(state):
    return [np.array(x, copy=True) for x in state]


def same(state, snap):
    return all(np.array_equal(np.asarray(a), b, equal_nan=True) for a, b in zip(state, snap))


def cmd_with(tip=0, axis=1, xe=0.0, mask=1.0, brake=1.0, fext=None):
    cmd = P.empty_command()
    cmd[:, P.CMD_KP_H:P.CMD_KP_H + 6] = GAINS
    cmd[tip, P.CMD_XE + axis] = xe
    cmd[tip, P.CMD_MASK + axis] = mask
    cmd[:, P.CMD_BRAKE] = brake
    if fext is not None:
        cmd[:, P.CMD_FEXT:P.CMD_FEXT + 3] = fext
    return cmd


# -- contact law ------------------------------------------------------------------------------

def test_free_space_gives_zero_torque():
    """Inside the box with zero gravity coefficients the commanded torque is exactly zero."""
    p = params()
    q = q_at(HOME)
    lo, hi = big_box()
    st = C.init(C.ControllerParams(), GEO, q, 0.0)
    for k in range(1, 12):
        st, tau = B.step(st, p, GEO, q, k * DT, lo, hi, GAINS)
        assert np.all(tau == 0.0)
    assert st.fault == C.FAULT_OK and np.all(st.contact == 0.0)


def test_floor_penetration_at_rest_gives_kp_force_through_j1_transpose():
    """A bottom tip 0.5 cm below the floor, at rest: f1 = (0, Kp_v·0.5, 0) and τ = (J1ᵀ f1, 0), with J1
    both from tip_jacobian and from a finite difference of the direct kinematics."""
    p = params()
    q = q_at(HOME)
    t1, _ = tips(q)
    lo, hi = big_box()
    lo[1] = t1[1] + 0.5
    st = C.init(C.ControllerParams(), GEO, q, 0.0)
    st, tau = B.step(st, p, GEO, q, DT, lo, hi, GAINS)
    f = np.array([0.0, KP_V * 0.5, 0.0])
    np.testing.assert_allclose(st.f_prev[0], f, atol=1e-12)
    np.testing.assert_allclose(st.f_prev[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(tau[:3], jac(0, q).T @ f, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tau[3:], 0.0, atol=1e-12)
    # the Jacobian itself against a central difference of the DK
    Jfd = np.empty((3, 3))
    for j in range(3):
        dq = np.zeros(6)
        dq[j] = 1e-6
        Jfd[:, j] = (tips(q + dq)[0] - tips(q - dq)[0]) / 2e-6
    np.testing.assert_allclose(tau[:3], Jfd.T @ f, rtol=1e-6, atol=1e-6)


def test_box_command_corner_penetration():
    """box_command: a tip outside on several axes gets x_e = clamp(x) − x and mask 1 there (the §8.6
    corner), the gains on both rows, braking on; the controller then pushes back into the box."""
    lo, hi = np.array([-1.0, -2.0, 3.0]), np.array([1.0, 2.0, 5.0])
    cmd = np.full((2, 16), np.nan)
    box_command(lo, hi, GAINS, np.array([-1.2, -2.3, 2.9]), np.array([0.0, 1.0, 4.0]), cmd)
    np.testing.assert_allclose(cmd[0, 0:3], [0.2, 0.3, 0.1], atol=1e-12)
    np.testing.assert_array_equal(cmd[0, 3:6], [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(cmd[1, 0:6], 0.0)
    np.testing.assert_array_equal(cmd[:, 6:12], [GAINS, GAINS])
    np.testing.assert_array_equal(cmd[:, 12:15], 0.0)
    np.testing.assert_array_equal(cmd[:, 15], 1.0)
    st = C.init(None, GEO, q_at(HOME), 0.0)
    st, _ = C.actuate(st, params(), cmd)
    np.testing.assert_allclose(st.f_prev[0], [KP_H * 0.2, KP_V * 0.3, KP_H * 0.1], atol=1e-12)


# -- braking pulse ----------------------------------------------------------------------------

def moving(v):
    """A state at HOME whose bottom tip moves with velocity v (cm/s)."""
    st = C.init(None, GEO, q_at(HOME), 0.0)
    vel = np.zeros((2, 3))
    vel[0] = v
    return st._replace(vel=vel)


@pytest.mark.parametrize("axis, kp, kd, kb", [(1, KP_V, KD_V, KB_V), (0, KP_H, KD_H, KB_H), (2, KP_H, KD_H, KB_H)])
def test_braking_pulse_fires_once_on_onset_moving_in(axis, kp, kd, kb):
    """Moving into a wall (v·x_e < 0) on the contact-onset cycle adds −Kb·v (magnitude Kb·|v|); on the
    next cycle of the same contact it is absent."""
    p = params(force_rate_limit=np.inf)
    v = np.zeros(3)
    v[axis] = -4.0
    st = moving(v)
    cmd = cmd_with(axis=axis, xe=0.01)
    st1, _ = C.actuate(st, p, cmd)
    pd = kp * 0.01 - kd * (-4.0)
    assert st1.f_prev[0, axis] == pytest.approx(pd + kb * 4.0, abs=1e-12)
    st2, _ = C.actuate(st1, p, cmd)
    assert st2.f_prev[0, axis] == pytest.approx(pd, abs=1e-12)


def test_braking_absent_when_moving_out_or_disabled():
    """No braking pulse at onset when the tip moves out of the surface, nor ever with braking disabled."""
    p = params(force_rate_limit=np.inf)
    st, _ = C.actuate(moving([0.0, 4.0, 0.0]), p, cmd_with(xe=0.01))
    assert st.f_prev[0, 1] == pytest.approx(KP_V * 0.01 - KD_V * 4.0, abs=1e-12)
    st = moving([0.0, -4.0, 0.0])
    for _ in range(3):
        st, _ = C.actuate(st, p, cmd_with(xe=0.01, brake=0.0))
        assert st.f_prev[0, 1] == pytest.approx(KP_V * 0.01 + KD_V * 4.0, abs=1e-12)


def test_braking_pulse_end_to_end_while_descending_onto_the_floor():
    """The pen descending at 5 cm/s onto the box floor: one cycle's spike ≈ Kb_v·5 N at contact onset,
    gone the next cycle (PD only)."""
    p = params()
    centre = np.array(HOME)
    floor = tips(q_at(centre))[0][1] - 0.5023
    lo, hi = big_box()
    lo[1] = floor
    st = C.init(None, GEO, q_at(centre), 0.0)
    fy = []
    for k in range(1, 160):
        c = centre - np.array([0.0, 5.0 * k * DT, 0.0])
        st, _ = B.step(st, p, GEO, q_at(c), k * DT, lo, hi, GAINS)
        fy.append(st.f_prev[0, 1])
    fy = np.array(fy)
    k0 = int(np.argmax(fy != 0.0))
    assert fy[k0] == pytest.approx(KB_V * 5.0 + KD_V * 5.0, rel=2e-2)
    assert 0.0 < fy[k0 + 1] < 0.2 and np.all(fy[k0 + 1:] < 1.0)


# -- sensing ----------------------------------------------------------------------------------

def test_velocity_filter_settles_to_the_finite_difference_velocity():
    """Constant joint velocity: after the filter settles the tip velocity equals the DK's finite difference."""
    p = params()
    q0 = q_at(HOME)
    qdot = np.array([0.2, -0.1, 0.15, -0.2, 0.1, -0.05])
    st = C.init(None, GEO, q0, 0.0)
    for k in range(1, 301):
        st, sense = C.measure(st, p, GEO, q0 + qdot * k * DT, k * DT)
    a, b = tips(q0 + qdot * 300 * DT), tips(q0 + qdot * 299 * DT)
    fd = np.array([(a[0] - b[0]) / DT, (a[1] - b[1]) / DT])
    assert np.linalg.norm(fd) > 1.0
    np.testing.assert_allclose([sense.v1, sense.v2], fd, rtol=0, atol=1e-2 * np.abs(fd).max())
    np.testing.assert_allclose([sense.t1, sense.t2], np.array(a), atol=1e-12)
    assert sense.t == 300 * DT


def test_jacobian_refreshed_only_every_slow_divisor_cycles():
    """J changes only on cycles that are multiples of slow_divisor, and then equals J at that cycle's q."""
    for div in (5, 3):
        p = params(slow_divisor=div)
        q0 = q_at(HOME)
        st = C.init(None, GEO, q0, 0.0)
        for k in range(1, 13):
            q = q0 + 0.01 * k
            before = st.J.copy()
            st, _ = C.measure(st, p, GEO, q, k * DT)
            if k % div == 0:
                np.testing.assert_allclose(st.J, [jac(0, q), jac(1, q)], atol=1e-14)
                assert not np.allclose(st.J, before)
            else:
                np.testing.assert_array_equal(st.J, before)


# -- safety -----------------------------------------------------------------------------------

def test_torque_saturates_per_actuator():
    """Each torque is clipped to ±its own limit; the saturated flags and the count record it."""
    lims = (50.0, 10.0, 11.0, 40.0, 12.0, 13.0)
    p = params(torque_limits=lims, force_rate_limit=np.inf)
    st = C.init(None, GEO, q_at(HOME), 0.0)
    cmd = cmd_with(mask=0.0, fext=[30.0, 30.0, 30.0])
    st, tau = C.actuate(st, p, cmd)
    raw = np.concatenate([jac(0, q_at(HOME)).T @ np.full(3, 30.0), jac(1, q_at(HOME)).T @ np.full(3, 30.0)])
    np.testing.assert_allclose(tau, np.clip(raw, -np.array(lims), lims), atol=1e-12)
    np.testing.assert_array_equal(st.saturated, (np.abs(raw) > lims).astype(float))
    assert st.saturated.sum() >= 4 and st.sat_count == 1
    st, tau = C.actuate(st, p, cmd_with(mask=0.0))
    assert np.all(tau == 0.0) and st.sat_count == 1 and st.saturated.sum() == 0


def test_force_rate_limit_clips_the_change_per_cycle():
    """A 10 N step in a tip force rises by at most force_rate_limit per cycle, per component."""
    p = params(force_rate_limit=2.0)
    st = C.init(None, GEO, q_at(HOME), 0.0)
    seen = []
    for _ in range(7):
        st, _ = C.actuate(st, p, cmd_with(mask=0.0, fext=[10.0, -10.0, 3.0]))
        seen.append(st.f_prev[0].copy())
    np.testing.assert_allclose([s[0] for s in seen], [2, 4, 6, 8, 10, 10, 10])
    np.testing.assert_allclose([s[1] for s in seen], [-2, -4, -6, -8, -10, -10, -10])
    np.testing.assert_allclose([s[2] for s in seen], [2, 3, 3, 3, 3, 3, 3])


@pytest.mark.parametrize("where", ["q", "t", "cmd", "J", "torque"])
def test_non_finite_gives_zero_torque_and_latches(where):
    """A NaN/inf in q, t, cmd, the Jacobian or the computed torque → zero torque and fault 1, which stays
    (zero torque) on later good cycles until clear_fault."""
    p = params(force_rate_limit=np.inf) if where == "torque" else params()
    q = q_at(HOME)
    st = C.init(None, GEO, q, 0.0)
    good = cmd_with(fext=[1.0, 2.0, 3.0])
    qq, tt, cmd = q.copy(), DT, good.copy()
    if where == "q":
        qq[2] = np.nan
    elif where == "t":
        tt = np.inf
    elif where == "cmd":
        cmd[1, P.CMD_KD_V] = np.nan
    elif where == "J":
        st = st._replace(J=np.full((2, 3, 3), np.nan))
    else:
        cmd[0, P.CMD_FEXT] = 1e308  # finite force, infinite torque
    st, sense = C.measure(st, p, GEO, qq, tt)
    st, tau = C.actuate(st, p, cmd)
    assert st.fault == C.FAULT_NONFINITE and st.fault_count == 1
    assert np.all(tau == 0.0) and np.all(st.f_prev == 0.0)
    assert np.all(np.isfinite([sense.t1, sense.t2]))
    for k in range(2, 4):  # latched
        st, _ = C.measure(st, p, GEO, q, k * DT)
        st, tau = C.actuate(st, p, good)
        assert st.fault == C.FAULT_NONFINITE and np.all(tau == 0.0)
    assert st.fault_count == 1
    st = C.clear_fault(st)
    if where == "J":
        st = st._replace(J=np.array([jac(0, q), jac(1, q)]))
    st, _ = C.measure(st, p, GEO, q, 4 * DT)
    st, tau = C.actuate(st, p, good)
    assert st.fault == C.FAULT_OK and np.any(tau != 0.0)


def test_missed_cycle_zero_torque_and_filter_reset_then_recovers():
    """t − t_prev > watchdog: zero torque and fault 2 that cycle, the velocity filter restarted (no spike
    from the gap); the next on-time cycle recovers by itself. A clock that does not advance is a miss too."""
    p = params()
    q0 = q_at(HOME)
    qdot = np.array([0.0, 0.3, -0.3, 0.0, 0.3, -0.3])
    cmd = cmd_with(fext=[0.5, 0.5, 0.5])
    st = C.init(None, GEO, q0, 0.0)
    for k in range(1, 50):
        st, sense = C.measure(st, p, GEO, q0 + qdot * k * DT, k * DT)
        st, _ = C.actuate(st, p, cmd)
    v_before = np.abs([sense.v1, sense.v2]).max()
    t_gap = 49 * DT + 0.02  # 20 ms of missed cycles; the joints keep moving meanwhile
    q_gap = q0 + qdot * (t_gap + 0.2)  # and jump by a lot more
    st, sense = C.measure(st, p, GEO, q_gap, t_gap)
    st, tau = C.actuate(st, p, cmd)
    assert st.fault == C.FAULT_WATCHDOG and st.fault_count == 1 and np.all(tau == 0.0)
    np.testing.assert_array_equal([sense.v1, sense.v2], 0.0)
    np.testing.assert_allclose(st.J, [jac(0, q_gap), jac(1, q_gap)])  # refreshed after the gap
    st, sense = C.measure(st, p, GEO, q_gap + qdot * DT, t_gap + DT)
    st, tau = C.actuate(st, p, cmd)
    assert st.fault == C.FAULT_OK and np.any(tau != 0.0)
    assert np.abs([sense.v1, sense.v2]).max() <= v_before * 1.5
    st, _ = C.measure(st, p, GEO, q_gap, t_gap + DT)  # the same time stamp again
    assert st.fault == C.FAULT_WATCHDOG and st.fault_count == 2


@pytest.mark.parametrize("field, value", [
    ("period", 0.0), ("period", np.nan), ("slow_divisor", 0), ("slow_divisor", 2.5), ("slow_divisor", True),
    ("velocity_cutoff_hz", -1.0), ("velocity_cutoff_hz", 600.0), ("torque_limits", (1.0, 2.0)),
    ("torque_limits[2]", (1.0, 1.0, -1.0, 1.0, 1.0, 1.0)), ("force_rate_limit", 0.0), ("force_rate_limit", np.nan),
    ("watchdog", 5e-4), ("watchdog", np.inf), ("gravity", ((0.0,) * 4,)),
    ("gravity[1][3]", ((0.0,) * 4, (0, 0, 0, np.nan))),
    ("gravity_ref", "ab"), ("gravity_ref[0][1]", ((0.0, np.inf), (0.0, 0.0))),
])
def test_params_validation_names_the_field(field, value):
    """Every ControllerParams field is checked; the StudyError names it (and the bad index)."""
    name = field.split("[")[0]
    with pytest.raises(StudyError) as e:
        C.ControllerParams(**{name: value})
    assert e.value.field == f"control.{field}"


def test_params_array_layout_and_init_errors():
    """to_array packs the documented layout; init rejects a bad joint vector or time stamp."""
    pr = C.ControllerParams(gravity=np.arange(8.0).reshape(2, 4), gravity_ref=((1, 2), (3, 4)))
    a = pr.to_array()
    assert a.shape == (C.PARAMS_SIZE,) and a[0] == 1e-3 and a[1] == 5 and a[2] == 40.0 and a[4] == 2.5e-3
    np.testing.assert_array_equal(a[5:11], pr.torque_limits)
    np.testing.assert_array_equal(a[11:19], np.arange(8.0))
    np.testing.assert_array_equal(a[19:23], [1, 2, 3, 4])
    with pytest.raises(StudyError, match="q0"):
        C.init(pr, GEO, [0.0, np.nan, 0, 0, 0, 0], 0.0)
    with pytest.raises(StudyError, match="q0"):
        C.init(pr, GEO, [0.0] * 5, 0.0)
    with pytest.raises(StudyError, match="t0"):
        C.init(pr, GEO, q_at(HOME), np.nan)


# -- gravity compensation ---------------------------------------------------------------------

GRAV = np.array([[0.7, 0.05, -0.2, 0.03], [0.4, 0.08, 0.1, -0.06]])
GREF = np.array([[-7.0, 20.0], [7.0, 20.0]])


def test_gravity_compensation_is_linear_per_pantograph():
    """With no contact, tip p's force is (0, a_p + b_p (z − z0), c_p + d_p (y − y0)): j linear in z, k in y."""
    p = params(gravity=GRAV, gravity_ref=GREF, force_rate_limit=np.inf)
    for centre in [(0.0, 0.0, 20.0), (1.0, 0.0, 23.0), (0.0, 2.0, 20.0), (-1.0, -1.5, 17.0)]:
        q = q_at(centre)
        st = C.init(None, GEO, q, 0.0)
        st, tau = C.actuate(st, p, P.empty_command())
        for i, t in enumerate(tips(q)):
            a, b, c, d = GRAV[i]
            y0, z0 = GREF[i]
            np.testing.assert_allclose(st.f_prev[i], [0.0, a + b * (t[2] - z0), c + d * (t[1] - y0)], atol=1e-12)
        np.testing.assert_allclose(tau, np.r_[jac(0, q).T @ st.f_prev[0], jac(1, q).T @ st.f_prev[1]], atol=1e-12)


def test_fit_gravity_recovers_known_coefficients():
    """fit_gravity on a synthetic linear holding force recovers (a, b, c, d) per pantograph at the given
    reference (and at the default mean reference, shifted consistently); degenerate samples are rejected."""
    def holding(t1, t2):
        out = np.zeros((2, 3))
        for i, t in enumerate((t1, t2)):
            a, b, c, d = GRAV[i]
            out[i] = (0.3, a + b * (t[2] - GREF[i, 1]), c + d * (t[1] - GREF[i, 0]))
        return out
    rng = np.random.default_rng(1)
    samples = []
    for _ in range(25):
        centre = np.array(HOME) + rng.uniform(-3, 3, 3)
        samples.append(np.array(DESIGN.tips(centre, (0.2 * rng.uniform(-1, 1), 1.0, 0.0))))
    g, r = C.fit_gravity(holding, samples, ref=GREF)
    np.testing.assert_allclose(g, GRAV, atol=1e-12)
    np.testing.assert_array_equal(r, GREF)
    g, r = C.fit_gravity(holding, np.array(samples).reshape(-1, 6))
    pr = C.ControllerParams(gravity=g, gravity_ref=r)  # usable as is
    np.testing.assert_allclose(np.array(pr.gravity)[:, [1, 3]], GRAV[:, [1, 3]], atol=1e-12)
    np.testing.assert_allclose(g[:, 0], GRAV[:, 0] + GRAV[:, 1] * (r[:, 1] - GREF[:, 1]), atol=1e-12)
    flat = [np.array(DESIGN.tips((0.0, 0.0, 20.0)))] * 3
    with pytest.raises(StudyError, match="vary"):
        C.fit_gravity(holding, flat)
    with pytest.raises(StudyError, match="holding_force"):
        C.fit_gravity(lambda t1, t2: np.zeros(3), samples)


# -- composition and purity -------------------------------------------------------------------

def test_step_equals_measure_box_actuate_and_inputs_are_not_mutated():
    """step ≡ measure + box_command + actuate, cycle by cycle; no function mutates its input state."""
    p = params(gravity=GRAV, gravity_ref=GREF)
    q0 = q_at((0.5, -0.3, 20.5))
    t1, _ = tips(q0)
    lo, hi = big_box()
    lo[1], lo[0] = t1[1] + 0.2, t1[0] + 0.1  # bottom tip in a floor-wall edge
    rng = np.random.default_rng(3)
    a = b = C.init(None, GEO, q0, 0.0)
    for k in range(1, 15):
        q = q0 + 2e-3 * rng.standard_normal(6)
        snap = snapshot(a)
        a_next, tau_a = B.step(a, p, GEO, q, k * DT, lo, hi, GAINS)
        assert same(a, snap)
        snap = snapshot(b)
        b_mid, sense = C.measure(b, p, GEO, q, k * DT)
        assert same(b, snap)
        cmd = P.empty_command()
        box_command(lo, hi, GAINS, sense.t1, sense.t2, cmd)
        snap = snapshot(b_mid)
        b_next, tau_b = C.actuate(b_mid, p, cmd)
        assert same(b_mid, snap)
        np.testing.assert_array_equal(tau_a, tau_b)
        for x, y in zip(a_next, b_next):
            np.testing.assert_array_equal(x, y)
        a, b = a_next, b_next
    assert np.any(tau_a != 0.0)
    sense.t1[:] = 99.0  # the sense arrays are copies, not the state's
    sense.v2[:] = 99.0
    assert not np.any(b.tips == 99.0) and not np.any(b.vel == 99.0)
    snap = snapshot(a)
    C.clear_fault(a)
    assert same(a, snap)


def test_bench_step_reports_microseconds():
    """bench_step returns a positive per-step time and runs fault-free."""
    r = B.bench_step(300)
    assert r["us_per_step"] > 0 and r["us_per_step_compiled"] > 0 and r["faults"] == 0.0 and r["n"] == 300


def test_command_layout_sense_and_gains_are_one_copy_shared_by_controller_and_environments():
    """The command columns, Sense, empty_command and the stiff-box gains exist once (isocull.haptics.protocol):
    the controller, the environments and the stiff box use those very objects, and the layout is the
    documented one (x_e 0–2, mask 3–5, Kp 6/7, Kd 8/9, Kb 10/11, f_ext 12–14, brake 15)."""
    env = pytest.importorskip("isocull.haptics.environments")
    box = pytest.importorskip("isocull.haptics.environments.box")
    assert env.Sense is P.Sense and env.empty_command is P.empty_command and env.STIFF_BOX is P.STIFF_BOX
    assert (P.CMD_XE, P.CMD_MASK, P.CMD_KP_H, P.CMD_KP_V, P.CMD_KD_H, P.CMD_KD_V, P.CMD_KB_H, P.CMD_KB_V,
            P.CMD_FEXT, P.CMD_BRAKE, P.CMD_WIDTH) == (0, 3, 6, 7, 8, 9, 10, 11, 12, 15, 16)
    g = P.STIFF_BOX
    assert (g.kp_h, g.kp_v, g.kd_h, g.kd_v, g.kb_h, g.kb_v) == P.THESIS_BOX_GAINS == (3.0, 2.1, 0.05, 0.02, 6.0, 3.0)
    assert tuple(box.StiffBox().gains) == P.THESIS_BOX_GAINS
    st = C.init(C.ControllerParams(), GEO, q_at(HOME), 0.0)
    _, sense = C.measure(st, C.ControllerParams().to_array(), GEO, q_at(HOME), DT)
    assert type(sense) is P.Sense


def test_pd_force_is_actuates_pd_b_law_on_random_states():
    """pd_force (the PD+B law called from Python, e.g. by the dry run) gives exactly the tip forces
    actuate commands (no gravity, no rate limit) on 2000 random states and commands: contact on/off,
    onset or not, braking enabled or not, moving into or out of the surface, re-armed or not."""
    rng = np.random.default_rng(7)
    params = C.ControllerParams(force_rate_limit=np.inf, brake_rearm=0.02)
    p = params.to_array()
    base = C.init(params, GEO, q_at(HOME), 0.0)
    fired = 0
    for _ in range(2000):
        cmd = P.empty_command()
        cmd[:, P.CMD_XE:P.CMD_XE + 3] = rng.uniform(-0.5, 0.5, (2, 3))
        cmd[:, P.CMD_MASK:P.CMD_MASK + 3] = rng.integers(0, 2, (2, 3))
        cmd[:, P.CMD_KP_H:P.CMD_KB_V + 1] = rng.uniform(0.0, 6.0, (2, 6))
        cmd[:, P.CMD_FEXT:P.CMD_FEXT + 3] = rng.uniform(-1.0, 1.0, (2, 3))
        cmd[:, P.CMD_BRAKE] = rng.integers(0, 2, 2)
        vel = rng.uniform(-10.0, 10.0, (2, 3))
        contact = rng.integers(0, 2, (2, 3)).astype(float)
        released = rng.choice([0.0, 0.005, 0.019, 0.02, 0.5, 1e9], (2, 3))
        st = base._replace(vel=vel, contact=contact, released=released)
        out, _ = C.actuate(st, p, cmd)
        f = C.pd_force(cmd, vel, contact, released, params.brake_rearm)
        np.testing.assert_array_equal(out.f_prev, f)
        plain = C.pd_force(cmd, vel, np.ones((2, 3)), released, params.brake_rearm)  # no onset: no pulse
        fired += int(np.any(f != plain))
    assert fired > 100  # the braking branch was exercised


def test_braking_pulse_rearms_only_after_brake_rearm_out_of_contact():
    """A contact that flickers off and on within ``brake_rearm`` (encoder quantization at rest on a
    surface) fires no second pulse; one that starts after the axis was free that long does."""
    p = params(force_rate_limit=np.inf, brake_rearm=0.02)
    pd = KP_V * 0.01 + KD_V * 4.0
    st = moving([0.0, -4.0, 0.0])
    st, _ = C.actuate(st, p, cmd_with(xe=0.01))
    assert st.f_prev[0, 1] == pytest.approx(pd + KB_V * 4.0, abs=1e-12)  # the first impact brakes
    for _ in range(5):  # 5 ms out of contact, then back in: no pulse
        st, _ = C.actuate(st, p, cmd_with(xe=0.0, mask=0.0))
    st, _ = C.actuate(st, p, cmd_with(xe=0.01))
    assert st.f_prev[0, 1] == pytest.approx(pd, abs=1e-12)
    for _ in range(25):  # 25 ms free: a new impact brakes again
        st, _ = C.actuate(st, p, cmd_with(xe=0.0, mask=0.0))
    st, _ = C.actuate(st, p, cmd_with(xe=0.01))
    assert st.f_prev[0, 1] == pytest.approx(pd + KB_V * 4.0, abs=1e-12)
    with pytest.raises(StudyError, match="control.brake_rearm"):
        C.ControllerParams(brake_rearm=-1.0)


def test_haptics_layer_imports_only_what_it_may():
    """isocull.haptics imports (module level or lazily) only isocull.errors, .result, .model, .robots and
    itself — never isocull.viz, .cli, .engine, .search, .study or .api — and MuJoCo only under
    isocull.haptics.sim; importing the protocol, the controller
    and the environments loads no MuJoCo."""
    import ast
    import subprocess
    import sys
    from pathlib import Path

    import isocull.haptics as pkg

    root = Path(pkg.__file__).parent
    allowed = ("isocull.errors", "isocull.result", "isocull.model", "isocull.robots", "isocull.haptics")
    for path in root.rglob("*.py"):
        rel = path.relative_to(root).as_posix()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module] if isinstance(node, ast.ImportFrom) and node.module and not node.level else [])
            for name in names:
                if name.split(".")[0] == "isocull":
                    assert name.startswith(allowed), f"{rel} imports {name}"
                if name.split(".")[0] == "mujoco":
                    assert rel.startswith("sim/"), f"{rel} imports mujoco"
    code = ("import sys, isocull.haptics.protocol, isocull.haptics.control, isocull.haptics.environments, "
            "isocull.haptics.loop, isocull.haptics.corner, isocull.haptics.demo; "
            "assert 'mujoco' not in sys.modules and 'isocull.viz' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
