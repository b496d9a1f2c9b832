"""The JSON-lines interface: one request object per line in, one answer line out.

The contract every JSON-lines command keeps (``slipopt step``, ``slipopt deadbeat``):

* exactly one output line per non-blank input line, in input order, whatever the line holds;
* a line that cannot be answered gives ``{"status": "error", "error": "..."}``, naming the field
  and repeating at most a short excerpt of what it was given;
* input is decoded line by line (a byte that is not UTF-8 is an error on its line); a number
  field takes a JSON number and nothing else; duplicate keys are an error; a line longer than
  ``MAX_LINE_BYTES`` or nested deeper than ``MAX_DEPTH`` is an error;
* the process exits 0 after answering every line, unless the output itself fails: a write to a
  closed pipe ends the process quietly (exit 141);
* lines that arrive together are answered together (``Service.answer``: ``slipopt step``
  batches exact steps on flat ground through ``step_batch``), but a line that arrives alone is
  answered at once, within about 50 ms of the time it takes.

A step request::

    {"model": "exact", "params": {"m": 1, "l0": 1, "g": 9.81},
     "apex": {"x": 0.0, "y": 1.2, "vx": 3.0},
     "control": {"theta_td": 0.3, "r_td": 1.0, "r_lo": 1.0, "k_c": 500, "k_d": 500},
     "terrain": "steps"}

``model`` defaults to ``"exact"``, ``params`` to Tables 3.1/3.2, ``terrain`` to flat ground at 0
(a shipped terrain's name, a TOML path or an inline list of segments); ``r_td``, ``r_lo``
default to ``l0`` and ``k_d`` to ``k_c``.
"""

from __future__ import annotations

import json
import os
import queue
import re
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from typing import IO, Callable, Iterable

from . import models
from .model import Apex, Control, Params, clearance_of, excerpt
from .terrain import Terrain

__all__ = ["handle", "run_lines", "serve", "decode_line", "Service", "STEP", "DEADBEAT",
           "MAX_LINE_BYTES", "MAX_DEPTH", "error_line"]

#: the longest line answered [bytes]; a longer one is an error on its line
MAX_LINE_BYTES = 1 << 20
#: the deepest nesting of arrays and objects answered
MAX_DEPTH = 32
#: the longest error message written [characters]
MAX_ERROR = 400
# lines arriving within this of each other are answered together [s]
_GATHER_IDLE = 0.005
_GATHER_MAX = 0.05
_GROUP = 4096
_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
_BRACKET = re.compile(r"[\[\]{}]")


def _no_duplicates(pairs):
    seen = {}
    for k, v in pairs:
        if k in seen:
            raise ValueError(f"duplicate field {excerpt(k)}")
        seen[k] = v
    return seen


def _no_constants(name):
    raise ValueError(f"{name} is not a number (JSON numbers are finite)")


def decode_line(raw) -> object:
    """The JSON value of one input line (bytes or str); ``ValueError`` saying why not."""
    if isinstance(raw, bytes):
        if len(raw) > MAX_LINE_BYTES:
            raise ValueError(f"line is longer than {MAX_LINE_BYTES} bytes")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise ValueError(f"line is not UTF-8 text: byte 0x{raw[e.start]:02x} at position "
                             f"{e.start}") from None
    else:
        text = raw
        if len(text) > MAX_LINE_BYTES:
            raise ValueError(f"line is longer than {MAX_LINE_BYTES} bytes")
    depth = deepest = 0
    for b in _BRACKET.findall(_STRING.sub('""', text)):
        depth += 1 if b in "[{" else -1
        deepest = max(deepest, depth)
    if deepest > MAX_DEPTH:
        raise ValueError(f"line nests arrays and objects deeper than {MAX_DEPTH} levels")
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_no_constants)
    except json.JSONDecodeError as e:
        raise ValueError(f"not valid JSON: {e}") from None
    except RecursionError:
        raise ValueError(f"line nests arrays and objects deeper than {MAX_DEPTH} levels") from None


def error_line(message) -> dict:
    """The answer to a line that cannot be answered."""
    message = str(message)
    if len(message) > MAX_ERROR:
        message = message[: MAX_ERROR - 40] + f"... ({len(message)} characters)"
    return {"status": "error", "error": message}


@dataclass
class Service:
    """A JSON-lines command: ``parse`` turns a decoded line into a request (``ValueError`` on bad
    input), ``answer`` answers a list of requests at once, one JSON-ready dict each."""

    name: str
    parse: Callable[[object], object]
    answer: Callable[[list], list]


