"""Small helpers shared by every symbolic definition: named SX inputs and numeric evaluation.

Each formula of the thesis is one ``casadi.Function`` built from SX expressions; numeric code calls
that Function (scalar or through ``Function.map``) rather than re-writing the formula in numpy.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["sym", "function", "evaluate", "evaluate_batch", "mapped"]

_MAPS: dict = {}
_PACKED: dict = {}


def _built(store: dict, f: ca.Function, extra: tuple, make: Callable[[], Any]) -> Any:
    """What ``make()`` builds for the Function ``f`` (and ``extra``), built once: ``store`` is
    keyed by ``id(f)`` and keeps ``f`` beside it, so that an id reused by a new Function is not
    taken for the old one; cleared when it holds more than 512."""
    key = (id(f),) + extra
    hit = store.get(key)
    if hit is None or hit[0] is not f:
        if len(store) > 512:
            store.clear()
        hit = store[key] = (f, make())
    return hit[1]


def _packed(f: ca.Function):
    """``f`` with its outputs stacked into one column (one conversion to numpy instead of one
    per output) and the rows of each; None for a Function that is not SX or has an output
    that is not a column."""

    def make():
        rows = [f.size1_out(i) for i in range(f.n_out())]
        if (any(f.size2_out(i) != 1 for i in range(f.n_out())) or f.n_out() < 2
                or not f.is_a("SXFunction")):
            return None, None
        # SX calling SX inlines: the packed Function is the same expressions
        ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
        outs = f.call(ins)
        g = ca.Function(f.name() + "_packed", ins, [ca.vertcat(*[ca.densify(o) for o in outs])],
                        f.name_in(), ["out"], {"cse": True})
        return g, rows

    return _built(_PACKED, f, (), make)


def mapped(f: ca.Function, n: int) -> ca.Function:
    """``f.map(n)``, built once per ``(f, n)``: building a map costs milliseconds."""
    fm: ca.Function = _built(_MAPS, f, (n,), lambda: f.map(n))
    return fm


def sym(*names: str) -> list[ca.SX]:
    """One scalar SX symbol per name."""
    return [ca.SX.sym(n) for n in names]


def function(name: str, inputs: dict, outputs: dict) -> ca.Function:
    """A ``casadi.Function`` with named inputs and outputs, in the order given."""
    return ca.Function(name, list(inputs.values()), list(outputs.values()),
                       list(inputs.keys()), list(outputs.keys()), {"cse": True})


class _Buffered:
    """A Function of one input column and one output column, evaluated through CasADi's buffer
    interface (``Function.buffer``): a point costs a few microseconds instead of the tens a call
    by name costs. One buffer per thread: it holds the addresses of one call."""

    def __init__(self, g: ca.Function) -> None:
        self.g, self.n_out = g, g.size1_out(0)
        self._local = threading.local()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        out = np.empty(self.n_out)
        buf = getattr(self._local, "buf", None)
        if buf is None:
            buf = self._local.buf = self.g.buffer()
        b, trigger = buf
        b.set_arg(0, x.data)
        b.set_res(0, out.data)
        trigger()
        return out


class _Flat:
    """``f`` with its inputs stacked into one column and its outputs into another, evaluated
    through the buffer interface (``_Buffered``): the controllers' and simulators' per-step
    checks make many calls. Only for Functions whose inputs and outputs are all dense
    columns."""

    def __init__(self, f: ca.Function) -> None:
        sx = f.is_a("SXFunction")
        S = ca.SX if sx else ca.MX
        ins = [S.sym(f.name_in(i), f.size1_in(i)) for i in range(f.n_in())]
        # SX calling SX inlines (the same expressions); an MX Function is called as it is
        outs = f.call(ins)
        self.g = _Buffered(ca.Function(f.name() + "_flat", [ca.vertcat(*ins)],
                                       [ca.vertcat(*[ca.densify(o) for o in outs])],
                                       {"cse": True} if sx else {}))
        self.start = {k: int(i) for k, i in zip(f.name_in(), np.cumsum([0] + [f.size1_in(i) for i in range(f.n_in())]),
                                                 strict=False)}
        self.size_in = {f.name_in(i): f.size1_in(i) for i in range(f.n_in())}
        self.n_in = int(sum(self.size_in.values()))
        ends = np.cumsum([0] + [f.size1_out(i) for i in range(f.n_out())])
        self.out = [(f.name_out(i), int(ends[i]), int(ends[i + 1])) for i in range(f.n_out())]

    def __call__(self, kwargs: dict) -> dict[str, Any] | None:
        x = np.zeros(self.n_in)  # an input not given is 0, as in a call by name
        for k, v in kwargs.items():
            n = self.size_in.get(k)
            if n == 1 and type(v) is float:  # most inputs: a number, without an array
                x[self.start[k]] = v
                continue
            a = np.asarray(v, dtype=float)
            if n is None or a.size != n:
                return None  # the call by name says what is wrong
            i = self.start[k]
            x[i:i + n] = a.ravel()
        out = self.g(x)
        return {k: float(out[i]) if j - i == 1 else out[i:j] for k, i, j in self.out}


_FLAT: dict = {}


def _flat(f: ca.Function) -> _Flat | None:
    def make() -> _Flat | None:
        columns = (all(f.size2_in(i) == 1 for i in range(f.n_in()))
                   and all(f.size2_out(i) == 1 for i in range(f.n_out())))
        return _Flat(f) if columns and hasattr(f, "buffer") else None

    flat: _Flat | None = _built(_FLAT, f, (), make)
    return flat


class _FlatMap:
    """``g.map(n)`` (``g`` a packed Function: one output column) through the buffer interface
    (``_Buffered``): every input a scalar, repeated, or one value per point; the output
    ``(rows, n)``."""

    def __init__(self, g: ca.Function, n: int) -> None:
        fm = mapped(g, n)
        self.n, self.rows_out = n, g.size1_out(0)
        self.size_in = {g.name_in(i): g.size1_in(i) for i in range(g.n_in())}
        X = ca.MX.sym("x", sum(self.size_in.values()) * n)
        parts, i = [], 0
        for r in self.size_in.values():
            parts.append(ca.reshape(X[i:i + r * n], r, n))
            i += r * n
        self.start = dict(zip(self.size_in, np.cumsum([0] + [r * n for r in self.size_in.values()]), strict=False))
        flat = ca.Function(g.name() + f"_flat{n}", [X], [ca.vec(fm(*parts))])
        # a few hundred points as one SX graph run three times faster than the map's calls;
        # more would make the graph (and its build) large
        self.g = _Buffered(flat.expand() if n <= 256 and g.is_a("SXFunction") else flat)
        self.n_in = i

    def __call__(self, kwargs: dict) -> np.ndarray | None:
        x, n = np.zeros(self.n_in), self.n
        for k, v in kwargs.items():
            r = self.size_in.get(k)
            a = np.asarray(v, dtype=float)
            if r is None or a.size not in (1, r, r * n) or (a.size == r and r > 1 and a.ndim != 1):
                return None
            i = self.start[k]
            if a.size == 1:
                x[i:i + r * n] = a.item()
            elif a.size == r * n and a.size > r:
                # (rows, n) or (n,): column-major pieces, one point after the other
                x[i:i + r * n] = a.ravel() if r == 1 else a.reshape(r, n).T.ravel()
            else:
                x[i:i + r * n] = np.tile(a.ravel(), n)
        return self.g(x).reshape(n, self.rows_out).T


_FLAT_MAPS: dict = {}


def _flat_map(g: ca.Function, n: int) -> _FlatMap:
    fm: _FlatMap = _built(_FLAT_MAPS, g, (n,), lambda: _FlatMap(g, n))
    return fm


def _split(f: ca.Function, rows: list[int], a: np.ndarray) -> dict[str, np.ndarray]:
    """The outputs of ``f`` from the rows of its packed output ``a`` (``_packed``)."""
    res, i = {}, 0
    for k, r in zip(f.name_out(), rows, strict=True):
        res[k] = a[i] if r == 1 else a[i:i + r]
        i += r
    return res


def evaluate(f: ca.Function, **kwargs: Any) -> dict[str, Any]:
    """Evaluate ``f`` numerically by input name; scalars come back as floats, the rest as arrays
    (the value type follows each output's shape, which only ``f`` knows: hence ``Any``)."""
    flat = _flat(f)
    res: dict[str, Any] | None = flat(kwargs) if flat is not None else None
    if res is not None:
        return res
    out = f.call({k: ca.DM(v) for k, v in kwargs.items()})
    res = {}
    for k, v in out.items():
        a = np.asarray(v.full()).ravel()
        res[k] = float(a[0]) if a.size == 1 else a
    return res


#: batches up to this size are mapped at their own size; larger ones are padded to a power of
#: two, and past ``_BUCKET_MAX`` to a multiple of it
_BUCKET_MIN, _BUCKET_MAX = 64, 8192


def _bucket(n: int) -> int:
    if n <= _BUCKET_MIN:
        return n
    if n <= _BUCKET_MAX:
        return 1 << (n - 1).bit_length()
    return -(-n // _BUCKET_MAX) * _BUCKET_MAX


def _pad(v: Any, n: int, m: int) -> Any:
    """An input of ``evaluate_batch`` for ``n`` points padded to ``m`` by its last point (a
    scalar, or anything whose last axis is not the points', is passed on as it is)."""
    a = np.asarray(v, dtype=float)
    if a.ndim == 0 or a.shape[-1] != n:
        return v
    return np.concatenate([a, np.repeat(a[..., -1:], m - n, axis=-1)], axis=-1)


def evaluate_batch(f: ca.Function, n: int, **kwargs) -> dict[str, np.ndarray]:
    """Evaluate ``f`` at ``n`` points at once through ``Function.map``.

    Each keyword is either a scalar (broadcast to every point) or an array whose last axis has
    length ``n`` (one column per point). Outputs have shape ``(n,)`` for scalars and
    ``(rows, n)`` otherwise.
    """
    m = _bucket(n)
    if m != n:
        # one map per size bucket, not per n: building a map costs milliseconds, and callers
        # such as the planner's graph ask for many different n (the padding repeats the last
        # point and is cut off again)
        padded = {k: _pad(v, n, m) for k, v in kwargs.items()}
        return {k: v[..., :n] for k, v in evaluate_batch(f, m, **padded).items()}
    g, rows = _packed(f)
    if g is not None:
        fast = _flat_map(g, n)(kwargs)
        if fast is not None:
            return _split(f, rows, fast)
    fm = mapped(f if g is None else g, n)
    args: dict[str, float | np.ndarray] = {}
    for k, v in kwargs.items():
        a = np.asarray(v, dtype=float)
        if a.ndim == 0:
            args[k] = float(a)  # a mapped Function repeats a scalar input itself
            continue
        if a.ndim == 1:
            a = a.reshape(1, -1)
        args[k] = a
    out = fm.call(args)
    if g is not None:
        return _split(f, rows, out["out"].full())
    res = {}
    for k, v in out.items():
        a = v.full()
        res[k] = a.ravel() if a.shape[0] == 1 else a
    return res
