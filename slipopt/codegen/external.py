"""Generated code from Python: a Function compiled by the system C compiler and loaded with
``casadi.external``, usable wherever the symbolic Function is (called, mapped, placed in other
Functions; differentiated too, as its Jacobian is compiled alongside).

The libraries live in the runtime compile cache (``slipopt.jit``), keyed by the Function's
serialisation. Without a working compiler the symbolic Function itself is returned after a
warning: the numbers are the same, only slower.
"""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import casadi as ca

from ..jit import compiled, write_function
from ..maps.functions import MapFunctions, functions

__all__ = ["compiled_function", "compiled_map"]


def compiled_function(f: ca.Function, jacobian: bool = True) -> ca.Function:
    """``f`` as compiled code (``casadi.external``); with ``jacobian``, its Jacobian Function is
    compiled into the same library so that the external can be differentiated."""
    if not isinstance(f, ca.Function):
        raise ValueError(f"compiled_function takes a casadi.Function, got {type(f).__name__}")
    fns = [f, f.jacobian()] if jacobian else [f]
    path = _library(fns, f"ext_{f.name()}")
    if path is None:
        warnings.warn(f"slipopt: no C compiler: {f.name()} stays a symbolic Function (same "
                      "numbers, slower)", RuntimeWarning, stacklevel=2)
        return f
    return ca.external(f.name(), str(path))


def _library(functions: list, name: str) -> Path | None:
    """``functions`` compiled into one cached shared library, keyed by their serialisation;
    its path, or ``None`` without a compiler."""
    key = hashlib.sha256("".join(f.serialize() for f in functions).encode()).hexdigest()[:16]

    def write(folder: Path) -> dict:
        write_function(list(functions), folder, f"{name}.c")
        return {"sources": [f"{name}.c"]}

    lib = compiled(name, (key,), write, __name__)
    return None if lib is None else lib.path


def compiled_map(model: str, **options) -> MapFunctions:
    """The Functions of a stance map (``slipopt.maps.functions``), each compiled."""
    F = functions(model, **options)
    names = ("td_to_bottom", "bottom_to_lo", "td_to_lo", "apex_map", "apex_detail")
    return MapFunctions(**{k: compiled_function(getattr(F, k)) for k in names}, method=F.method)
