"""Standalone C export: an explicit list of what C slipopt ships, written through one function.

Each ``CEntry`` names a ``casadi.Function`` and the file it goes to; ``write_c`` writes the
entries' C sources and headers with the code-generator options all of slipopt's C uses (``jit.C_OPTIONS``:
``casadi_real`` double, ``casadi_int`` long long, a header per file), so that the
generated names and types are the same whatever builds them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from ..jit import write_function

__all__ = ["CEntry", "write_c"]


@dataclass(frozen=True)
class CEntry:
    """One exported Function: ``function`` goes to ``file.c`` / ``file.h`` under the output
    folder, with C name ``function.name()``."""

    function: ca.Function
    file: str


def write_c(entries: list[CEntry], folder) -> list[Path]:
    """Write every entry's C source and header into ``folder``; returns the written paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    by_file: dict[str, list[ca.Function]] = {}
    for e in entries:
        by_file.setdefault(e.file, []).append(e.function)
    written: list[Path] = []
    for file, fs in by_file.items():
        written += write_function(fs, folder, f"{file}.c")
    return written
