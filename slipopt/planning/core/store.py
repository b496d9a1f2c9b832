"""The planner's disk cache: what a numerical hopper builds once per terrain (the SLIP's
policies, their prepares graph, the goal policies of each goal asked for), kept as checked
``.npz`` files (``cache_files``) so that the next planner on the same ground builds nothing.

A file's key is a hash of everything it is made from, given by its maker as strings: the
terrain's segments (``terrain_key``), the families and parameters, and the slipopt sources the
maker depends on (``sources.sources_hash``), so an edit of the code that builds it throws it
away and an edit elsewhere keeps it. The folder is ``$SLIPOPT_PLANS`` if set, else
``planner/`` in slipopt's cache folder (``jit.cache_dir``).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from ...cache_files import load_arrays, save_arrays
from ...terrain import Terrain

__all__ = ["folder", "key_of", "sources_key", "terrain_key", "load", "save"]


def folder() -> Path:
    """Where the planner's files are kept (module docstring)."""
    from ...jit import cache_dir

    given = os.environ.get("SLIPOPT_PLANS")
    return Path(given) if given else cache_dir() / "planner"


def key_of(*parts: str) -> str:
    """A key for a file made from ``parts`` (each a string that names one input)."""
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def sources_key(module: str) -> str:
    """The sources ``module`` (``"slipopt.planning.slip.policies"``) depends on and CasADi's
    version, as a key's part."""
    import casadi as ca

    from ...sources import sources_hash

    return sources_hash(module) + ca.CasadiMeta.version()


def terrain_key(terrain: Terrain) -> str:
    """The terrain's segments, exactly (``float.hex``): two files that describe one ground the
    same way share their policies; the planner's cells come from the merged segments, so a
    ground written differently is built again, not mistaken for another."""
    return ";".join(f"{s.x0.hex()},{s.x1.hex()},{float(s.height).hex()},{int(s.foothold)}"
                    for s in terrain.segments)


def _path(kind: str, key: str) -> Path:
    return folder() / f"{kind}_{key}.npz"


def load(kind: str, key: str) -> dict[str, Any] | None:
    """The arrays of the ``kind`` file of ``key``; None when it is not there or is damaged
    (then it is built again, after a warning)."""
    return load_arrays(_path(kind, key), f"planner {kind}")


def save(kind: str, key: str, arrays: dict[str, Any]) -> None:
    """Keep ``arrays`` as the ``kind`` file of ``key`` (atomically, checked). A folder that
    cannot be written is not an error: the planner works without its cache."""
    try:
        save_arrays(_path(kind, key), arrays)
    except OSError:
        pass