# --- slipopt step -------------------------------------------------------------------------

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
            out[i] = _safely(_answer_one, r) if isinstance(r, StepRequest) else error_line(r)
    return out


def _answer_batch(reqs, idx, params, out):
    import numpy as np

    from .dynamics.footholds import low_apex_message
    from .exact.batch import step_batch
    from .layouts import APEX, CONTROL
    from .steps import NO_ASCENT, Status

    rs = [reqs[i] for i in idx]
    apex = APEX.stack({f: [getattr(r.apex, f) for r in rs] for f in APEX.fields})
    ctrl = CONTROL.stack({f: [getattr(r.control, f) for r in rs] for f in CONTROL.fields})
    yg = np.array([r.terrain.segments[0].height for r in rs])
    try:
        clearance = np.array([clearance_of(r.options.get("clearance"), params) for r in rs])
        br = step_batch(apex, ctrl, params, yg, clearance)
    except ValueError:
        return  # some line is bad: the reference answers each, with its own error
    for j, (i, r) in enumerate(zip(idx, rs)):
        seg = r.terrain.segments[0]
        res = br.result(j)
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


def _safely(fn, *args) -> dict:
    try:
        return fn(*args)
    except ValueError as e:
        return error_line(e)
    except Exception as e:  # noqa: BLE001 - the contract: every line gets its answer
        return error_line(_internal(e))


def _internal(e: Exception) -> str:
    return f"internal error, please report it: {type(e).__name__}: {e}"


#: ``slipopt step``
STEP = Service("step", parse_step, answer_steps)


# --- slipopt deadbeat ---------------------------------------------------------------------

_DB_KEYS = {"mode", "model", "params", "apex", "target", "k", "terrain", "bounds", "solver",
            "margin"}


@dataclass(frozen=True)
class DeadbeatRequest:
    """One validated deadbeat request; ``key`` names the controller that answers it."""

    key: tuple
    apex: Apex
    target: Apex
    k: float | None
    terrain: Terrain


def _canonical(v):
    return json.dumps(v, sort_keys=True)


def parse_deadbeat(request) -> DeadbeatRequest:
    """Validate one decoded deadbeat request (``slipopt deadbeat``); ``ValueError`` on bad
    input. Fields: ``mode`` (required), ``model`` (default ``"momentum_vs"``; ``"exact"`` for
    the exact-dynamics controller), ``params``, ``apex``, ``target``, ``k`` (LLC only),
    ``terrain``, ``bounds``, ``solver``, ``margin``."""
    from .control.bounds import Bounds
    from .control.deadbeat import SOLVER_NAMES
    from .control.modes import get_mode
    from .model import check_finite, check_positive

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
    bounds = Bounds.from_dict(request.get("bounds"), params)
    solver = request.get("solver", "auto")
    if not isinstance(solver, str) or solver not in SOLVER_NAMES:
        raise ValueError(f"unknown solver {excerpt(solver)}; solvers: {', '.join(SOLVER_NAMES)}")
    margin = check_finite("margin", request.get("margin", 0.02))
    k = request.get("k")
    if mode == "LLC":
        if k is None:
            raise ValueError("mode LLC needs the leg stiffness k [N/m]")
        k = check_positive("k", k)
    elif k is not None:
        raise ValueError(f"k is LLC's fixed stiffness; mode {mode} chooses its own")
    apex = Apex.from_dict(request["apex"])
    target = Apex.from_dict(request["target"], "target")
    terrain = Terrain.load(request.get("terrain"))
    key = (mode, model, params, _canonical(bounds.as_dict()), solver, margin)
    return DeadbeatRequest(key, apex, target, k, terrain)


class _Controllers:
    """The deadbeat controllers the requests have asked for, built once each; a controller
    warm-starts each solve from its previous one."""

    def __init__(self):
        self.built: dict = {}

    def get(self, key):
        if key not in self.built:
            from .control.bounds import Bounds
            from .control.deadbeat import Deadbeat

            mode, model, params, bounds, solver, margin = key
            self.built[key] = Deadbeat(mode, model, params, Bounds.from_dict(json.loads(bounds), params),
                                       solver=solver, margin=margin)
        return self.built[key]


_CONTROLLERS = _Controllers()


def _answer_deadbeat(req: DeadbeatRequest) -> dict:
    res = _CONTROLLERS.get(req.key).make_step(req.apex, req.target, k=req.k, terrain=req.terrain)
    return res.as_dict()


def answer_deadbeats(reqs: list) -> list:
    """Answers of parsed deadbeat requests, in order (a ``ValueError`` for a line that did not
    parse)."""
    return [_safely(_answer_deadbeat, r) if isinstance(r, DeadbeatRequest) else error_line(r)
            for r in reqs]


