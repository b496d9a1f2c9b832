"""``slipopt deadbeat``: one deadbeat request per line, answered by a controller built once per
setting (``control.settings.Settings``: mode, model, params, bounds, solver, margin) and kept
for the later lines."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .. import models
from ..quantities import Apex, Params, check_finite, check_stiffness, excerpt
from ..terrain import Terrain
from .transport import Service, error_line, safely

if TYPE_CHECKING:  # loaded on the first deadbeat line: slipopt step need not import control/
    from ..control.settings import Settings

__all__ = ["DeadbeatRequest", "parse_deadbeat", "answer_deadbeats", "DEADBEAT"]

_DB_KEYS = {"mode", "model", "params", "apex", "target", "k", "terrain", "bounds", "solver",
            "margin"}


@dataclass(frozen=True)
class DeadbeatRequest:
    """One validated deadbeat request; ``key`` names the controller that answers it."""

    key: Settings
    apex: Apex
    target: Apex
    k: float | None
    terrain: Terrain


def parse_deadbeat(request) -> DeadbeatRequest:
    """Validate one decoded deadbeat request (``slipopt deadbeat``); ``ValueError`` on bad
    input. Fields: ``mode`` (required), ``model`` (default ``"momentum_vs"``; ``"exact"`` for
    the exact-dynamics controller), ``params``, ``apex``, ``target``, ``k`` (LLC only),
    ``terrain``, ``bounds``, ``solver``, ``margin``."""
    from ..control.modes import get_mode
    from ..control.settings import Settings as _Settings

    if not isinstance(request, dict):
        raise ValueError(f"a request must be a JSON object, got {type(request).__name__}")
    unknown = sorted(set(request) - _DB_KEYS)
    if unknown:
        raise ValueError(f"unknown field(s) {excerpt(unknown)}; fields: {sorted(_DB_KEYS)}")
    for key in ("mode", "apex", "target"):
        if key not in request:
            raise ValueError(f"missing field {key!r}")
    mode = get_mode(request["mode"]).name
    model = request.get("model", "momentum_vs")
    if model != "exact":
        models.get(model)
    params = Params.from_dict(request.get("params"))
    # the bounds (a dictionary, read and checked once) and the solver's name are the settings'
    setting = _Settings(mode, model, params, request.get("bounds"), request.get("solver", "auto"),
                        _margin(request, params))
    k = get_mode(mode).given_k(request.get("k"))
    if k is not None:
        k = check_stiffness("k", k, params)
    apex = Apex.from_dict(request["apex"])
    target = Apex.from_dict(request["target"], "target")
    terrain = Terrain.load(request.get("terrain"))
    return DeadbeatRequest(setting, apex, target, k, terrain)


def _margin(request: dict, params: Params) -> float:
    """The request's ``margin`` [m], in its documented range ``[0, l0]``."""
    margin = check_finite("margin", request.get("margin", 0.02))
    if not 0 <= margin <= params.l0:
        raise ValueError(f"margin = {margin:g} is outside the documented range [0, l0 = {params.l0:g}] m")
    return margin


def _answer_deadbeat(req: DeadbeatRequest) -> dict:
    from ..control.controllers import controller

    res = controller(req.key).make_step(req.apex, req.target, k=req.k, terrain=req.terrain)
    return res.as_dict()


def answer_deadbeats(reqs: list) -> list:
    """Answers of parsed deadbeat requests, in order (a ``ValueError`` for a line that did not
    parse)."""
    return [safely(_answer_deadbeat, r) if isinstance(r, DeadbeatRequest) else error_line(r)
            for r in reqs]


#: ``slipopt deadbeat``
DEADBEAT = Service("deadbeat", parse_deadbeat, answer_deadbeats)
