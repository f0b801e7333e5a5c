"""The virtual excavator of §8.5.3: the pen moves the bucket of an excavator and digs with it.

The pen's centre is mapped to the bucket's teeth (:class:`Excavator`): device centimetres become
machine metres by a fixed scale about the cabin's swing axis, which stands behind the device's
workspace (at device x = 0, z = ``swing_z``); the ground is the level y = ``ground_y`` of the
centre. The boom plane is the vertical plane through the swing axis and the teeth; in it, boom
and stick reach the teeth from the boom pivot. What the operator feels, per cycle:

* **kinematic constraints**, as stiff walls (x_e, mask, the gains below with braking, the same
  error at both tips so the centre's stiffness is their sum): the device workspace for the
  centre; the stretch limit (the teeth no farther than ``reach`` from the boom pivot) and the
  cabin limit (no nearer than ``cabin_r`` to the swing axis, so the boom never crashes through
  the cabin). Rotation about any axis in the boom plane is not permitted: the pen axis j6 must
  stay in that plane, rendered as a stiff rotational spring-damper of equal and opposite tip
  forces ±(k_rot·l8·δ + b_rot·(v2 − v1)·n/2) n, with n the plane's normal and δ = j6·n; rotation
  about n (the bucket's curl) is free;
* **above ground**: heavy damping −b_air·v at each tip (translation and rotation), the sluggish
  high-impedance feel of a heavy machine; a loaded bucket also weighs −g_load·V (vertical);
* **on entry** into the ground: a small upward impulse, ``impulse`` N for ``impulse_cycles``
  control cycles (10 ms at 1 kHz);
* **in the ground**: the digging forces, a simple model after DiMaio et al. [13] — at teeth depth
  d (device cm) and centre velocity v, the soil's penetration resistance k_soil·d upward, the
  cutting resistance c_cut·d opposing horizontal motion (saturated below ``v_cut``), and a
  viscous drag −b_soil·d·v; all grow with depth, as the soil above the teeth does;
* **soil**: while in the ground, V grows by w·D·ds (bucket width w, depth D and horizontal path
  ds in metres: the trench's depth times its length), up to ``capacity``; tipping the bucket
  (the pen's angle in the boom plane, top end outward) past ``dump_angle`` above ground empties
  it: the load force goes and a mound is left on the ground.

Forces at the centre are split equally between the tips (§8.4).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from isocull.haptics.environments.base import BoundingBox, PointTrail, Script, as_xyz, merge_contact
from isocull.haptics.protocol import BOTTOM, CMD_FEXT, CMD_WIDTH, Gains, STIFF_BOX, Sense, TOP

__all__ = ["Excavator", "ExcavatorEnvironment", "ExcavatorState", "WALL_GAINS", "demo"]

#: per tip, half the §8.6 stiff box: the centre (both tips) feels 3 / 2.1 N/cm
WALL_GAINS = STIFF_BOX.scaled(0.5)


@dataclass(frozen=True)
class Excavator:
    """The machine and its mapping to the device (machine: metres; device: cm).

    Machine frame: origin on the swing axis at ground level, Y up, Z forward from the cabin, X to
    its side: (X, Y, Z) = scale·(x, y − ground_y, z − swing_z). The boom pivots at ``pivot_r``
    forward of the swing axis, ``pivot_h`` above the ground; boom and stick lengths ``boom``,
    ``stick`` (the bucket's teeth at the stick's end); ``reach`` < boom + stick is the stretch
    limit from the pivot, ``cabin_r`` the nearest the teeth may come to the swing axis. The bucket
    is ``bucket_w`` wide and holds ``capacity`` m³.
    """

    scale: float = 0.5
    ground_y: float = -1.0
    swing_z: float = 13.0
    pivot_r: float = 0.6
    pivot_h: float = 1.6
    boom: float = 3.2
    stick: float = 1.9
    reach: float = 4.9
    cabin_r: float = 2.2
    bucket_w: float = 0.6
    capacity: float = 0.6

    def to_machine(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """Device centre (cm) → teeth (m)."""
        s = self.scale
        return s * x, s * (y - self.ground_y), s * (z - self.swing_z)

    def to_device(self, X: float, Y: float, Z: float) -> tuple[float, float, float]:
        """Teeth (m) → device centre (cm)."""
        s = self.scale
        return X / s, Y / s + self.ground_y, Z / s + self.swing_z

    def arm(self, X: float, Y: float, Z: float) -> dict[str, Any]:
        """Swing angle, boom and stick angles (elbow up) and the joint points reaching the teeth."""
        r = math.hypot(X, Z)
        psi = math.atan2(X, Z)
        dr, dy = r - self.pivot_r, Y - self.pivot_h
        rho = min(max(math.hypot(dr, dy), abs(self.boom - self.stick) + 1e-9), self.boom + self.stick - 1e-9)
        cos_b = (self.boom ** 2 + rho ** 2 - self.stick ** 2) / (2 * self.boom * rho)
        th1 = math.atan2(dy, dr) + math.acos(max(-1.0, min(1.0, cos_b)))
        er, ey = self.pivot_r + self.boom * math.cos(th1), self.pivot_h + self.boom * math.sin(th1)
        th2 = math.atan2(Y - ey, r - er)

        def p(rr: float, yy: float) -> list[float]:
            return [rr * math.sin(psi), yy, rr * math.cos(psi)]

        return {"swing": psi, "boom_angle": th1, "stick_angle": th2, "pivot": p(self.pivot_r, self.pivot_h),
                "elbow": p(er, ey), "teeth": [X, Y, Z]}


class ExcavatorState:
    """What the excavator shows.

    Attributes:
        soil: the load in the bucket (m³).
        in_ground: the teeth are below ground.
        depth: the teeth's depth (device cm), 0 above ground.
        teeth: the teeth (m, machine frame).
        bucket_angle: the pen's tilt in the boom plane, top end outward positive (rad).
        out_of_plane: δ = j6·n, the sine of the pen's tilt out of the boom plane.
        walls: which limits are in contact ("workspace", "stretch", "cabin").
        trench: the teeth's path in the ground (device cm; w = depth in m).
        mounds: dumped loads, (X, Z, volume) in m and m³.
        entries, dumps: how many times the bucket entered the ground and was emptied.
    """

    def __init__(self) -> None:
        self.trench = PointTrail(spacing=0.05)
        self.clear()

    def clear(self) -> None:
        self.soil = 0.0
        self.in_ground = False
        self.depth = 0.0
        self.teeth = (0.0, 0.0, 0.0)
        self.bucket_angle = 0.0
        self.out_of_plane = 0.0
        self.walls: tuple[str, ...] = ()
        self.trench.clear()
        self.mounds: list[tuple[float, float, float]] = []
        self.entries = 0
        self.dumps = 0

    @property
    def loaded(self) -> bool:
        return self.soil > 0.0


class ExcavatorEnvironment:
    """§8.5.3's virtual excavator (constants in N, cm, s at the device; see the module note).

    Args:
        machine: the excavator and its mapping.
        workspace_lo, workspace_hi: the box the pen centre is kept in (cm).
        gains: per-tip PD+B gains of the walls.
        air_damping: b_air per tip above ground (N·s/cm).
        impulse, impulse_cycles: the entry impulse (N, at the centre) and its length (cycles).
        k_soil, c_cut, v_cut, b_soil: the digging model (N/cm², N/cm², cm/s, N·s/cm²).
        g_load: the load force per m³ of soil (N/m³).
        dump_angle: the bucket tilt that empties it (rad).
        k_rot, b_rot: the rotational constraint at the tips (N/cm, N·s/cm).
    """

    name = "excavator"

    def __init__(self, machine: Excavator | None = None, *,
                 workspace_lo: tuple[float, float, float] = (-5.5, -3.5, 16.5),
                 workspace_hi: tuple[float, float, float] = (5.5, 3.5, 23.5), gains: Gains = WALL_GAINS,
                 air_damping: float = 0.15, impulse: float = 1.0, impulse_cycles: int = 10,
                 k_soil: float = 1.0, c_cut: float = 0.5, v_cut: float = 0.5, b_soil: float = 0.1,
                 g_load: float = 4.0, dump_angle: float = math.radians(30.0), k_rot: float = 3.0,
                 b_rot: float = 0.05) -> None:
        self.machine = machine if machine is not None else Excavator()
        self.workspace = BoundingBox(workspace_lo, workspace_hi)
        self.gains = gains
        self.air_damping, self.impulse, self.impulse_cycles = air_damping, impulse, impulse_cycles
        self.exit_margin = 0.1  # cm above ground before the bucket counts as out (2–3 encoder counts)
        self.k_soil, self.c_cut, self.v_cut, self.b_soil = k_soil, c_cut, v_cut, b_soil
        self.g_load, self.dump_angle = g_load, dump_angle
        self.k_rot, self.b_rot = k_rot, b_rot
        self._template = np.zeros((2, CMD_WIDTH))
        gains.write(self._template, BOTTOM)
        gains.write(self._template, TOP)
        self._state = ExcavatorState()
        self.reset()

    @property
    def state(self) -> ExcavatorState:
        return self._state

    def reset(self) -> None:
        """Empty bucket, above ground, no trench, no mounds."""
        self._state.clear()
        self._impulse_left = 0
        self._prev_h = (0.0, 0.0)

    def command(self, sense: Sense) -> NDArray[np.float64]:
        """One 1 kHz cycle: walls, the rotational constraint, damping or digging, soil, dumping."""
        cmd = self._template.copy()
        st, m = self._state, self.machine
        x1, y1, z1 = as_xyz(sense.t1)
        x2, y2, z2 = as_xyz(sense.t2)
        u1, w1, q1 = as_xyz(sense.v1)
        u2, w2, q2 = as_xyz(sense.v2)
        cx, cy, cz = 0.5 * (x1 + x2), 0.5 * (y1 + y2), 0.5 * (z1 + z2)
        vx, vy, vz = 0.5 * (u1 + u2), 0.5 * (w1 + w2), 0.5 * (q1 + q2)
        ax, ay, az = x2 - x1, y2 - y1, z2 - z1
        half = 0.5 * math.sqrt(ax * ax + ay * ay + az * az)
        ax, ay, az = ax / (2 * half), ay / (2 * half), az / (2 * half)
        X, Y, Z = m.to_machine(cx, cy, cz)
        st.teeth = (X, Y, Z)
        r = math.hypot(X, Z)
        erx, erz = (X / r, Z / r) if r > 1e-9 else (0.0, 1.0)
        self._walls(cmd, (cx, cy, cz), (X, Y, Z), r, erx, erz)
        # -- no rotation about axes in the boom plane: keep j6 in it ---------------------------------
        nx, nz = erz, -erx  # the plane's normal, j × e_r
        delta = ax * nx + az * nz
        st.out_of_plane = delta
        st.bucket_angle = math.atan2(ax * erx + az * erz, ay)
        rel = 0.5 * ((u2 - u1) * nx + (q2 - q1) * nz)
        f = self.k_rot * half * delta + self.b_rot * rel
        cmd[TOP, CMD_FEXT] -= f * nx
        cmd[TOP, CMD_FEXT + 2] -= f * nz
        cmd[BOTTOM, CMD_FEXT] += f * nx
        cmd[BOTTOM, CMD_FEXT + 2] += f * nz
        fx, fy, fz = self._ground(cmd, (cx, cy, cz), (vx, vy, vz), (u1, w1, q1, u2, w2, q2), X, Z)
        if fx or fy or fz:
            for row in (BOTTOM, TOP):
                cmd[row, CMD_FEXT] += 0.5 * fx
                cmd[row, CMD_FEXT + 1] += 0.5 * fy
                cmd[row, CMD_FEXT + 2] += 0.5 * fz
        return cmd

    def _walls(self, cmd: NDArray[np.float64], c: tuple[float, float, float], teeth: tuple[float, float, float],
               r: float, erx: float, erz: float) -> None:
        """The kinematic limits as stiff walls: the workspace box, the stretch limit, the cabin."""
        st, m = self._state, self.machine
        walls = []
        e = self.workspace.error(*c)
        if e != (0.0, 0.0, 0.0):
            walls.append("workspace")
            for row in (BOTTOM, TOP):
                for axis in range(3):
                    if e[axis] != 0.0:
                        merge_contact(cmd, row, axis, e[axis])
        dr, dy = r - m.pivot_r, teeth[1] - m.pivot_h
        rho = math.hypot(dr, dy)
        if rho > m.reach:
            walls.append("stretch")
            k = (m.reach / rho - 1.0) / m.scale
            self._wall(cmd, k * dr * erx, k * dy, k * dr * erz)
        if r < m.cabin_r:
            walls.append("cabin")
            k = (m.cabin_r - r) / m.scale
            self._wall(cmd, k * erx, 0.0, k * erz)
        st.walls = tuple(walls)

    def _ground(self, cmd: NDArray[np.float64], c: tuple[float, float, float], v: tuple[float, float, float],
                tips_v: tuple[float, ...], X: float, Z: float) -> tuple[float, float, float]:
        """In the ground: entry impulse, digging forces [13] and soil; above it: air damping (into
        ``cmd``), the load and dumping. Returns the centre force (N) still to split on the tips."""
        st, m = self._state, self.machine
        cx, cy, cz = c
        vx, vy, vz = v
        d = m.ground_y - cy
        fx = fy = fz = 0.0
        # hysteresis: out of the ground only once the teeth are exit_margin above it, so encoder
        # quantization at the surface does not re-enter (and re-fire the entry impulse) every cycle
        if d > 0.0 or (st.in_ground and d > -self.exit_margin):
            d = max(d, 0.0)
            if not st.in_ground:
                st.in_ground = True
                st.entries += 1
                self._impulse_left = self.impulse_cycles
                self._prev_h = (cx, cz)
            st.depth = d
            if self._impulse_left > 0:
                self._impulse_left -= 1
                fy += self.impulse
            fy += self.k_soil * d
            vh = math.hypot(vx, vz)
            if vh > 0.0:
                cut = self.c_cut * d * min(vh / self.v_cut, 1.0) / vh
                fx -= cut * vx
                fz -= cut * vz
            fx -= self.b_soil * d * vx
            fy -= self.b_soil * d * vy
            fz -= self.b_soil * d * vz
            px, pz = self._prev_h
            ds = m.scale * math.hypot(cx - px, cz - pz)
            self._prev_h = (cx, cz)
            st.soil = min(m.capacity, st.soil + m.bucket_w * m.scale * d * ds)
            st.trench.add(cx, cy, cz, m.scale * d)
            return fx, fy, fz
        if st.in_ground:
            st.in_ground = False
            st.trench.end_stroke()
        st.depth = 0.0
        b = self.air_damping
        for row, off in ((BOTTOM, 0), (TOP, 3)):
            for axis in range(3):
                cmd[row, CMD_FEXT + axis] -= b * tips_v[off + axis]
        if st.soil > 0.0:
            if st.bucket_angle > self.dump_angle:
                st.mounds.append((X, Z, st.soil))
                st.soil = 0.0
                st.dumps += 1
            else:
                fy -= self.g_load * st.soil
        return fx, fy, fz

    def _wall(self, cmd: NDArray[np.float64], ex: float, ey: float, ez: float) -> None:
        for row in (BOTTOM, TOP):
            for axis, v in ((0, ex), (1, ey), (2, ez)):
                if abs(v) > 1e-12:
                    merge_contact(cmd, row, axis, v)

    def load_force(self) -> float:
        """The downward load the full pen feels now (N), 0 when empty or in the ground."""
        st = self._state
        return 0.0 if st.in_ground else self.g_load * st.soil

    def scene(self) -> dict[str, Any]:
        """The machine, its arm, the ground, the trench, the mounds and the state, as JSON types."""
        st, m = self._state, self.machine
        return {"environment": self.name, "machine": asdict(m), "arm": m.arm(*st.teeth),
                "workspace": self.workspace.to_dict(), "ground_y": m.ground_y, "soil": st.soil,
                "capacity": m.capacity, "load_force": self.load_force(), "in_ground": st.in_ground,
                "depth": st.depth, "bucket_angle": st.bucket_angle, "dump_angle": self.dump_angle,
                "out_of_plane": st.out_of_plane, "walls": list(st.walls), "trench": st.trench.to_list(),
                "mounds": [list(mo) for mo in st.mounds], "entries": st.entries, "dumps": st.dumps}


def _bucket_axis(x: float, z: float, angle_deg: float, machine: Excavator = Excavator()) -> tuple[float, float, float]:
    """The pen axis tilted by ``angle_deg`` in the boom plane through the device point (x, ·, z)."""
    X, _, Z = machine.to_machine(x, 0.0, z)
    r = math.hypot(X, Z)
    a = math.radians(angle_deg)
    return (math.sin(a) * X / r, math.cos(a), math.sin(a) * Z / r)


def demo() -> Script:
    """The excavator demonstration (about 6 s): move out through the air, enter the ground 1 cm
    (0.5 m) deep, drag a 3 cm (1.5 m) trench toward the cabin, lift the load out, swing aside,
    tip the bucket 40° to dump it, and come home."""
    up = (0.0, 1.0, 0.0)
    return Script([
        (0.0, (0.0, 0.0, 20.0), up),
        (0.6, (0.0, 0.0, 22.0), up),
        (1.1, (0.0, -2.0, 22.0), up),
        (2.6, (0.0, -2.0, 19.0), up),
        (3.0, (0.0, 0.5, 19.0), up),
        (3.8, (4.0, 0.5, 20.0), up),
        (4.4, (4.0, 0.5, 20.0), _bucket_axis(4.0, 20.0, 40.0)),
        (5.0, (4.0, 0.5, 20.0), up),
        (5.8, (0.0, 0.0, 20.0), up),
    ])
