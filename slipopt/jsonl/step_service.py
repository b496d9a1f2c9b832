"""``slipopt step``: one step request per line, answered by the named model.

A step request::

    {"model": "exact", "params": {"m": 1, "l0": 1, "g": 9.81},
     "apex": {"x": 0.0, "y": 1.2, "vx": 3.0},
     "control": {"theta_td": 0.3, "r_td": 1.0, "r_lo": 1.0, "k_c": 500, "k_d": 500},
     "terrain": "steps"}

``model`` defaults to ``"exact"``, ``params`` to Tables 3.1/3.2, ``terrain`` to flat ground at 0
(a shipped terrain's name, a TOML path or an inline list of segments); ``r_td``, ``r_lo``
default to ``l0`` and ``k_d`` to ``k_c``. Lines that arrive together are answered together:
exact steps on flat ground run in one ``step_batch`` call. For a stance map, ``"error": true``
adds ``"error": {"position", "speed", "trusted"}``, the map's estimated errors of the next apex
[m, m/s] and whether it may be trusted (docs/maps.md, "Error estimates").
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from .. import models
from ..quantities import Apex, Control, Params, clearance_of, excerpt
from ..terrain import Terrain
from .transport import Service, error_line, safely

__all__ = ["StepRequest", "parse_step", "answer_steps", "handle", "STEP"]

_KEYS = {"model", "params", "apex", "control", "terrain"}


@dataclass(frozen=True)
class StepRequest:
    """One validated step request."""

    model: models.Model
    apex: Apex
    control: Control
    params: Params
    terrain: Terrain
    options: dict = field(default_factory=dict)


def parse_step(request) -> StepRequest:
    """Validate one decoded step request (module doc); ``ValueError`` on bad input."""
    if not isinstance(request, dict):
        raise ValueError(f"a request must be a JSON object, got {type(request).__name__}")
    entry = models.get(request.get("model", "exact"))
    unknown = sorted(set(request) - _KEYS - set(entry.options))
    if unknown:
        raise ValueError(f"unknown field(s) {excerpt(unknown)} for model {entry.name!r}")
    for key in ("apex", "control"):
        if key not in request:
            raise ValueError(f"missing field {key!r}")
    params = Params.from_dict(request.get("params"))
    apex = Apex.from_dict(request["apex"])
    control = Control.from_dict(request["control"], l0=params.l0)
    terrain = Terrain.load(request.get("terrain"))
    options = {k: request[k] for k in entry.options if k in request}
    return StepRequest(entry, apex, control, params, terrain, options)


def _answer_one(req: StepRequest) -> dict:
    return req.model.run(req.apex, req.control, req.params, req.terrain, req.options)


def _batchable(req: StepRequest) -> bool:
    """An exact step on ground of one foothold segment: ``step_batch``'s domain."""
    segs = req.terrain.segments
    return req.model.name == "exact" and len(segs) == 1 and segs[0].foothold


def answer_steps(reqs: list) -> list:
    """Answers of parsed step requests (or the ``ValueError`` of a line that did not parse),
    in order. Exact steps on one-segment ground run together through ``step_batch``; a step
    that does not come out ``ok`` there, or whose toe lands off the segment, is run again by
    the reference simulator, so every answer is the reference's to about 1e-11."""
    out: list = [None] * len(reqs)
    groups: dict = {}
    for i, r in enumerate(reqs):
        if isinstance(r, StepRequest) and _batchable(r) and len(reqs) > 1:
            groups.setdefault(r.params, []).append(i)
    for params, idx in groups.items():
        _answer_batch(reqs, idx, params, out)
    for i, r in enumerate(reqs):
        if out[i] is None:
            out[i] = safely(_answer_one, r) if isinstance(r, StepRequest) else error_line(r)
    return out


def _answer_batch(reqs, idx, params, out):
    import numpy as np

    from ..dynamics.footholds import low_apex_message
    from ..exact.batch import step_batch
    from ..layouts import APEX, CONTROL
    from ..results import NO_ASCENT, Status

    rs = [reqs[i] for i in idx]
    apex = APEX.stack({f: [getattr(r.apex, f) for r in rs] for f in APEX.fields})
    ctrl = CONTROL.stack({f: [getattr(r.control, f) for r in rs] for f in CONTROL.fields})
    yg = np.array([r.terrain.segments[0].height for r in rs])
    try:
        clearance = np.array([clearance_of(r.options.get("clearance"), params) for r in rs])
        br = step_batch(apex, ctrl, params, yg, clearance)
    except ValueError:
        return  # some line is bad: the reference answers each, with its own error
    for j, (i, r) in enumerate(zip(idx, rs, strict=True)):
        seg = r.terrain.segments[0]
        try:
            res = br.result(j)
        except ValueError:
            continue  # a result out of the documented ranges: the reference answers the line alone
        if not seg.x0 <= br.x_toe[j] < seg.x1:
            continue  # the toe lands off the segment: the reference says where
        if res.status is Status.LOW_APEX and res.apex is not None:
            # the reference's own message for a low apex, from the same apex
            res = replace(res, message=low_apex_message(res.apex, r.terrain, yg[j], clearance[j]))
        elif res.status is Status.LOW_APEX and res.liftoff is not None:
            res = replace(res, message=NO_ASCENT)
        elif res.status is not Status.OK:
            continue  # the reference words the other failures
        out[i] = res.as_dict()


def handle(request) -> dict:
    """Answer one decoded step request (module doc); raises ``ValueError`` on bad input."""
    return _answer_one(parse_step(request))


#: ``slipopt step``
STEP = Service("step", parse_step, answer_steps)
