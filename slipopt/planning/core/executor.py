"""Executors for any hopper: the reactive one (section 6.2.2: at every apex, the prioritised
inclusion test and the chosen policy's deadbeat step to its goal point) and the open-loop
replay of the controls planned in the policies' own model, for comparison. Both take a
``PolicySet`` and a ``World`` (``protocols``) and nothing of a particular hopper.

A run ends ``reached`` at an apex within the settings' ``tolerance`` of the goal; ``crashed``
as the world says (the ball: into a ``wall``, a ``hole`` or with ``no_liftoff``); ``stuck``
when the apex is ``out_of_every_domain``, when no policy whose domain holds it has a valid
control (``no_valid_control``), at the ``step_limit``, or (open loop) at the ``end_of_plan``
(``plan_<reason>`` when the plan itself fell short). Failures are results, never exceptions.

A control that is not valid (``Controls.ok`` false: outside the policy's ``U``, or a
numerical solve that failed) is never applied: the reactive executor falls back to the next
policy of the order whose domain holds the state, and the run records each fallback.

A state in no ordered domain is given one more chance when the policy set can recover
(``RecoveringPolicySet.recover``, the SLIP's): a step its own model confirms ends at the goal
or inside an ordered domain is taken instead of giving up, and recorded (``Run.recoveries``);
at most ``MAX_RECOVERIES`` in a row, so a run that keeps falling out still ends. A lookahead's
stride towards the goal (``Recovery.policy`` ``LOOKAHEAD``, the SLIP's last resort: no domain to
aim into) ends that row, since it may take many before a domain holds the state: at most
``MAX_LOOKAHEADS`` in a run.

A state the order lost that no recovery brings back but the order's outer tier holds (a goal
missed by a stride onto a cell mapped wrong) is given to the outer tier, through the turns,
until the order holds it again: the last resort, after the recovery. A policy set that learns
the ground (``LearningPolicySet``, the SLIP's) is asked after every stride what the stride
showed, and the run goes on over the ground it learned (``Run.grounds``): the next try over a
cell mapped wrong is solved over its height.

A stop goal (speed 0, ``protocols.is_stop``) is held: the run is ``reached`` once the goal has
been within the tolerance at ``hold`` more apexes in a row after the first, hopping in place
(``stuck``, ``not_held`` when an apex of the hold leaves it). A policy set that stops in two
strides (``StoppingPolicySet``, the SLIP's) is asked for its last stance first, near the goal
and through the hold; its strides are listed as ``"stop"``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ...layouts import APEX
from ...quantities import Apex
from .graph import Order
from .protocols import LOOKAHEAD, ModelledPolicySet, PolicySet, World, is_stop

__all__ = ["Disturbance", "Fallback", "RecoveryStep", "GroundSeen", "Run", "run_reactive", "run_open_loop",
           "MAX_RECOVERIES", "MAX_LOOKAHEADS", "HOLD"]

#: recovery steps in a row before a run is ``stuck`` (``out_of_every_domain``), and lookahead
#: strides in a run. A turn is two (to rest, then a launch), and a stride to rest that a wrong
#: map or a wind left centimetres per second from rest takes one more
MAX_RECOVERIES = 3
MAX_LOOKAHEADS = 20
#: strides a stop goal is held by default, hopping in place (``slipopt plan --hold``)
HOLD = 3


@dataclass(frozen=True)
class Disturbance:
    """What the real world adds to the planner's model beside its ground: zero-mean Gaussian
    apex measurement ``noise`` (std of ``x, y, vx`` [m, m, m/s]) drawn from ``seed``, and the
    ``wind`` [N] the world was built with (recorded here for the run's report)."""

    wind: float = 0.0
    noise: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class Fallback:
    """A decision where the first policy of the order whose domain held the state had no
    valid control: at stride ``step`` (0 = from the start), ``policy`` (its name) was passed
    over for ``instead`` (the name of the policy applied, or ``""`` when none was valid)."""

    step: int
    policy: str
    instead: str


@dataclass(frozen=True)
class RecoveryStep:
    """A stride taken from a state in no ordered domain (``RecoveringPolicySet.recover``): at
    stride ``step`` (0 = from the start), aimed into the domain of ``into`` (a policy's
    name), at the global goal itself (``"goal"``), to rest (``"rest"``: the first stride
    of a turn, from where the next recovery sets off towards the goal), or a lookahead's first
    stride towards the goal (``"lookahead"``)."""

    step: int
    into: str


@dataclass(frozen=True)
class GroundSeen:
    """A cell's height learned from a stride (``LearningPolicySet.learned``): the stride
    ``step`` (0 = from the start), its toe down at ``x_td`` [m] on ground at ``height`` [m]
    where the map said ``mapped`` [m]."""

    step: int
    x_td: float
    mapped: float
    height: float


#: the name a recovery stride is listed under in ``Run.policies``
RECOVERY = "recovery"
#: ``RecoveryStep.into`` of a recovery aimed at the global goal itself
GOAL = "goal"
#: ``RecoveryStep.into`` of a recovery to rest (``Recovery.policy`` -2: a turn's first stride)
REST = "rest"
#: ``RecoveryStep.into`` of a lookahead's stride (``Recovery.policy`` ``LOOKAHEAD``)
AHEAD = "lookahead"
#: the name a stop's last stance, and each stride of the hold, is listed under
STOP = "stop"
#: ``RecoveryStep.into`` of a recovery by its ``Recovery.policy`` when that names no policy
_INTO = {-1: GOAL, -2: REST, LOOKAHEAD: AHEAD}


@dataclass(frozen=True)
class Run:
    """A run: ``status`` (``reached``, ``crashed``, ``stuck``) and its ``reason``; the apexes
    from the start (``(n, 3)``, ``APEX``), the touchdown ``footholds`` [m], the policies
    applied (names), the controls (``(m, width)`` in ``control_fields``), the body's path,
    the decision times [s], the ``fallbacks``, the ``recoveries`` (their strides are listed
    as ``"recovery"`` in ``policies``) and the ``targets`` ``(m, 3)`` (``APEX``): the apex each
    stride's control was solved for in the policies' model, its prediction. At a stop goal,
    ``hold`` is the strides asked to hold it and ``held`` those made (0 elsewhere). ``outer``:
    the strides (0 = from the start) decided by the order's outer tier (``Order.outer``: from
    a start in no domain of the order itself until one holds it, through the turns, or from a
    state the order lost and no recovery brings back). ``grounds``: the cells' heights the run
    learned from its strides (``GroundSeen``), solved and flown over from then on."""

    status: str
    reason: str
    apexes: np.ndarray
    footholds: list
    policies: list
    controls: np.ndarray
    path: np.ndarray
    decision_times: list
    plan_time_s: float = 0.0
    control_fields: tuple[str, ...] = ()
    fallbacks: tuple[Fallback, ...] = field(default=())
    hopper: str = ""
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, APEX.size)))
    recoveries: tuple[RecoveryStep, ...] = field(default=())
    hold: int = 0
    held: int = 0
    outer: tuple[int, ...] = field(default=())
    grounds: tuple[GroundSeen, ...] = field(default=())

    @property
    def steps(self) -> int:
        return len(self.footholds)

    @property
    def prediction_errors(self) -> np.ndarray:
        """``(k, 3)``: each stride's apex minus its target (``APEX`` [m, m, m/s]), over the
        strides that reached an apex: the model's error (the map's, the ground's, the wind's)
        the reactive layer absorbs."""
        k = min(len(self.apexes) - 1, len(self.targets))
        return np.asarray(self.apexes[1:k + 1] - self.targets[:k])

    @property
    def start(self) -> Apex:
        first, *_ = self.apexes
        return Apex.from_array(first)

    @property
    def end(self) -> Apex:
        """The last apex the run reached."""
        *_, last = self.apexes
        return Apex.from_array(last)

    def to_json(self) -> dict:
        """The ``--json`` object of ``slipopt plan``."""
        return {"status": self.status, "reason": self.reason, "hopper": self.hopper,
                "apexes": [dict(zip(APEX.fields, map(float, a), strict=True)) for a in self.apexes],
                "footholds": [float(x) for x in self.footholds], "policies": list(self.policies),
                "controls": [dict(zip(self.control_fields, map(float, u), strict=True))
                             for u in self.controls],
                "fallbacks": [{"step": f.step, "policy": f.policy, "instead": f.instead}
                              for f in self.fallbacks],
                "recoveries": [{"step": r.step, "into": r.into} for r in self.recoveries],
                "outer": list(self.outer),
                "grounds": [{"step": g.step, "x_td": g.x_td, "mapped": g.mapped, "height": g.height}
                            for g in self.grounds],
                "hold": self.hold, "held": self.held,
                "targets": [dict(zip(APEX.fields, map(float, a), strict=True)) for a in self.targets],
                "steps": self.steps, "plan_time_s": float(self.plan_time_s),
                "mean_decision_time_s": (float(np.mean(self.decision_times))
                                         if self.decision_times else 0.0)}


