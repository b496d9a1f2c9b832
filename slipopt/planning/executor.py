"""Executors: the reactive one (section 6.2.2: at every apex, the prioritised inclusion test
and the chosen policy's deadbeat step to its goal point) and the open-loop replay of the
controls planned for the ideal model, for comparison; and the ball hopper's true flight over
the actual ground, which both run on.

A run ends ``reached`` at an apex within the families' ``tolerance`` of the goal; ``crashed``
into a ``wall`` (a vertical face, or a lift-off point inside the ground), into a ``hole`` (a
non-foothold, or past the ends of the ground) or with ``no_liftoff``; ``stuck`` when the
apex is ``out_of_every_domain``, at the ``step_limit``, or (open loop) at the
``end_of_plan`` (``plan_<reason>`` when the plan itself fell short). Failures are results,
never exceptions.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..dynamics import flight
from ..layouts import APEX, BALL_CONTROL
from ..model import Params
from ..symbolic import evaluate
from ..terrain import QuadraticPath, Terrain
from . import ball
from .geometry import raised
from .graph import Order
from .policies import PolicySet

__all__ = ["Disturbance", "Flight", "Run", "BallWorld", "run_reactive", "run_open_loop"]

#: longest fall looked at [s]: 5 s falls 123 m, past any ground of a terrain file
_T_MAX = 5.0


@dataclass(frozen=True)
class Disturbance:
    """What the real world adds to the planner's model: a constant horizontal ``wind`` [N]
    (section 6.2.2) and zero-mean Gaussian apex measurement ``noise`` (std of ``x, y, vx``
    [m, m, m/s]) drawn from ``seed``."""

    wind: float = 0.0
    noise: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class Flight:
    """One stride from an apex: the touchdown, the lift-off and the next apex (``APEX``),
    or a crash. ``path`` holds the body's positions for figures ``(n, 2)``."""

    status: str
    reason: str
    x_td: float = math.nan
    y_td: float = math.nan
    x_lo: float = math.nan
    apex: np.ndarray | None = None
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


@dataclass(frozen=True)
class Run:
    """A run: ``status`` (``reached``, ``crashed``, ``stuck``) and its ``reason``; the apexes
    from the start (``(n, 3)``, ``APEX``), the touchdown ``footholds`` [m], the policies
    applied, the controls (``BALL_CONTROL``), the body's path, and the decision times [s]."""

    status: str
    reason: str
    apexes: np.ndarray
    footholds: list
    policies: list
    controls: np.ndarray
    path: np.ndarray
    decision_times: list
    plan_time_s: float = 0.0

    @property
    def steps(self) -> int:
        return len(self.footholds)

    def to_json(self) -> dict:
        """The ``--json`` object of ``slipopt plan``."""
        return {"status": self.status, "reason": self.reason,
                "apexes": [dict(zip(APEX.fields, map(float, a), strict=True)) for a in self.apexes],
                "footholds": [float(x) for x in self.footholds], "policies": list(self.policies),
                "steps": self.steps, "plan_time_s": float(self.plan_time_s),
                "mean_decision_time_s": (float(np.mean(self.decision_times))
                                         if self.decision_times else 0.0)}


class BallWorld:
    """The ball hopper's true motion over the actual ground, with the wind (section 6.2.1):
    ballistic flight until the body meets the virtual ground (``l0`` above the terrain), the
    bounce of eq. 6.3, and the rise to the next apex."""

    def __init__(self, terrain: Terrain, params: Params | None = None,
                 wind: float | None = None):
        self.terrain = Terrain.load(terrain)
        self.params = params or Params()
        self.wind = self.params.f_wind if wind is None else float(wind)
        self.virtual = raised(self.terrain, self.params.l0)

    def _pr(self):
        p = self.params
        return dict(m=p.m, g=p.g, f_wind=self.wind)

    def _path(self, x, y, vx, vy) -> QuadraticPath:
        return flight.flight_path(x, y, vx, vy, self.params.m, self.params.g, self.wind)

    @staticmethod
    def _trace(path: QuadraticPath, t_end: float, n: int = 24) -> np.ndarray:
        return np.array([path.at(t) for t in np.linspace(0.0, t_end, n)])

    def stride(self, apex, u) -> Flight:
        """One stride from ``apex`` with the control ``u`` (``BALL_CONTROL``)."""
        a = APEX.unpack(np.asarray(apex, dtype=float))
        c = BALL_CONTROL.unpack(np.asarray(u, dtype=float))
        down = self._path(a["x"], a["y"], a["vx"], 0.0)
        hit = self.virtual.first_entry(down, _T_MAX)
        if hit is None:
            return Flight("crashed", "hole", path=self._trace(down, 1.0))
        fall = self._trace(down, hit.t)
        if hit.face == "wall":
            return Flight("crashed", "wall", path=fall)
        if hit.segment is None or not self.virtual.segments[hit.segment].foothold:
            return Flight("crashed", "hole", path=fall)
        td = evaluate(flight.ballistic(), x0=a["x"], y0=a["y"], vx0=a["vx"], vy0=0.0, t=hit.t,
                      **self._pr())
        # on the surface exactly: a root's rounding below it would read as inside the ground
        y_td = self.virtual.segments[hit.segment].height
        lo = evaluate(ball.stance(), x_td=hit.x, y_td=y_td, vx_td=td["vx"], vy_td=td["vy"],
                      dx=c["dx"], theta=c["theta"], k=c["k"])
        if not lo["vy_lo"] > 0:
            return Flight("crashed", "no_liftoff", hit.x, y_td, path=fall)
        if self.virtual.is_solid(lo["x_lo"], lo["y_lo"]):
            return Flight("crashed", "wall", hit.x, y_td, lo["x_lo"], path=fall)
        up = self._path(lo["x_lo"], lo["y_lo"], lo["vx_lo"], lo["vy_lo"])
        ap = evaluate(flight.liftoff_to_apex(), x=lo["x_lo"], y=lo["y_lo"], vx=lo["vx_lo"],
                      vy=lo["vy_lo"], **self._pr())
        bump = self.virtual.first_entry(up, ap["t_rise"])
        if bump is not None:
            return Flight("crashed", "wall", hit.x, y_td, lo["x_lo"],
                          path=np.vstack([fall, self._trace(up, bump.t)]))
        nxt = APEX.pack(x=ap["x_apex"], y=ap["y_apex"], vx=ap["vx_apex"])
        return Flight("ok", "", hit.x, y_td, lo["x_lo"], nxt,
                      np.vstack([fall, self._trace(up, ap["t_rise"])]))


