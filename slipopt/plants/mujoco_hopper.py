"""A planar MuJoCo hopper as a plant (``MujocoHopper``): how a ``Control`` becomes actuator
commands, stride by stride.

The leg is a spring with a movable stop, as a real hopper's: the spring pushes the leg out with
``k (l0 - r)`` (eq. 2.1) at every instant, and a joint limit on the leg's length holds it. From
an apex the stop sits at ``r_td`` (the spring preloaded against it, ``k_c (l0 - r_td)``) and the
hip servo turns the leg to ``theta_td`` (a MuJoCo position actuator, its damping implicit). At
touchdown the ground takes the preload from the stop without any switch: the foot's contact
compresses the leg off its stop; the hip servo lets go (no hip torque in stance). At the bottom
(the leg stops shrinking) the stiffness becomes ``k_d`` (within the MuJoCo step where the
leg's speed changes sign, the step is taken again with the two stiffnesses weighted by the
share of the step on each side) and the stop moves to ``r_lo``. The leg extends onto the stop:
latched there, it lifts the foot off the ground with the body (the foot, at rest on the ground,
is yanked to the body's speed: the leg mass's main effect). After liftoff the hip servo holds
the leg; the next apex is where the body's vertical speed changes sign, interpolated between
MuJoCo's steps. Every loop has a bound: a stride gives up after ``MAX_STRIDE_TIME`` of
simulated time.

Failures are statuses, as the exact simulator's: ``hole`` (the foot lands on a hole),
``toe_wall`` (it meets the side of a higher segment), ``body_collision`` (the body touches the
ground), ``no_liftoff`` (the leg shrinks again before reaching ``r_lo``), ``fall`` (the leg
turns past the horizontal in stance), ``low_apex`` (an apex under the leg's clearance, or none
within the bound).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..quantities import Apex, Control, Params
from ..results import Status, Trajectory
from ..terrain import Terrain
from .base import PlantStride
from .mjcf import HopperSettings, hopper_xml

__all__ = ["MujocoHopper", "MAX_STRIDE_TIME"]

#: simulated time after which a stride gives up [s]
MAX_STRIDE_TIME = 10.0
#: a first contact whose normal is less vertical than this (45 degrees) is a wall's side: the
#: foot met a step's face, not its top
_WALL_NORMAL = math.cos(math.pi / 4)
# the phases of a stride, as Trajectory.phase numbers them
_DESCENT, _COMPRESSION, _DECOMPRESSION, _ASCENT = 0, 1, 2, 3


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:  # pragma: no cover - the extra is missing
        raise ImportError("the MuJoCo plant needs the mujoco package: pip install 'slipopt[mujoco]'") from None
    return mujoco


class MujocoHopper:
    """The planar MuJoCo hopper (``slipopt.plants.mjcf``) as a plant.

    Parameters
    ----------
    leg_mass : float
        The leg's mass as a share of the body's, the SLIP's ``params.m`` (0.01: 1 %).
    terrain : Terrain, name or None
        The ground (flat at 0 by default), as MuJoCo boxes.
    params : Params
        The body's mass, ``l0``, ``g`` (a wind force is not modelled: it must be 0).
    record : bool
        Keep each stride's body path (``PlantStride.trajectory``).
    **settings
        ``HopperSettings`` fields (foot radius, mass distribution, contact, timestep, servos).
    """

    def __init__(self, leg_mass: float = 0.01, terrain: Terrain | str | list[Any] | None = None,
                 params: Params | None = None, record: bool = False, **settings: Any) -> None:
        mj = _mujoco()
        self.params = Params() if params is None else params
        if not isinstance(self.params, Params):
            raise ValueError(f"params must be a Params, got {type(self.params).__name__}")
        if self.params.f_wind != 0:
            raise ValueError(f"the MuJoCo hopper has no wind: params.f_wind must be 0, got {self.params.f_wind!r}")
        unknown = set(settings) - {f for f in HopperSettings.__dataclass_fields__}
        if unknown:
            raise ValueError(f"unknown MuJoCo hopper settings {sorted(unknown)}; settings: "
                             f"{', '.join(HopperSettings.__dataclass_fields__)}")
        self.settings = HopperSettings(leg_mass=leg_mass, **settings)
        self.terrain = Terrain.load(terrain)
        self.record = bool(record)
        self.xml = hopper_xml(self.params, self.settings, self.terrain)
        self.model = mj.MjModel.from_xml_string(self.xml)
        self.data = mj.MjData(self.model)
        m = self.model
        jid = {n: mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, n) for n in ("x", "z", "hip", "leg", "ankle")}
        self._q = {n: int(m.jnt_qposadr[j]) for n, j in jid.items()}
        self._v = {n: int(m.jnt_dofadr[j]) for n, j in jid.items()}
        self._leg_joint = jid["leg"]
        self._leg_range = m.jnt_range[jid["leg"]].copy()
        self._act = {n: mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, f"{n}_servo") for n in ("hip", "leg")}
        gid = lambda n: mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, n)  # noqa: E731 - a lookup named for its use
        self._foot, self._torso = gid("foot"), gid("torso")
        self._body = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "body")
        self._foot_body = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "foot")
        self._pin = mj.mj_name2id(m, mj.mjtObj.mjOBJ_EQUALITY, "toe")
        names = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_GEOM, i) or "" for i in range(m.ngeom)]
        self._grounds = {i for i, n in enumerate(names) if n.startswith(("ground", "hole"))}
        self._lowest = self.terrain.lowest
        self._cover = self.terrain.covered()
        self._m_leg = self.settings.leg_mass * self.params.m
        self._mj = mj
        self.apex: Apex | None = None
        self._fresh = False

    # --- set-up ---------------------------------------------------------------------------

    def reset(self, apex: Apex) -> None:
        """Start from ``apex`` at rest relative to the body (the leg hanging vertically at
        ``l0`` until the first stride places it)."""
        if not isinstance(apex, Apex):
            raise ValueError(f"apex must be an Apex, got {type(apex).__name__}")
        mj, d = self._mj, self.data
        mj.mj_resetData(self.model, d)
        self._pin_toe(False)
        self._spring(0.0)
        self._set_stop(self._leg_range[1])
        d.qpos[self._q["x"]], d.qpos[self._q["z"]] = apex.x, apex.y
        d.qpos[self._q["leg"]] = self.params.l0
        d.qvel[self._v["x"]] = apex.vx
        mj.mj_forward(self.model, d)
        self.apex, self._fresh = apex, True

    def _servo(self, which: str, target: float, omega: float) -> None:
        """A critically damped position servo on ``which`` with bandwidth ``omega`` (0: off),
        its gains scaled by the leg's inertia about the hip (or its mass along the leg)."""
        r = max(float(self.data.qpos[self._q["leg"]]), 0.05)
        inertia = self._m_leg * (r * r if which == "hip" else 1.0)
        kp, kv = inertia * omega**2, 2.0 * inertia * omega
        a, m = self._act[which], self.model
        m.actuator_gainprm[a, 0] = kp
        m.actuator_biasprm[a, 1], m.actuator_biasprm[a, 2] = -kp, -kv
        self.data.ctrl[a] = target

    def _set_stop(self, hi: float) -> None:
        self.model.jnt_range[self._leg_joint, 1] = hi

    # --- one stride -------------------------------------------------------------------------

    def _contacts(self) -> tuple[int | None, bool, float]:
        """The ground geom the foot touches (None), whether the body touches the ground, and the
        foot's contact normal's vertical share (1: on top of a segment)."""
        d, foot, torso = self.data, self._foot, self._torso
        touched, body, up = None, False, 1.0
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if c.dist > 0:
                continue
            if foot in (g1, g2) and (g1 in self._grounds or g2 in self._grounds):
                touched = g2 if g1 == foot else g1
                up = abs(float(c.frame[2]))
            elif torso in (g1, g2):
                body = True
        return touched, body, up

    def stride(self, control: Control) -> PlantStride:
        if self.apex is None:
            raise ValueError("the plant has no state: call reset(apex) first")
        if not isinstance(control, Control):
            raise ValueError(f"control must be a Control, got {type(control).__name__}")
        control.check_against(self.params)
        mj, m, d, s, P = self._mj, self.model, self.data, self.settings, self.params
        qx, qz, qh, ql = (self._q[n] for n in ("x", "z", "hip", "leg"))
        vx_, vz_, vl = self._v["x"], self._v["z"], self._v["leg"]
        if self._fresh:
            # the first stride from a reset: the leg placed at once, as the SLIP's apex does
            d.qpos[qh], d.qpos[ql] = control.theta_td, control.r_td
            mj.mj_forward(m, d)
            self._fresh = False
        self._set_stop(self._leg_range[1])
        self._servo("hip", control.theta_td, s.hip_omega)
        self._servo("leg", control.r_td, s.leg_omega)
        self._spring(0.0)
        phase, x_toe = _DESCENT, None
        ts, xs, ys, ph = [], [], [], []
        t0, steps = float(d.time), int(math.ceil(MAX_STRIDE_TIME / s.timestep))
        spec = mj.mjtState.mjSTATE_INTEGRATION
        saved = np.empty(mj.mj_stateSize(m, spec))
        spring = self._spring

        prev = (float(d.qpos[qx]), float(d.qpos[qz]), float(d.qvel[vx_]), float(d.qvel[vz_]))
        r0, rd0, h0 = float(d.qpos[ql]), 0.0, math.inf
        status, message = None, ""
        for _ in range(steps):
            mj.mj_getState(m, d, saved, spec)
            mj.mj_step(m, d)
            x, y = float(d.qpos[qx]), float(d.qpos[qz])
            th, r, rd = float(d.qpos[qh]), float(d.qpos[ql]), float(d.qvel[vl])
            if phase == _DESCENT:
                foot_x, foot_y = x + r * math.sin(th), y - r * math.cos(th)
                h = foot_y - self.terrain.height_at(foot_x)
                touched, _, up = self._contacts()
                if not math.isfinite(h) and foot_y < self._lowest:
                    status, message = Status.HOLE, f"the foot came down beyond the terrain at x = {foot_x:.4g}"
                    break
                if self._into_hole(foot_x, foot_y):
                    # below a hole's rim: gone into it (as the exact simulator's covered terrain);
                    # a hole's floor, lower than its rim, is never reached before
                    status, message = Status.HOLE, f"the foot came down on a hole at x = {foot_x:.4g}"
                    break
                if touched is not None or h <= 0.0 < h0:
                    if touched is not None and up < _WALL_NORMAL:
                        status, message = Status.TOE_WALL, f"the foot met a wall at x = {foot_x:.4g}"
                        break
                    # touchdown within this step: the spring pushes the body over the share of
                    # the step after it. On the body alone: the foot's contact is not yet in
                    # MuJoCo's constraints at the step's start, and a preload on its small mass
                    # would drive it into the ground
                    a = h0 / (h0 - h) if math.isfinite(h0) and h0 > h else 0.0
                    self._servo("hip", th, 0.0)
                    self._servo("leg", r, 0.0)
                    mj.mj_setState(m, d, saved, spec)
                    th_, r_ = float(d.qpos[qh]), float(d.qpos[ql])
                    push = (1.0 - a) * control.k_c * (P.l0 - r_)
                    d.xfrc_applied[self._body, 0] = -push * math.sin(th_)
                    d.xfrc_applied[self._body, 2] = push * math.cos(th_)
                    mj.mj_step(m, d)
                    d.xfrc_applied[self._body, :] = 0.0
                    spring(control.k_c)
                    phase, x_toe = _COMPRESSION, foot_x
                    self._pin_toe(True)
                h0 = h
            elif phase == _COMPRESSION:
                if rd >= 0.0 > rd0:
                    # the bottom within this step: each stiffness over its share
                    a = rd0 / (rd0 - rd) if rd0 < rd else 1.0
                    mj.mj_setState(m, d, saved, spec)
                    spring(a * control.k_c + (1 - a) * control.k_d)
                    mj.mj_step(m, d)
                    phase = _DECOMPRESSION
                    self._set_stop(max(control.r_lo, float(d.qpos[ql])))
                spring(control.k_c if phase == _COMPRESSION else control.k_d)
            elif phase == _DECOMPRESSION:
                if r >= control.r_lo:
                    # the leg reaches its stop within this step: the spring pushes until then,
                    # then the latched leg lifts the foot (held at r_lo by its servo)
                    a = (control.r_lo - r0) / (r - r0) if r > r0 else 1.0
                    mj.mj_setState(m, d, saved, spec)
                    self._pin_toe(False)  # after the state, which holds the pin's switch
                    spring(a * control.k_d)
                    mj.mj_step(m, d)
                    spring(0.0)
                    self._servo("leg", control.r_lo, s.leg_omega)
                    self._servo("hip", float(d.qpos[qh]), s.hip_omega)
                    phase = _ASCENT
                elif rd < 0.0 and float(d.qvel[vz_]) < 0.0:
                    status, message = Status.NO_LIFTOFF, "the leg shrank again before reaching r_lo"
                    break
                else:
                    spring(control.k_d)
            x, y, vx, vy = float(d.qpos[qx]), float(d.qpos[qz]), float(d.qvel[vx_]), float(d.qvel[vz_])
            th, r, rd = float(d.qpos[qh]), float(d.qpos[ql]), float(d.qvel[vl])
            if self.record:
                ts.append(float(d.time) - t0)
                xs.append(x)
                ys.append(y)
                ph.append(phase)
            if phase in (_COMPRESSION, _DECOMPRESSION) and abs(th) >= math.pi / 2:
                status, message = Status.FALL, "the leg turned past the horizontal in stance"
                break
            if self._contacts()[1]:
                status, message = Status.BODY_COLLISION, "the body touched the ground"
                break
            if phase == _ASCENT and vy <= 0.0 < prev[3]:
                # the apex between the last two steps: the vertical speed's zero, interpolated
                # (a contact of the rising foot, the latch's rebound, is simulated, not a landing)
                a = prev[3] / (prev[3] - vy)
                apex = Apex.computed(prev[0] + a * (x - prev[0]),
                                     prev[1] + a * (y - prev[1]) + 0.5 * a * (1 - a) * (prev[3] - vy) * s.timestep,
                                     prev[2] + a * (vx - prev[2]))
                ground = self.terrain.height_at(apex.x)
                if not (math.isfinite(ground) and apex.y - ground >= P.l0):
                    status, message = Status.LOW_APEX, (f"the apex at y = {apex.y:.4g} is under the leg's "
                                                        f"clearance over the ground at {ground:.4g}")
                    break
                self.apex = apex
                return PlantStride("ok", apex, "", x_toe, self._trajectory(ts, xs, ys, ph))
            prev, r0, rd0 = (x, y, vx, vy), r, rd
        else:
            status, message = ((Status.NO_LIFTOFF, "no liftoff within the stride's time bound")
                               if phase in (_COMPRESSION, _DECOMPRESSION) else
                               (Status.LOW_APEX, "no apex within the stride's time bound"))
        self.apex = None
        self._pin_toe(False)
        assert status is not None
        return PlantStride(status.value, None, message, x_toe, self._trajectory(ts, xs, ys, ph))

    def _spring(self, k: float) -> None:
        """The leg's spring: ``k (l0 - r)`` along the leg [N/m] (0: off), as MuJoCo's joint
        stiffness, so that the integrator evaluates it with the state (every stage of RK4)."""
        self.model.jnt_stiffness[self._leg_joint] = k

    def _pin_toe(self, on: bool) -> None:
        """Pin the foot's centre where it is now (on) or let it go."""
        if on:
            self.model.eq_data[self._pin, 0:3] = 0.0
            self.model.eq_data[self._pin, 3:6] = self.data.xpos[self._foot_body]
        self.data.eq_active[self._pin] = int(on)

    def _into_hole(self, x: float, y: float) -> bool:
        """Whether the foot's centre at ``(x, y)`` is over a hole and below its rim."""
        i = self.terrain.segment_index(x)
        return i is not None and not self.terrain.segments[i].foothold and y <= self._cover.segments[i].height

    def _trajectory(self, ts: list, xs: list, ys: list, ph: list) -> Trajectory | None:
        return Trajectory(np.array(ts), np.array(xs), np.array(ys), np.array(ph, dtype=int)) if self.record else None
