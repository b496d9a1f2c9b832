"""Compile CasADi Functions to C shared libraries, cached on disk.

The generated source is hashed; a library built once is reused by later processes. The cache
folder is ``$SLIPOPT_CACHE`` or ``~/.cache/slipopt``. Without a working C compiler, callers get the
symbolic Function back (CasADi's virtual machine: same numbers, slower) and a warning.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

__all__ = ["compiled", "cache_dir"]

_CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-math-errno")


def cache_dir() -> Path:
    d = Path(os.environ.get("SLIPOPT_CACHE", Path.home() / ".cache" / "slipopt"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


def compiled(functions: list[ca.Function], name: str) -> dict[str, ca.Function]:
    """Generate one C file holding ``functions``, compile it (cached) and load each back.

    Returns a dict from function name to a ``casadi.external`` Function; on failure to compile,
    the input Functions themselves.
    """
    cg = ca.CodeGenerator(f"{name}.c", {"casadi_real": "double", "casadi_int": "long long int",
                                         "with_header": False})
    for f in functions:
        cg.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + os.sep)
        src = (Path(tmp) / f"{name}.c").read_text()
    key = hashlib.sha256(" ".join([src, *_CFLAGS, ca.__version__, platform.machine()]).encode()).hexdigest()[:16]
    lib = cache_dir() / f"{name}_{key}.so"
    if not lib.exists():
        cc = _compiler()
        try:
            if cc is None:
                raise OSError("no C compiler found (set CC)")
            with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
                c_file = Path(tmp) / f"{name}.c"
                c_file.write_text(src)
                out = Path(tmp) / lib.name
                subprocess.run([cc, *_CFLAGS, str(c_file), "-o", str(out), "-lm"],
                               check=True, capture_output=True, text=True)
                os.replace(out, lib)  # atomic: a concurrent process sees all or nothing
        except (OSError, subprocess.CalledProcessError) as e:
            detail = getattr(e, "stderr", "") or str(e)
            warnings.warn(f"slipopt: compiling {name} failed ({detail.strip()[:200]}); "
                          "using CasADi's virtual machine instead", RuntimeWarning, stacklevel=2)
            return {f.name(): f for f in functions}
    return {f.name(): ca.external(f.name(), str(lib)) for f in functions}
