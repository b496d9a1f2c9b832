"""Models by name: what predicts one apex-to-apex step.

A *model* is ``"exact"`` (the hybrid SLIP integrated numerically, ``slipopt.exact``) or one of
the analytic stance maps of ``slipopt.maps`` (``"geyer"``, ``"gravity_vs"``, ``"momentum"``...).
The same name picks it everywhere: ``slipopt models`` lists them, ``"model"`` in a JSON line
names one, and in Python::

    from slipopt import models
    models.get("gravity_vs").step(apex, control, params, terrain)    # a StepResult

Every model answers with the same ``StepResult`` (``slipopt.results``); the descent onto the
terrain is exact in all of them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .maps.catalog import ITERATIVE, MAPS
from .quantities import Apex, Control, Params
from .results import StepResult
from .terrain import Terrain

__all__ = ["Model", "MODELS", "register", "get", "names"]


@dataclass(frozen=True)
class Model:
    """A named step model.

    Attributes
    ----------
    name, description : str
        What ``slipopt models`` prints.
    step : callable
        ``step(apex, control, params, terrain, clearance=None, **options) -> StepResult``.
    options : tuple of str
        The options a request may give (``clearance`` for all; ``iterations``, ``bottom`` for
        the iterative maps).
    """

    name: str
    description: str
    step: Callable[..., StepResult]
    options: tuple[str, ...] = ()
    #: a stance map's error estimate of a step, ``(apex, control, params, y_ground, options)
    #: -> {"position", "speed", "trusted"}`` (``"error": true`` in a request); None for exact
    estimate: Callable[..., dict[str, Any]] | None = None

    def run(self, apex: Apex, control: Control, params: Params, terrain: Terrain,
            options: dict[str, Any]) -> dict[str, Any]:
        """One step as the JSON-ready dict of ``StepResult.as_dict``; with the option
        ``error`` true, a map's answer gains ``"error"``: its estimated position [m] and speed
        [m/s] errors of the next apex and whether it is ``trusted`` (docs/maps.md, "Error
        estimates"; null when the step has no next apex)."""
        opts = dict(options)
        want = opts.pop("error", False)
        if not isinstance(want, bool):
            raise ValueError(f"error must be true or false, got {want!r}")
        res = self.step(apex, control, params, terrain, **opts)
        out = res.as_dict()
        if want and self.estimate is not None:
            ok = res.apex is not None and res.y_ground is not None
            out["error"] = self.estimate(apex, control, params, res.y_ground, opts) if ok else None
        return out


#: every model, by name, in the order ``slipopt models`` lists them
MODELS: dict[str, Model] = {}


def register(model: Model) -> None:
    MODELS[model.name] = model


def get(name: object) -> Model:
    """The model ``name``; ``ValueError`` listing the known ones otherwise."""
    if not isinstance(name, str) or name not in MODELS:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(MODELS)}")
    return MODELS[name]


def names() -> list[str]:
    return list(MODELS)


def _exact_step(apex: Apex, control: Control, params: Params = Params(), terrain: Terrain | None = None,
                clearance: float | None = None) -> StepResult:
    from .exact.reference import step

    return step(apex, control, params, terrain, clearance=clearance)


def _map_stepper(name: str) -> Callable[..., StepResult]:
    def step(apex: Apex, control: Control, params: Params = Params(), terrain: Terrain | None = None,
             clearance: float | None = None, **options: Any) -> StepResult:
        from .maps.map_step import map_step

        return map_step(name, apex, control, params, terrain, clearance=clearance, **options)
    return step


register(Model("exact", "exact hybrid SLIP dynamics: analytic flight, DOP853 stance "
               "(rtol 1e-12) with exact events, on any piecewise-flat terrain",
               _exact_step, ("clearance",)))


def _map_estimate(name: str) -> Callable[..., dict[str, Any]]:
    def estimate(apex: Apex, control: Control, params: Params, y_ground: float,
                 options: dict[str, Any]) -> dict[str, Any]:
        from .maps.batch import apex_map_batch

        map_options = {k: v for k, v in options.items() if k != "clearance"}
        b = apex_map_batch(name, [apex.as_list()], [control.as_list()], params, y_ground=y_ground,
                           error=True, **map_options)
        assert b.error_position is not None and b.error_speed is not None and b.trusted is not None
        (pos,), (speed,), (trusted,) = b.error_position, b.error_speed, b.trusted
        # null where the map or its error chain leaves its domain, never NaN
        return {"position": float(pos) if math.isfinite(pos) else None,
                "speed": float(speed) if math.isfinite(speed) else None, "trusted": bool(trusted)}
    return estimate


for _name, _cls in MAPS.items():
    register(Model(_name, _cls.description, _map_stepper(_name),
                   ("clearance", "error", "iterations", "bottom") if _name in ITERATIVE
                   else ("clearance", "error"), _map_estimate(_name)))
