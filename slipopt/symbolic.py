"""Small helpers shared by every symbolic definition: named SX inputs and numeric evaluation.

Each formula of the thesis is one ``casadi.Function`` built from SX expressions; numeric code calls
that Function (scalar or through ``Function.map``) rather than re-writing the formula in numpy.
"""

from __future__ import annotations

import threading
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["sym", "function", "evaluate", "evaluate_batch", "mapped"]

_MAPS: dict = {}
_PACKED: dict = {}


def _packed(f: ca.Function):
    """``f`` with its outputs stacked into one column (one conversion to numpy instead of one
    per output) and the rows of each; None for a Function that is not SX or has an output
    that is not a column."""
    hit = _PACKED.get(id(f))
    if hit is None or hit[0] is not f:
        rows = [f.size1_out(i) for i in range(f.n_out())]
        if (any(f.size2_out(i) != 1 for i in range(f.n_out())) or f.n_out() < 2
                or not f.is_a("SXFunction")):
            hit = (f, None, None)
        else:
            # SX calling SX inlines: the packed Function is the same expressions
            ins = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
            outs = f.call(ins)
            g = ca.Function(f.name() + "_packed", ins, [ca.vertcat(*[ca.densify(o) for o in outs])],
                            f.name_in(), ["out"], {"cse": True})
            hit = (f, g, rows)
        if len(_PACKED) > 512:
            _PACKED.clear()
        _PACKED[id(f)] = hit
    return hit[1], hit[2]


def mapped(f: ca.Function, n: int) -> ca.Function:
    """``f.map(n)``, built once per ``(f, n)``: building a map costs milliseconds."""
    key = (id(f), n)
    hit = _MAPS.get(key)
    if hit is None or hit[0] is not f:
        if len(_MAPS) > 512:
            _MAPS.clear()
        hit = _MAPS[key] = (f, f.map(n))
    return hit[1]


def sym(*names: str) -> list[ca.SX]:
    """One scalar SX symbol per name."""
    return [ca.SX.sym(n) for n in names]


def function(name: str, inputs: dict, outputs: dict) -> ca.Function:
    """A ``casadi.Function`` with named inputs and outputs, in the order given."""
    return ca.Function(name, list(inputs.values()), list(outputs.values()),
                       list(inputs.keys()), list(outputs.keys()), {"cse": True})


class _Flat:
    """``f`` with its inputs stacked into one column and its outputs into another, evaluated
    through CasADi's buffer interface (``Function.buffer``): a point costs a few microseconds
    instead of the tens a call by name costs, and the controllers' and simulators' per-step
    checks make many. Only for Functions whose inputs and outputs are all dense columns."""

    def __init__(self, f: ca.Function) -> None:
        sx = f.is_a("SXFunction")
        S = ca.SX if sx else ca.MX
        ins = [S.sym(f.name_in(i), f.size1_in(i)) for i in range(f.n_in())]
        # SX calling SX inlines (the same expressions); an MX Function is called as it is
        outs = f.call(ins)
        self.g = ca.Function(f.name() + "_flat", [ca.vertcat(*ins)],
                             [ca.vertcat(*[ca.densify(o) for o in outs])], {"cse": True} if sx else {})
        self.start = dict(zip(f.name_in(), np.cumsum([0] + [f.size1_in(i) for i in range(f.n_in())]), strict=False))
        self.size_in = {f.name_in(i): f.size1_in(i) for i in range(f.n_in())}
        self.n_in = int(sum(self.size_in.values()))
        ends = np.cumsum([0] + [f.size1_out(i) for i in range(f.n_out())])
        self.out = [(f.name_out(i), int(ends[i]), int(ends[i + 1])) for i in range(f.n_out())]
        self.n_out = int(ends[-1])
        self._local = threading.local()

    def __call__(self, kwargs: dict) -> dict[str, Any] | None:
        x = np.zeros(self.n_in)  # an input not given is 0, as in a call by name
        for k, v in kwargs.items():
            n = self.size_in.get(k)
            a = np.asarray(v, dtype=float)
            if n is None or a.size != n:
                return None  # the call by name says what is wrong
            i = self.start[k]
            x[i:i + n] = a.ravel()
        out = np.empty(self.n_out)
        buf = getattr(self._local, "buf", None)
        if buf is None:  # one buffer per thread: it holds the addresses of one call
            buf = self._local.buf = self.g.buffer()
        b, trigger = buf
        b.set_arg(0, x.data)
        b.set_res(0, out.data)
        trigger()
        return {k: float(out[i]) if j - i == 1 else out[i:j] for k, i, j in self.out}


_FLAT: dict = {}


def _flat(f: ca.Function) -> _Flat | None:
    hit = _FLAT.get(id(f))
    if hit is None or hit[0] is not f:
        columns = (all(f.size2_in(i) == 1 for i in range(f.n_in()))
                   and all(f.size2_out(i) == 1 for i in range(f.n_out())))
        hit = (f, _Flat(f) if columns and hasattr(f, "buffer") else None)
        if len(_FLAT) > 512:
            _FLAT.clear()
        _FLAT[id(f)] = hit
    flat: _Flat | None = hit[1]
    return flat


class _FlatMap:
    """``g.map(n)`` (``g`` a packed Function: one output column) through the buffer interface
    (``_Flat``): every input a scalar, repeated, or one value per point; the output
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
        self.g = flat.expand() if n <= 256 and g.is_a("SXFunction") else flat
        self.n_in = i
        self._local = threading.local()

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
        out = np.empty(self.rows_out * n)
        buf = getattr(self._local, "buf", None)
        if buf is None:
            buf = self._local.buf = self.g.buffer()
        b, trigger = buf
        b.set_arg(0, x.data)
        b.set_res(0, out.data)
        trigger()
        return out.reshape(n, self.rows_out).T


_FLAT_MAPS: dict = {}


def _flat_map(g: ca.Function, n: int) -> _FlatMap:
    key = (id(g), n)
    hit = _FLAT_MAPS.get(key)
    if hit is None or hit[0] is not g:
        if len(_FLAT_MAPS) > 512:
            _FLAT_MAPS.clear()
        hit = _FLAT_MAPS[key] = (g, _FlatMap(g, n))
    fm: _FlatMap = hit[1]
    return fm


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


def evaluate_batch(f: ca.Function, n: int, **kwargs) -> dict[str, np.ndarray]:
    """Evaluate ``f`` at ``n`` points at once through ``Function.map``.

    Each keyword is either a scalar (broadcast to every point) or an array whose last axis has
    length ``n`` (one column per point). Outputs have shape ``(n,)`` for scalars and
    ``(rows, n)`` otherwise.
    """
    g, rows = _packed(f)
    if g is not None:
        fast = _flat_map(g, n)(kwargs)
        if fast is not None:
            a, i, res = fast, 0, {}
            for k, r in zip(f.name_out(), rows, strict=True):
                res[k] = a[i] if r == 1 else a[i:i + r]
                i += r
            return res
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
    res = {}
    if g is not None:
        a, i = out["out"].full(), 0
        for k, r in zip(f.name_out(), rows, strict=True):
            res[k] = a[i] if r == 1 else a[i:i + r]
            i += r
        return res
    for k, v in out.items():
        a = v.full()
        res[k] = a.ravel() if a.shape[0] == 1 else a
    return res