def _near(apex, goal, tol) -> bool:
    return bool(np.all(np.abs(np.asarray(apex) - np.asarray(goal)) <= np.asarray(tol)))


def _check_start(world: BallWorld, start) -> np.ndarray:
    s = np.asarray(start, dtype=float).reshape(-1)
    if s.size != APEX.size or not np.isfinite(s).all():
        raise ValueError(f"start must be three finite numbers x, y, vx; got {s.tolist()}")
    a = APEX.unpack(s)
    if world.virtual.is_solid(a["x"], a["y"]):
        raise ValueError(f"start {dict(zip(APEX.fields, s.tolist(), strict=True))} is less than l0 above "
                         f"the ground under it")
    return s


def run_reactive(order: Order, policies: PolicySet, world: BallWorld, start,
                 disturbance: Disturbance = Disturbance(), max_steps: int | None = None) -> Run:
    """The reactive controller of section 6.2.2 from the apex ``start``: at every apex (as
    measured, with the disturbance's noise), the first policy of ``order`` whose domain holds
    it runs its deadbeat step to its goal point; the world moves the ball."""
    fam = policies.families
    max_steps = fam.max_steps if max_steps is None else max_steps
    rng = np.random.default_rng(disturbance.seed)
    apex = _check_start(world, start)
    apexes, path = [apex], [np.zeros((0, 2))]
    feet: list[float] = []
    names: list[str] = []
    us: list[np.ndarray] = []
    times: list[float] = []

    def done(status, reason):
        return Run(status, reason, np.array(apexes), feet, names,
                   np.array(us).reshape(-1, BALL_CONTROL.size), np.vstack(path), times,
                   order.plan_time_s)

    while True:
        if _near(apex, order.global_goal, fam.tolerance):
            return done("reached", "goal")
        if len(feet) >= max_steps:
            return done("stuck", "step_limit")
        t0 = time.perf_counter()
        seen = apex + (rng.normal(0.0, disturbance.noise, APEX.size) if disturbance.noise else 0.0)
        members = policies.domain(seen[None, :], depth=False).policy
        r = order.choose(members)
        if r < 0:
            times.append(time.perf_counter() - t0)
            return done("stuck", "out_of_every_domain")
        p = int(order.policy[r])
        ctl = policies.control(seen[None, :], order.goal[r][None, :], np.array([p]))
        u = ctl["u"][0]
        times.append(time.perf_counter() - t0)
        f = world.stride(apex, u)
        names.append(policies.names[p])
        us.append(u)
        path.append(f.path)
        if f.status != "ok":
            if math.isfinite(f.x_td):
                feet.append(f.x_td)
            return done(f.status, f.reason)
        feet.append(f.x_td)
        assert f.apex is not None  # a stride that ends ok has its next apex
        apex = f.apex
        apexes.append(apex)


def run_open_loop(order: Order, policies: PolicySet, world: BallWorld, start,
                  max_steps: int | None = None) -> Run:
    """Replays in ``world`` the controls the reactive controller chooses in the planner's own
    model (its ground, no wind, no noise) from ``start``: a plan made once, run blind."""
    ideal = type(world)(policies.terrain, policies.params)
    planned = run_reactive(order, policies, ideal, start, max_steps=max_steps)
    apex = _check_start(world, start)
    apexes, path = [apex], [np.zeros((0, 2))]
    feet: list[float] = []

    def done(status, reason, n):
        return Run(status, reason, np.array(apexes), feet, planned.policies[:n],
                   planned.controls[:n], np.vstack(path), [], order.plan_time_s)

    for n, u in enumerate(planned.controls, 1):
        f = world.stride(apex, u)
        path.append(f.path)
        if math.isfinite(f.x_td):
            feet.append(f.x_td)
        if f.status != "ok":
            return done(f.status, f.reason, n)
        assert f.apex is not None  # a stride that ends ok has its next apex
        apex = f.apex
        apexes.append(apex)
    if _near(apex, order.global_goal, policies.families.tolerance):
        return done("reached", "goal", len(planned.controls))
    # the controls ran out short of the goal; a plan that did not reach it says why
    reason = "end_of_plan" if planned.status == "reached" else f"plan_{planned.reason}"
    return done("stuck", reason, len(planned.controls))
