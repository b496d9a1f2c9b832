"""The MuJoCo hopper's model: its settings (``HopperSettings``) and the MJCF they make
(``hopper_xml``), the ground included (``terrain_geoms``: a slipopt terrain as boxes).

The hopper is planar (the x-z plane; MuJoCo's z is slipopt's y): a body of the SLIP's mass ``m``
on two slide joints (x, z), a hip hinge, a prismatic leg (its length ``r`` from the hip to the
foot's centre) and a foot on a free pivot (a hinge, so that the foot does not roll in stance
as the leg turns over it: the SLIP's toe is a point). The ground is lowered by the foot's radius,
so that the foot's centre, where the leg pivots, is the SLIP's toe on the ground. The leg's mass ``m_leg`` sits at the
foot (``foot_share``) and at the hip end of the sliding leg (the rest). The spring, the hip servo
and the leg-length stop are set by ``MujocoHopper`` at run time; the model holds the geometry,
the masses, the contact and the joint limit's stiffness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ..quantities import Params, check_leg_mass
from ..terrain import Terrain

__all__ = ["HopperSettings", "hopper_xml", "terrain_geoms", "reference_xml", "DEPTH", "REFERENCE"]

#: how far below the lowest ground the boxes of the terrain reach [m]
DEPTH = 2.0
#: where a terrain without an end is cut [m]
_FAR = 1000.0
#: the shipped reference model: the default hopper on flat ground (``reference_xml``)
REFERENCE = "hopper.xml"


@dataclass(frozen=True)
class HopperSettings:
    """The MuJoCo hopper's settings.

    Attributes
    ----------
    leg_mass : float
        The leg's mass as a share of the body's, the SLIP's ``params.m`` (0.01: 1 %).
    foot_share : float
        The share of the leg's mass at the foot (the rest at the hip end of the sliding leg).
    foot_radius : float
        The foot's sphere [m] (the ground is lowered by it: its centre is the toe).
    timestep : float
        MuJoCo's step [s].
    solref, solimp : tuple
        The MuJoCo parameters of the foot-ground contact, the toe's pin and the leg's stop
        (stiff by default: a 0.4 ms time constant, critically damped; impedance 0.9999, MuJoCo's
        largest: a constraint then gives way by 1e-4 of what its unconstrained acceleration
        would move it, 0.03 mm under a 200 N preload on a 0.1 g foot).
    hip_omega, leg_omega : float
        The flight servos' bandwidths [rad/s] (critically damped): the hip's places the leg at
        ``theta_td`` during the descent, the leg's holds its length at ``r_td``; their gains
        are the leg's inertia times ``omega**2`` and ``2 omega``.
    """

    leg_mass: float = 0.01
    foot_share: float = 1.0
    foot_radius: float = 0.005
    timestep: float = 1e-4
    solref: tuple = (0.0004, 1.0)
    solimp: tuple = (0.9999, 0.9999, 0.001, 0.5, 2.0)
    hip_omega: float = 60.0
    leg_omega: float = 100.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            for x in (v if isinstance(v, tuple) else (v,)):
                if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                    raise ValueError(f"{f.name} must be finite numbers, got {v!r}")
        check_leg_mass(self.leg_mass, zero=False)
        if not 0.0 <= self.foot_share <= 1.0:
            raise ValueError(f"foot_share must be in [0, 1], got {self.foot_share!r}")
        if not 0.0 < self.foot_radius <= 0.05:
            raise ValueError(f"foot_radius must be in (0, 0.05] m, got {self.foot_radius!r}")
        if not 0.0 < self.timestep <= 1e-3:
            raise ValueError(f"timestep must be in (0, 1e-3] s, got {self.timestep!r}")
        if self.solref[0] < 2 * self.timestep:
            raise ValueError(f"solref's time constant {self.solref[0]:g} s must be at least twice "
                             f"the timestep ({self.timestep:g} s): MuJoCo's constraints are unstable below")
        for name in ("hip_omega", "leg_omega"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")


def _f(x: float) -> str:
    return repr(float(x))


def terrain_geoms(terrain: Terrain, settings: HopperSettings) -> list[str]:
    """The ground of ``terrain`` as MJCF boxes, one per segment: its top at the segment's height
    less the foot's radius, its bottom ``DEPTH`` below the lowest one, so that a higher segment's sides are walls and a
    hole's floor is its height (a hole's segment is named ``hole``: a foot that lands there is
    a fall into it). A terrain's open ends are cut at 1 km."""
    segs, rho = terrain.segments, settings.foot_radius
    bottom = min(s.height for s in segs) - DEPTH
    out = []
    for i, s in enumerate(segs):
        x0, x1 = max(s.x0, -_FAR), min(s.x1, _FAR)
        if not x1 > x0:
            continue
        half_z = (s.height - rho - bottom) / 2
        kind, colour = ("ground", "0.6 0.6 0.55 1") if s.foothold else ("hole", "0.3 0.2 0.2 1")
        out.append(f'<geom name="{kind}{i}" type="box" pos="{_f((x0 + x1) / 2)} 0 {_f(bottom + half_z)}" '
                   f'size="{_f((x1 - x0) / 2)} 1 {_f(half_z)}" contype="1" conaffinity="3" rgba="{colour}"/>')
    return out


