"""Small helpers shared by every symbolic definition: named SX inputs and numeric evaluation.

Each formula of the thesis is one ``casadi.Function`` built from SX expressions; numeric code calls
that Function (scalar or through ``Function.map``) rather than re-writing the formula in numpy.
"""

from __future__ import annotations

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


def evaluate(f: ca.Function, **kwargs: Any) -> dict[str, Any]:
    """Evaluate ``f`` numerically by input name; scalars come back as floats, the rest as arrays
    (the value type follows each output's shape, which only ``f`` knows: hence ``Any``)."""
    out = f.call({k: ca.DM(v) for k, v in kwargs.items()})
    res: dict[str, Any] = {}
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