def _near(apex: np.ndarray, goal: np.ndarray, tol: tuple[float, float, float]) -> bool:
    return bool(np.all(np.abs(np.asarray(apex) - np.asarray(goal)) <= np.asarray(tol)))


def run_reactive(order: Order, policies: PolicySet, world: World, start: object,
                 disturbance: Disturbance = Disturbance(), max_steps: int | None = None,
                 hopper: str = "", recover: bool = True, hold: int = HOLD, learn: bool = True) -> Run:
    """The reactive controller of section 6.2.2 from the apex ``start`` (an ``Apex`` or three
    numbers): at every apex (as measured, with the disturbance's noise), the first policy of
    ``order`` whose domain holds it and whose control is valid runs its deadbeat step to its
    goal point; the world moves the hopper. From a start in no domain of ``order``, its outer
    tier (``Order.outer``, through the turns) decides the same way until the order's domains
    hold the state. ``recover``: a state in no ordered domain is given the policy set's
    recovery step, when it has one (false: the run is stuck there, the ablation). ``hold``:
    the strides a stop goal is held after it is reached (module docstring; ignored at a
    running goal). ``learn``: the ground each stride showed is learned, when the policy set can
    (``LearningPolicySet``; false: the map alone, the ablation)."""
    if isinstance(hold, bool) or not isinstance(hold, int) or hold < 0:
        raise ValueError(f"hold must be a whole number of strides, at least 0; got {hold!r}")
    st = policies.settings
    max_steps = st.max_steps if max_steps is None else max_steps
    rng = np.random.default_rng(disturbance.seed)
    apex = world.check_start(start)
    width = policies.control_layout.size
    apexes, path = [apex], [np.zeros((0, 2))]
    feet: list[float] = []
    names: list[str] = []
    us: list[np.ndarray] = []
    times: list[float] = []
    falls: list[Fallback] = []
    aims: list[np.ndarray] = []
    seens: list[np.ndarray] = []  # each apex as measured
    recs: list[RecoveryStep] = []
    outers: list[int] = []
    grounds: list[GroundSeen] = []
    stop = is_stop(order.global_goal)
    hold = hold if stop else 0
    in_a_row = looked = 0
    entered = False  # whether the order's own domains have held the state yet
    held = -1  # the apexes within the tolerance since the goal was reached (-1: not yet)

    def done(status: str, reason: str) -> Run:
        return Run(status, reason, np.array(apexes), feet, names,
                   np.array(us).reshape(-1, width), np.vstack(path), times,
                   order.plan_time_s, policies.control_layout.fields, tuple(falls), hopper,
                   np.array(aims).reshape(-1, APEX.size), tuple(recs), hold, max(held, 0), tuple(outers),
                   tuple(grounds))

    while True:
        if _near(apex, order.global_goal, st.tolerance):
            held += 1
            if held >= hold:
                return done("reached", "goal")
        elif held >= 0:
            return done("stuck", "not_held")
        if held < 0 and len(feet) >= max_steps:  # the hold's strides are bounded by hold
            return done("stuck", "step_limit")
        t0 = time.perf_counter()
        seen = apex + (rng.normal(0.0, disturbance.noise, APEX.size) if disturbance.noise else 0.0)
        # the last stride as measured: what the world added to it, the finish's to learn from
        before = (seens[-1], us[-1]) if us else None
        learned = getattr(policies, "learned", None) if learn else None
        if learned is not None and before is not None:
            # the ground under the last stride's toe, as the stride showed it: a cell mapped
            # wrong misses every stride onto it the same way (slip.ground)
            policies, mapped, h = learned(before[0], before[1], seen, feet[-1])
            if h is not None:
                grounds.append(GroundSeen(len(feet) - 1, feet[-1], mapped, h))
        recovery = getattr(policies, "recover", None) if recover else None
        finish = getattr(policies, "finish", None) if stop else None
        last = finish(seen, order.global_goal, before) if finish is not None else None
        seens.append(seen)
        members = policies.domain(seen[None, :], depth=False).policy if last is None else np.zeros(0, int)
        ranks = order.ranks(members)
        # from a start in no domain of the order, its outer tier (through the turns) until the
        # order holds the state; after that a state knocked out is the recovery's, which aims
        # back into the order's domains (a turn's thin targets do not stand a wind: docs)
        entered = entered or ranks.size > 0
        tier = order if entered or order.outer is None else order.outer
        ranks = tier.ranks(members) if tier is not order else ranks
        rec = None
        if last is None and ranks.size == 0:
            ask = recovery if in_a_row < MAX_RECOVERIES else None
            # aimed into the order's domains first, then into those only its outer tier holds
            rec = ask(seen, _into(order, tier), order.global_goal) if ask is not None else None
            if rec is None and tier is order and order.outer is not None:
                # the last resort, after the recovery: a state the order lost that no stride
                # brings back (a goal missed by a stride onto a cell mapped wrong, say). The
                # outer tier leads again, through the turns, until the order's domains hold
                # the state, from where it is or after a recovery into its domains
                # (docs/planning.md)
                tier, entered = order.outer, False
                ranks = tier.ranks(members)
                if ranks.size == 0 and ask is not None:  # the order's own were tried above
                    rec = ask(seen, _outer_only(order), order.global_goal)
            if rec is not None and rec.policy == LOOKAHEAD:
                # progress towards the goal, not a fall back into the domains: a new row
                looked += 1
                in_a_row = 0
                rec = rec if looked <= MAX_LOOKAHEADS else None
            elif ranks.size == 0:
                in_a_row += 1
            if rec is None and ranks.size == 0:
                times.append(time.perf_counter() - t0)
                return done("stuck", "out_of_every_domain")
        if last is not None:
            times.append(time.perf_counter() - t0)
            names.append(STOP)
            u, aim = last.u, last.target
        elif rec is not None:
            times.append(time.perf_counter() - t0)
            recs.append(RecoveryStep(len(feet), policies.names[rec.policy] if rec.policy >= 0
                                     else _INTO[rec.policy]))
            names.append(RECOVERY)
            u, aim = rec.u, rec.target
        else:
            in_a_row = 0
            if tier is not order:
                outers.append(len(feet))
            u, aim = _decide(tier, policies, seen, ranks, falls, len(feet), names)
            times.append(time.perf_counter() - t0)
            if u is None:
                return done("stuck", "no_valid_control")
        f = world.stride(apex, u)
        us.append(u)
        aims.append(aim)
        path.append(f.path)
        if f.status != "ok":
            if math.isfinite(f.x_td):
                feet.append(f.x_td)
            return done(f.status, f.reason)
        feet.append(f.x_td)
        assert f.apex is not None  # a stride that ends ok has its next apex
        apex = f.apex
        apexes.append(apex)


