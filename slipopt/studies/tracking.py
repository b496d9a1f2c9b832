"""Apex-sequence tracking (section 5.3, Figs. 5.1 to 5.9): a deadbeat controller steers the
exact SLIP through a scenario's sequence of target apexes.

A scenario (``problems/deadbeat/NAME.toml``) gives a terrain, a start apex, LLC's fixed
stiffness ``k`` and the targets, each optionally with the control that reaches it from the
previous target (``examples/deadbeat_scenarios.py`` writes them so). ``track`` runs it closed
loop: at every apex the controller (built and prepared before the first step, so that the
solve times are solves only) picks its control for the next target, the exact
simulator (``slipopt.step``, DOP853 at 1e-12, on the terrain) applies it, and the apex it
reaches is where the next step starts. Each step records the achieved apex error, the
controller's status, iterations and solve time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..control.deadbeat import Deadbeat, DeadbeatResult
from ..exact.reference import step
from ..quantities import Apex, Control, Params, check_fields, excerpt, read_toml
from ..resources import resolve
from ..results import Trajectory
from ..terrain import Terrain

__all__ = ["Scenario", "TrackedStep", "TrackingRun", "track", "TRACKING_MODELS"]

#: the models of the section 5.3 runs: the thesis's approximate map, slipopt's two closed forms, the exact
#: controller (the thesis's "ground truth")
TRACKING_MODELS = ("gravity_vs", "momentum_vs", "split_vs", "exact")


@dataclass(frozen=True)
class Scenario:
    """A sequence of target apexes on a terrain.

    Attributes
    ----------
    name, description : str
    terrain : Terrain
    start : Apex
        The apex the run starts from.
    targets : tuple of Apex
        The apexes to reach, in order.
    k : float
        LLC's fixed leg stiffness [N/m].
    controls : tuple of (Control or None)
        Per target, a control known to reach it from the previous target (for checks).
    params : Params
    """

    name: str
    description: str
    terrain: Terrain
    start: Apex
    targets: tuple[Apex, ...]
    k: float
    controls: tuple = ()
    params: Params = Params()

    @classmethod
    def load(cls, spec) -> Scenario:
        """A scenario from a path or the name of a shipped one (``"stairs"``)."""
        path = resolve("deadbeat", spec)
        d = read_toml(path, "scenario")
        check_fields(f"scenario {path.name}", d,
                     ("name", "description", "terrain", "start", "target", "k", "params"),
                     ("start", "target", "k"))
        targets = d["target"]
        if not isinstance(targets, list) or not targets:
            raise ValueError(f"scenario {path.name}: [[target]] must list at least one apex")
        apexes, controls = [], []
        for i, t in enumerate(targets):
            what = f"scenario {path.name}: target {i + 1}"
            t = dict(check_fields(what, t, ("x", "y", "vx", "control"), ("x", "y", "vx")))
            c = t.pop("control", None)
            apexes.append(Apex.from_dict(t, what))
            controls.append(None if c is None else Control.from_dict(check_fields(
                f"{what} control", c, Control.__dataclass_fields__)))
        params = Params.from_dict(d.get("params"))
        k = d["k"]
        if isinstance(k, bool) or not isinstance(k, (int, float)) or not k > 0 or not math.isfinite(k):
            raise ValueError(f"scenario {path.name}: k must be a positive stiffness [N/m], got {excerpt(k)}")
        return cls(str(d.get("name", path.stem)), str(d.get("description", "")),
                   Terrain.load(d.get("terrain")), Apex.from_dict(d["start"], "start"),
                   tuple(apexes), float(k), tuple(controls), params)


@dataclass(frozen=True)
class TrackedStep:
    """One step of a tracking run.

    Attributes
    ----------
    target : Apex
    result : DeadbeatResult
        The controller's answer (control, predicted apex, status, iterations, time).
    achieved : Apex or None
        The apex the exact simulator reaches under ``result.control``; None when it fails.
    exact_status : str
        The exact step's status (``ok``, or the failure class).
    trajectory : Trajectory or None
        The exact step's dense body trajectory.
    x_toe, y_ground : float or None
        Where the toe stood in the exact stance [m].
    """

    target: Apex
    result: DeadbeatResult
    achieved: Apex | None
    exact_status: str
    trajectory: Trajectory | None = None
    x_toe: float | None = None
    y_ground: float | None = None

    @property
    def error(self) -> dict:
        """Achieved minus target apex: ``x``, ``y`` [m], ``vx`` [m/s] (NaN without an apex)."""
        if self.achieved is None:
            return dict(x=math.nan, y=math.nan, vx=math.nan)
        return {f: getattr(self.achieved, f) - getattr(self.target, f) for f in ("x", "y", "vx")}


@dataclass(frozen=True)
class TrackingRun:
    """A scenario run with one mode on one model; ``steps`` stop at the first exact failure."""

    scenario: str
    mode: str
    model: str
    start: Apex
    steps: tuple[TrackedStep, ...] = field(default_factory=tuple)
    planned: int = 0

    @property
    def completed(self) -> bool:
        """Whether every target was stepped to without the exact SLIP failing."""
        return len(self.steps) == self.planned and all(s.exact_status == "ok" for s in self.steps)

    def max_error(self, name: str) -> float:
        """The largest absolute achieved error of ``name`` (``x``, ``y``, ``vx``) over the run."""
        errs = [abs(s.error[name]) for s in self.steps]
        return max(errs) if errs and all(np.isfinite(errs)) else math.inf

    def statuses(self) -> dict:
        """How many steps had each controller status."""
        out: dict = {}
        for s in self.steps:
            out[s.result.status] = out.get(s.result.status, 0) + 1
        return out

    def summary(self) -> dict:
        """The run's row of the tracking table."""
        times = [s.result.solve_time_s for s in self.steps]
        iters = [s.result.iterations for s in self.steps]
        return dict(scenario=self.scenario, mode=self.mode, model=self.model,
                    steps=len(self.steps), planned=self.planned, completed=self.completed,
                    max_err_x=self.max_error("x"), max_err_y=self.max_error("y"),
                    max_err_vx=self.max_error("vx"), statuses=self.statuses(),
                    median_iterations=float(np.median(iters)) if iters else math.nan,
                    median_solve_ms=1e3 * float(np.median(times)) if times else math.nan,
                    max_solve_ms=1e3 * max(times) if times else math.nan)