#: ``slipopt deadbeat``
DEADBEAT = Service("deadbeat", parse_deadbeat, answer_deadbeats)


def handle(request) -> dict:
    """Answer one decoded step request (module doc); raises ``ValueError`` on bad input."""
    return _answer_one(parse_step(request))


# --- the line loop ------------------------------------------------------------------------

def _parsed(service: Service, raw):
    """The service's request for one raw line, or the ``ValueError`` saying why there is none."""
    try:
        return service.parse(decode_line(raw))
    except ValueError as e:
        return e
    except Exception as e:  # noqa: BLE001 - the contract: every line gets its answer
        return ValueError(_internal(e))


def _blank(raw) -> bool:
    return not raw.strip()


def run_lines(lines: Iterable, out: IO[str], service: Service = STEP) -> int:
    """Answer every non-blank line of ``lines`` (str or bytes) on ``out``, in order, in groups
    of up to 4096 lines; returns the number of lines answered. The library form of ``serve``."""
    n = 0
    group: list = []

    def flush():
        nonlocal group
        if group:
            _write(out, service.answer(group))
            group = []

    for raw in lines:
        if _blank(raw):
            continue
        n += 1
        group.append(_parsed(service, raw.rstrip(b"\r\n") if isinstance(raw, bytes) else raw))
        if len(group) >= _GROUP:
            flush()
    flush()
    return n


def _write(out: IO[str], answers: list) -> None:
    out.write("".join(json.dumps(a, allow_nan=False) + "\n" for a in answers))
    out.flush()


class _Reader(threading.Thread):
    """Reads binary lines into a queue (``None`` at the end), cutting a line that exceeds
    ``MAX_LINE_BYTES`` to an error marker and skipping the rest of it."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream, self.lines = stream, queue.Queue(maxsize=4 * _GROUP)

    def run(self):
        try:
            while True:
                raw = self.stream.readline(MAX_LINE_BYTES + 1)
                if not raw:
                    break
                if len(raw) > MAX_LINE_BYTES and not raw.endswith(b"\n"):
                    while True:  # drop the rest of the long line
                        rest = self.stream.readline(1 << 16)
                        if not rest or rest.endswith(b"\n"):
                            break
                    raw = b"x" * (MAX_LINE_BYTES + 1)  # answered as too long
                if not _blank(raw):
                    self.lines.put(raw.rstrip(b"\r\n"))
        except OSError as e:
            self.lines.put(e)
        self.lines.put(None)


def _gather(lines: queue.Queue):
    """The next group of lines: the first as it comes, then every line that follows within
    ``_GATHER_IDLE`` of the last (at most ``_GATHER_MAX`` after the first); ``None`` at the
    end. An ``OSError`` of the reader is raised."""
    first = lines.get()
    if first is None or isinstance(first, OSError):
        if isinstance(first, OSError):
            raise first
        return None
    group = [first]
    start = time.monotonic()
    while len(group) < _GROUP:
        left = _GATHER_MAX - (time.monotonic() - start)
        if left <= 0:
            break
        try:
            nxt = lines.get(timeout=min(_GATHER_IDLE, left))
        except queue.Empty:
            break
        if nxt is None or isinstance(nxt, OSError):
            lines.put(nxt)  # seen again by the next call
            break
        group.append(nxt)
    return group


def serve(stream, out: IO[str], service: Service = STEP, total: int | None = None,
          progress: bool | None = None) -> int:
    """Answer the binary line stream ``stream`` on ``out`` under the contract of the module
    doc; returns the number of lines answered. ``total`` (lines, when known) sizes the progress
    bar, shown on a terminal's standard error once the input proves long."""
    if progress is None:
        progress = sys.stderr.isatty()
    reader = _Reader(stream)
    reader.start()
    n, bar = 0, None
    while True:
        group = _gather(reader.lines)
        if group is None:
            break
        answers = service.answer([_parsed(service, raw) for raw in group])
        try:
            _write(out, answers)
        except BrokenPipeError:
            _quiet_exit(141)
        n += len(group)
        if progress and bar is None and (n >= 1000 or (total or 0) >= 1000):
            bar = _bar(total, service.name, n)
        if bar is not None:
            bar.update(len(group))
    if bar is not None:
        bar.close()
    return n


def _bar(total, name, done):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=f"slipopt {name}", unit="line", file=sys.stderr,
                dynamic_ncols=True)


def _quiet_exit(code: int):
    """End now, without flushing what can no longer be written."""
    try:
        sys.stderr.flush()
    finally:
        os._exit(code)