def _into(order: Order, tier: Order) -> np.ndarray:
    """The policies a recovery aims into, best first: the order's, then (when the outer tier
    leads) those only the outer tier holds."""
    return order.policy if tier is order else np.concatenate([order.policy, _outer_only(order)])


def _outer_only(order: Order) -> np.ndarray:
    """The policies of the order's outer tier that are not in the order, best first."""
    outer = order.outer
    assert outer is not None  # asked only where the order has an outer tier
    return np.asarray(outer.policy[order.rank[outer.policy] >= len(order)])


def _decide(order: Order, policies: PolicySet, seen: np.ndarray, ranks: np.ndarray,
            falls: list[Fallback], step: int, names: list[str]) -> tuple[np.ndarray | None, np.ndarray]:
    """The reactive decision at the measured apex ``seen`` whose ordered policies are at
    ``ranks``: the control and goal point of the first whose control is valid (its name
    appended to ``names``, any fallback to ``falls``), or ``None`` when none is."""
    # the first choice alone, then (only if its control is not valid) the rest in order
    ctl = policies.control(seen[None, :], order.goal[ranks[:1]], order.policy[ranks[:1]])
    aims = order.goal[ranks[:1]] if ctl.target is None else ctl.target
    if not ctl.ok[0] and ranks.size > 1:
        rest = policies.control(np.repeat(seen[None, :], ranks.size - 1, axis=0),
                                order.goal[ranks[1:]], order.policy[ranks[1:]])
        ok = np.concatenate([ctl.ok, rest.ok])
        u_all = np.vstack([ctl.u, rest.u])
        aims = np.vstack([aims, order.goal[ranks[1:]] if rest.target is None else rest.target])
    else:
        ok, u_all = ctl.ok, ctl.u
    valid = np.flatnonzero(ok)
    first_name = policies.names[int(order.policy[ranks[0]])]
    if valid.size == 0:
        falls.append(Fallback(step, first_name, ""))
        return None, order.global_goal
    r = int(ranks[valid[0]])
    p = int(order.policy[r])
    if valid[0] > 0:
        falls.append(Fallback(step, first_name, policies.names[p]))
    names.append(policies.names[p])
    return u_all[valid[0]], aims[valid[0]]


