"""The JSON-lines step interface: one request object per line in, one result line out.

Request::

    {"model": "exact", "params": {"m": 1, "l0": 1, "g": 9.81},
     "apex": {"x": 0.0, "y": 1.2, "vx": 3.0},
     "control": {"theta_td": 0.3, "r_td": 1.0, "r_lo": 1.0, "k_c": 500, "k_d": 500},
     "terrain": "problems/terrains/flat.toml"}

``model`` defaults to ``"exact"``, ``params`` to Tables 3.1/3.2, ``terrain`` to flat ground at 0
(a TOML path or an inline list of segments); ``r_td``, ``r_lo`` default to ``l0`` and ``k_d``
to ``k_c``. A malformed or invalid line gives ``{"status": "error", "error": "..."}`` and the
remaining lines go on.
"""

from __future__ import annotations

import json
from typing import IO, Iterable

from . import models
from .model import Apex, Control, Params
from .terrain import Terrain

__all__ = ["handle", "run_lines"]

_KEYS = {"model", "params", "apex", "control", "terrain"}


def handle(request) -> dict:
    """Answer one decoded request (see module doc); raises ``ValueError`` on bad input."""
    if not isinstance(request, dict):
        raise ValueError(f"a request must be a JSON object, got {type(request).__name__}")
    entry = models.get(request.get("model", "exact"))
    unknown = sorted(set(request) - _KEYS - set(entry.options))
    if unknown:
        raise ValueError(f"unknown field(s) {unknown} for model {entry.name!r}")
    for key in ("apex", "control"):
        if key not in request:
            raise ValueError(f"missing field {key!r}")
    params = Params.from_dict(request.get("params"))
    apex = Apex.from_dict(request["apex"])
    control = Control.from_dict(request["control"], l0=params.l0)
    terrain = Terrain.load(request.get("terrain"))
    options = {k: request[k] for k in entry.options if k in request}
    return entry.run(apex, control, params, terrain, options)


def _answer(line: str) -> dict:
    try:
        request = json.loads(line)
    except json.JSONDecodeError as e:
        return {"status": "error", "error": f"not valid JSON: {e}"}
    try:
        return handle(request)
    except ValueError as e:
        return {"status": "error", "error": str(e)}


def run_lines(lines: Iterable[str], out: IO[str]) -> int:
    """Answer every line of ``lines`` on ``out``, in order; returns the number of lines read."""
    n = 0
    for line in lines:
        n += 1
        out.write(json.dumps(_answer(line.strip()), allow_nan=False) + "\n")
        out.flush()
    return n