def hopper_xml(params: Params, settings: HopperSettings, terrain: Terrain | None = None) -> str:
    """The MJCF of the hopper with ``params`` (the total mass ``m``, ``l0``, ``g``) and
    ``settings`` on ``terrain`` (flat at 0 by default). The joints: ``x``, ``z`` (the body's
    position), ``hip`` (the leg angle theta from the vertical, positive with the foot ahead:
    slipopt's convention), ``leg`` (the leg length r [m]), ``ankle`` (the foot's free pivot)."""
    terrain = Terrain.load(terrain)
    s = settings
    m_leg = s.leg_mass * params.m
    m_body = params.m
    m_foot = max(m_leg * s.foot_share, 1e-9 * params.m)
    m_slider = max(m_leg - m_foot, 1e-9 * params.m)
    rho = s.foot_radius
    tiny = 1e-9 * params.m  # the inertia of point masses: MuJoCo needs some on a moving body
    lo, hi = 0.05 * params.l0, 1.5 * params.l0
    # the contact, the leg's stop and the toe's pin share one stiffness
    ref, imp = f"{_f(s.solref[0])} {_f(s.solref[1])}", " ".join(_f(v) for v in s.solimp)
    contact = f'solref="{ref}" solimp="{imp}"'
    point = f'diaginertia="{_f(tiny)} {_f(tiny)} {_f(tiny)}"'
    ground = "\n    ".join(terrain_geoms(terrain, s))
    return f"""<mujoco model="slipopt_hopper">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{_f(s.timestep)}" gravity="0 0 {_f(-params.g)}" integrator="RK4">
    <flag energy="enable"/>
  </option>
  <default>
    <geom contype="1" conaffinity="1" condim="1" {contact}/>
  </default>
  <worldbody>
    {ground}
    <body name="body" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="z" type="slide" axis="0 0 1" limited="false"/>
      <inertial pos="0 0 0" mass="{_f(m_body)}" {point}/>
      <!-- the body touches the ground only where the SLIP's point body would: a small sphere -->
      <geom name="torso" type="sphere" size="{_f(rho)}" contype="2" conaffinity="0" rgba="0.2 0.4 0.8 1"/>
      <body name="thigh">
        <joint name="hip" type="hinge" axis="0 -1 0" limited="false"/>
        <inertial pos="0 0 0" mass="{_f(tiny)}" {point}/>
        <body name="shank">
          <joint name="leg" type="slide" axis="0 0 -1" range="{_f(lo)} {_f(hi)}" limited="true"
                 stiffness="0" springref="{_f(params.l0)}"
                 solreflimit="{ref}" solimplimit="{imp}"/>
          <inertial pos="0 0 0" mass="{_f(m_slider)}" {point}/>
          <body name="foot">
            <joint name="ankle" type="hinge" axis="0 -1 0" limited="false"/>
            <inertial pos="0 0 0" mass="{_f(m_foot)}" {point}/>
            <!-- frictionless: the pin holds the toe in stance, and a normal force through the
                 foot's centre puts no torque on the leg -->
            <geom name="foot" type="sphere" size="{_f(rho)}" condim="1" rgba="0.8 0.3 0.2 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <!-- the toe pinned where it lands, from touchdown to liftoff (the SLIP's toe does not slip;
         MuJoCo's soft friction creeps by about a millimetre over a stance) -->
    <connect name="toe" body1="foot" body2="world" anchor="0 0 0" active="false"
             {contact}/>
  </equality>
  <actuator>
    <position name="hip_servo" joint="hip" kp="0" kv="0"/>
    <position name="leg_servo" joint="leg" kp="0" kv="0"/>
  </actuator>
</mujoco>
"""


def reference_xml() -> str:
    """The reference model shipped as ``problems/plants/hopper.xml``: the default settings and
    parameters on flat ground (a test holds the shipped file to this; to write it again,
    ``Path("problems/plants/hopper.xml").write_text(reference_xml())``)."""
    return hopper_xml(Params(), HopperSettings())