def run_open_loop(order: Order, policies: ModelledPolicySet, world: World, start: object,
                  max_steps: int | None = None, hopper: str = "", hold: int = HOLD) -> Run:
    """Replays in ``world`` the controls the reactive controller chooses in the policies' own
    model (``PolicySet.model_world``: their ground, no wind, no noise) from ``start``: a plan
    made once, run blind (a stop's ``hold`` strides included; ``held`` is not counted)."""
    planned = run_reactive(order, policies, policies.model_world(), start, max_steps=max_steps, hold=hold)
    apex = world.check_start(start)
    apexes, path = [apex], [np.zeros((0, 2))]
    feet: list[float] = []

    def done(status: str, reason: str, n: int) -> Run:
        return Run(status, reason, np.array(apexes), feet, planned.policies[:n],
                   planned.controls[:n], np.vstack(path), [], order.plan_time_s,
                   planned.control_fields, planned.fallbacks, hopper, planned.targets[:n],
                   hold=planned.hold)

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
    if _near(apex, order.global_goal, policies.settings.tolerance):
        return done("reached", "goal", len(planned.controls))
    # the controls ran out short of the goal; a plan that did not reach it says why
    reason = "end_of_plan" if planned.status == "reached" else f"plan_{planned.reason}"
    return done("stuck", reason, len(planned.controls))
