"""The runtime compile cache: CasADi Functions compiled to C shared libraries, cached on disk,
and called in bulk (``BlockFunction``).

This is how the batch simulator and the maps run fast inside Python; it is not the standalone C
export for robots (``slipopt.codegen``). The generated source is hashed; a library built once is reused by later processes. The cache
folder is ``$SLIPOPT_CACHE`` or ``~/.cache/slipopt``; the compiler is ``$CC``, else gcc or cc.
Without a working compiler, ``BlockFunction`` evaluates the same Function in CasADi's virtual
machine (same numbers, slower) after a warning.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np

__all__ = ["cache_dir", "library", "BlockFunction"]

_CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-math-errno")


def cache_dir() -> Path:
    d = Path(os.environ.get("SLIPOPT_CACHE", Path.home() / ".cache" / "slipopt"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


def library(functions: list[ca.Function], name: str) -> Path | None:
    """Generate one C file holding ``functions`` and compile it to a shared library (cached).

    Returns the library's path, or ``None`` (with a warning) when no compiler works.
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
    if lib.exists():
        return lib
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
                      "using CasADi's virtual machine instead", RuntimeWarning, stacklevel=3)
        return None
    return lib


_P = ctypes.POINTER(ctypes.c_double)


class BlockFunction:
    """A Function evaluated over many points by blocks of compiled C, called through ctypes.

    ``f`` maps column inputs to column outputs; the inputs named in ``shared`` (by their input
    names) are scalars (or columns) common to all points. Point data are ``(n, rows)`` C-contiguous arrays, which is the
    column-major ``rows x n`` layout CasADi's generated code reads and writes, so nothing is
    converted or copied apart from padding the last block. ctypes releases the GIL during the
    call, so blocks run on ``threads`` cores at once. Without a compiler, the same calls go
    through ``Function.map`` in CasADi's virtual machine.
    """

    def __init__(self, f: ca.Function, name: str, block: int = 2048, shared: tuple = (),
                 threads: int | None = None):
        self.f, self.block = f, block
        self.shared = tuple(f.index_in(s) for s in shared)
        self.rows_in = [f.size1_in(i) for i in range(f.n_in())]
        self.rows_out = [f.size1_out(i) for i in range(f.n_out())]
        self.threads = threads or min(os.cpu_count() or 1, 4)
        fm = f.map(f"{f.name()}_blk", "serial", block, list(self.shared), [])
        lib = library([fm], name)
        self._c = None
        self._fm = fm
        if lib is not None:
            dll = ctypes.CDLL(str(lib))
            fn = getattr(dll, fm.name())
            fn.restype = ctypes.c_int
            fn.argtypes = [ctypes.POINTER(_P), ctypes.POINTER(_P), ctypes.POINTER(ctypes.c_longlong),
                           _P, ctypes.c_int]
            work = getattr(dll, fm.name() + "_work")
            sz = [ctypes.c_longlong() for _ in range(4)]
            work(*[ctypes.byref(z) for z in sz])
            self._sizes = [max(z.value, 1) for z in sz]
            self._c, self._dll = fn, dll

    def _worker(self, ins, outs, starts):
        """Evaluate the blocks starting at ``starts``, with this thread's own work memory.

        Full blocks read and write the callers' arrays in place; only a last, partial block
        goes through padded copies.
        """
        n_arg, n_res, n_iw, n_w = self._sizes
        iw = np.zeros(n_iw, dtype=np.int64)
        w = np.zeros(n_w)
        arg, res = (_P * n_arg)(), (_P * n_res)()
        B, n = self.block, outs[0].shape[0]
        iw_p, w_p = iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)), w.ctypes.data_as(_P)
        for i in self.shared:
            arg[i] = ins[i].ctypes.data_as(_P)
        for s0 in starts:
            s1 = min(s0 + B, n)
            full = s1 - s0 == B
            blk_out = [o[s0:s1] if full else np.empty((B, o.shape[1])) for o in outs]
            keep = []  # padded copies stay alive until the call returns
            for i, a in enumerate(ins):
                if i not in self.shared:
                    keep.append(a[s0:s1] if full else _pad(a[s0:s1], B))
                    arg[i] = keep[-1].ctypes.data_as(_P)
            for i, a in enumerate(blk_out):
                res[i] = a.ctypes.data_as(_P)
            if self._c(arg, res, iw_p, w_p, 0):
                raise RuntimeError(f"{self.f.name()} failed in generated code")
            if not full:
                for o, r in zip(outs, blk_out):
                    o[s0:s1] = r[: s1 - s0]

    def __call__(self, *inputs) -> list[np.ndarray]:
        """Evaluate at ``n`` points: mapped inputs ``(n, rows)``, shared ones scalars or
        ``(rows,)``; returns one ``(n, rows)`` array per output."""
        n = None
        ins = []
        for i, a in enumerate(inputs):
            a = np.asarray(a, dtype=float)
            if i in self.shared:
                ins.append(np.ascontiguousarray(np.broadcast_to(a, (self.rows_in[i],))))
            else:
                a = np.ascontiguousarray(a.reshape(a.shape[0], -1))
                n = a.shape[0] if n is None else n
                if a.shape != (n, self.rows_in[i]):
                    raise ValueError(f"input {i} of {self.f.name()} must be ({n}, {self.rows_in[i]}), "
                                     f"got {a.shape}")
                ins.append(a)
        outs = [np.empty((n, r)) for r in self.rows_out]
        starts = list(range(0, n, self.block))
        if self._c is None:
            for s0 in starts:
                s1 = min(s0 + self.block, n)
                res = self._fm(*[a if i in self.shared else _pad(a[s0:s1], self.block).T
                                 for i, a in enumerate(ins)])
                res = res if isinstance(res, (list, tuple)) else [res]
                for o, r in zip(outs, res):
                    o[s0:s1] = np.asarray(r.full()).T[: s1 - s0]
            return outs
        k = min(self.threads, len(starts))
        if k <= 1:
            self._worker(ins, outs, starts)
        else:
            with ThreadPoolExecutor(k) as ex:
                list(ex.map(lambda j: self._worker(ins, outs, starts[j::k]), range(k)))
        return outs


def _pad(a, B):
    if a.shape[0] == B:
        return a
    return np.ascontiguousarray(np.concatenate([a, np.repeat(a[-1:], B - a.shape[0], axis=0)]))