def track(scenario: Scenario, mode: str, model: str, controller: Deadbeat | None = None,
          dense: bool = True, **options) -> TrackingRun:
    """Run ``scenario`` closed loop with ``mode`` on ``model`` (module docstring).
    ``controller`` reuses a built ``Deadbeat`` of that mode and model; ``options`` go to
    ``Deadbeat`` otherwise (``solver``, ``bounds``, ``margin``...)."""
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {excerpt(scenario)}")
    ctrl = (controller or Deadbeat(mode, model, scenario.params, **options)).prepare()
    if (ctrl.mode.name, ctrl.model) != (mode, model):
        raise ValueError(f"the controller is {ctrl.mode.name} on {ctrl.model}, not {mode} on {model}")
    k = scenario.k if ctrl.mode.takes_k else None
    apex, steps = scenario.start, []
    for target in scenario.targets:
        res = ctrl.make_step(apex, target, k=k, terrain=scenario.terrain)
        if res.control is None:
            steps.append(TrackedStep(target, res, None, "no_control"))
            break
        ex = step(apex, res.control, scenario.params, scenario.terrain, dense=dense)
        steps.append(TrackedStep(target, res, ex.apex if ex.ok else None, ex.status.value,
                                 ex.trajectory, ex.x_toe, ex.y_ground))
        if not ex.ok or ex.apex is None:
            break
        apex = ex.apex
    return TrackingRun(scenario.name, mode, model, scenario.start, tuple(steps),
                       len(scenario.targets))
