"""The runtime compile cache: CasADi Functions compiled to C shared libraries, cached on disk,
and evaluated over the rows of numpy arrays (``RowKernel``).

This is how the batch simulator and the maps run fast inside Python; it is not the standalone C
export for robots (``slipopt.codegen``). A library is named by a key computed without building
any symbolic graph: the kernel's name and options, a hash of slipopt's own source files, the
CasADi version, the compiler flags and the machine. A library built once is reused by later
processes; the graph is built (and the C generated) only on a cache miss. The source hash
covers the files the kernel's module depends on (``slipopt.sources``), not the whole tree: an
edit elsewhere leaves the kernel warm. Processes that miss the same library at once (the
test suite's workers) take turns on a lock: one compiles, the others load its library. The
cache folder is ``$SLIPOPT_CACHE`` or ``~/.cache/slipopt``; the compiler is ``$CC``, else gcc
or cc. Without a working compiler, callers fall back to CasADi's virtual machine after a
warning.

A row kernel evaluates a Function on ``n`` points held as ``(n, rows)`` C-contiguous arrays
(the column-major ``rows x n`` layout CasADi's code reads and writes): a C loop over the rows,
with no padding and no block size, so one point costs one evaluation. ctypes releases the GIL,
so large calls run on both cores.
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from .atomic_write import pending
from .cache_files import dump_checked, load_checked, matches, record_of, warn_damaged
from .sources import sources_hash

__all__ = ["cache_dir", "file_lock", "source_key", "cflags", "quick_above", "LARGE_SOURCE", "Library", "compiled",
           "stop_compilers", "RowKernel", "rows_driver", "write_function", "run_rows", "threads", "CFLAGS",
           "C_OPTIONS"]

CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-math-errno", "-fno-trapping-math",
          "-fno-semantic-interposition")
#: above this many bytes of C a library is compiled at ``-O1``: gcc's -O2 and -O3 passes take
#: time far more than linear in CasADi's long straight-line functions (the near-exact map's
#: deadbeat, 5.9 MB: 21 s at -O1, 42 s at -O3) and make their solves 0-8 % faster
#: (``benchmarks/bench_compile.py``); the small kernels (maps, the exact step) keep -O3
LARGE_SOURCE = 512 * 1024
#: the code generator's options for all C slipopt writes: the runtime kernels here, the deadbeat
#: driver's Functions (``control.driver``) and the standalone export (``codegen.export``), so
#: that generated names and types are the same whatever writes them (the header is written
#: beside the source; the source is the same with or without it)
C_OPTIONS: dict[str, str | bool] = {"casadi_real": "double", "casadi_int": "long long int",
                                    "with_header": True}
# below this many rows a call runs in the calling thread
_THREAD_MIN_ROWS = 256
_P = ctypes.POINTER(ctypes.c_double)
_VP = ctypes.c_void_p
_LL = ctypes.POINTER(ctypes.c_longlong)


#: the private temporary folder used instead of each cache folder that cannot be used
_FALLBACK: dict[str, Path] = {}


def cache_dir() -> Path:
    """The cache folder: ``$SLIPOPT_CACHE`` (an empty value means the default), else
    ``~/.cache/slipopt``, made if missing. A folder that cannot be made or written (the name of
    a file, an unwritable place, a read-only home) is replaced, after one warning naming it, by
    a private temporary folder for the rest of the process (removed at its exit): the kernels
    are compiled there and used as usual, and the next run compiles them again."""
    given = os.environ.get("SLIPOPT_CACHE") or ""
    try:
        d = Path(given) if given else Path.home() / ".cache" / "slipopt"
        d.mkdir(parents=True, exist_ok=True)
        if not os.access(d, os.W_OK | os.X_OK):
            raise PermissionError(f"folder {str(d)!r} is not writable")
        return d
    except (OSError, RuntimeError) as e:  # RuntimeError: no home folder to expand
        where = given or "~/.cache/slipopt"
        if where not in _FALLBACK:
            import atexit

            tmp = Path(tempfile.mkdtemp(prefix="slipopt-cache-"))
            atexit.register(shutil.rmtree, tmp, True)
            _FALLBACK[where] = tmp
            why = getattr(e, "strerror", None) or str(e)
            warnings.warn(f"slipopt: cannot use the cache folder {where!r} ({why}); compiling into a "
                          f"temporary folder for this run (set SLIPOPT_CACHE to a writable folder)",
                          RuntimeWarning, stacklevel=2)
        return _FALLBACK[where]


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")


def quick_above() -> int | None:
    """``$SLIPOPT_QUICK_ABOVE``: libraries of more bytes of C than this compile at ``-O0``
    (unset or empty: none). gcc builds CasADi's long straight-line functions 4-6x faster at
    ``-O0`` and they solve about 1.5x slower (the exact LSC: 1.4 -> 2.2 ms), with the same IEEE
    arithmetic (no fast-math at any level): for runs that build more than they solve, as the
    test suite (``tests/conftest.py``)."""
    given = os.environ.get("SLIPOPT_QUICK_ABOVE") or ""
    if not given:
        return None
    if not (given.isascii() and given.isdigit()):
        raise ValueError(f"SLIPOPT_QUICK_ABOVE={given!r}: must be a whole number of bytes of C (or unset)")
    return int(given)


def cflags(source_bytes: int) -> tuple[str, ...]:
    """The compiler flags of a library of ``source_bytes`` bytes of C: ``CFLAGS``, at ``-O1``
    over ``LARGE_SOURCE`` and at ``-O0`` over ``quick_above()``."""
    quick = quick_above()
    if quick is not None and source_bytes > quick:
        return tuple("-O0" if f == "-O3" else f for f in CFLAGS)
    if source_bytes <= LARGE_SOURCE:
        return CFLAGS
    return tuple("-O1" if f == "-O3" else f for f in CFLAGS)


@cache
def source_key(module: str) -> str:
    """A hash of everything a kernel built by ``module`` (``"slipopt.maps.batch"``) depends on
    apart from its own options: the source files ``module`` depends on
    (``sources.dependencies``: its formulas and drivers), CasADi's version, the flags, the
    compiler and the machine."""
    import casadi as ca

    h = hashlib.sha256(sources_hash(module).encode())
    h.update(" ".join([*CFLAGS, str(LARGE_SOURCE), str(quick_above()), ca.CasadiMeta.version(),
                       platform.machine(), str(_compiler())]).encode())
    return h.hexdigest()[:16]


_CORES = max(1, min(os.cpu_count() or 1, 4))


def threads() -> int:
    """Threads a large call is spread over: the machine's cores, at most 4."""
    return _CORES


@dataclass
class Library:
    """A loaded compiled kernel library and its metadata (whatever its writer recorded)."""

    dll: ctypes.CDLL
    meta: dict
    path: Path


_LOADED: dict[str, Library] = {}
_LOCK = threading.Lock()


def compiled(name: str, options: tuple, write: Callable[[Path], dict], module: str,
             what: str | None = None) -> Library | None:
    """The library ``name`` for ``options``, compiled on a cache miss.

    ``write(folder)`` writes C sources into ``folder`` and returns the metadata to keep, with
    ``"sources"`` listing the files to compile; it is only called on a miss. ``module`` is the
    module whose code ``write`` runs (``source_key``: the library is rebuilt when a file it
    depends on changes); ``what`` says what it is, for the notice a compile gives on a terminal.
    The library and its metadata are checked against the record kept with them
    (``cache_files``) before the library is loaded: a damaged one is built again, after a
    warning. Returns ``None`` (with a warning) when no compiler works.
    """
    key = hashlib.sha256(repr((name, options, source_key(module))).encode()).hexdigest()[:16]
    lib = cache_dir() / f"{name}_{key}.so"
    meta_path = lib.with_suffix(".json")
    with _LOCK:
        if str(lib) in _LOADED:
            return _LOADED[str(lib)]
        meta = _checked(lib, meta_path)
        if meta is None:
            with file_lock(lib.with_suffix(".lock")):
                # another process may have built (or mended) it while this one waited
                meta = _checked(lib, meta_path, warn=False)
                if meta is None:
                    if not _build(name, write, lib, meta_path, what or name):
                        return None
                    meta = _checked(lib, meta_path, warn=False)
                    if meta is None:  # unreadable just after its own write: a disk fault
                        return None
        loaded = Library(ctypes.CDLL(str(lib)), meta, lib)
        _LOADED[str(lib)] = loaded
        return loaded


def _checked(lib: Path, meta_path: Path, warn: bool = True) -> dict | None:
    """The metadata of the cached library ``lib`` if it and the library match their records
    (``cache_files``); None if there is none, or (removed, after a warning) if either is
    damaged."""
    if not lib.exists() and not meta_path.exists():
        return None
    record = load_checked(meta_path)
    if record is not None and matches(lib, record.get("library")) and isinstance(record.get("meta"), dict):
        meta: dict = record["meta"]
        return meta
    if warn:
        warn_damaged("library", lib)
    for f in (lib, meta_path):
        f.unlink(missing_ok=True)
    return None


@contextmanager
def file_lock(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (created if missing) across processes."""
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


#: the compilers running now (``stop_compilers``)
_COMPILERS: set[subprocess.Popen] = set()


def stop_compilers() -> None:
    """Stop every compiler a build of this process is waiting for (a command interrupted:
    no compiler outlives it)."""
    for p in list(_COMPILERS):
        try:
            p.kill()
            p.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            pass


def _compile(cmd: list[str]) -> None:
    """Run the compiler ``cmd``, known to ``stop_compilers`` while it runs."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _COMPILERS.add(p)
    try:
        out, err = p.communicate()
    finally:
        _COMPILERS.discard(p)
    if p.returncode:
        raise subprocess.CalledProcessError(p.returncode, cmd, out, err)


def _notice(what: str) -> None:
    """One line on a terminal before a compile (about a second to a minute, once per machine
    and source change): a newcomer waiting sees why. Nothing when standard error is not a
    terminal (a pipe, a file, the tests)."""
    from .terminal import on_terminal

    if on_terminal():
        try:
            sys.stderr.write(f"slipopt: compiling {what}, once (cached in {cache_dir()})\n")
            sys.stderr.flush()
        except (OSError, ValueError):
            pass


def _build(name, write, lib: Path, meta_path: Path, what: str) -> bool:
    cc = _compiler()
    try:
        if cc is None:
            raise OSError("no C compiler found (set CC)")
        _notice(what)
        with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp, pending(tmp):
            meta = write(Path(tmp))
            sources = [str(Path(tmp) / s) for s in meta["sources"]]
            out = Path(tmp) / lib.name
            size = sum(os.path.getsize(s) for s in sources)
            _compile([cc, *cflags(size), *sources, "-o", str(out), "-lm"])
            tmp_meta = Path(tmp) / meta_path.name
            dump_checked(tmp_meta, {"meta": meta, "library": record_of(out)})
            # atomic: a concurrent process sees all or nothing; the metadata last
            os.replace(out, lib)
            os.replace(tmp_meta, meta_path)
    except (OSError, subprocess.CalledProcessError) as e:
        detail = getattr(e, "stderr", "") or str(e)
        warnings.warn(f"slipopt: compiling {name} failed ({detail.strip()[:200]}); "
                      "using CasADi's virtual machine instead", RuntimeWarning, stacklevel=4)
        return False
    return True


_ROWS_DRIVER = r"""
#include <stdlib.h>

/* Evaluate {f} on rows i0 <= i < i1: input k of row i at in[k] + i * in_stride[k]
   (stride 0: shared by every row), output k at out[k] + i * out_stride[k]. */
CASADI_SYMBOL_EXPORT int {f}_rows(const casadi_real** in, const long long* in_stride,
                                  casadi_real** out, const long long* out_stride,
                                  long long i0, long long i1) {{
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  {f}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  if (sz_arg < {n_in}) sz_arg = {n_in};
  if (sz_res < {n_out}) sz_res = {n_out};
  const casadi_real** arg = malloc(sizeof(casadi_real*) * sz_arg);
  casadi_real** res = malloc(sizeof(casadi_real*) * sz_res);
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  int flag = 0;
  if (!arg || !res || !iw || !w) flag = 2;
  for (long long i = i0; i < i1 && !flag; ++i) {{
    for (int k = 0; k < {n_in}; ++k) arg[k] = in[k] + i * in_stride[k];
    for (int k = 0; k < {n_out}; ++k) res[k] = out[k] + i * out_stride[k];
    flag = {f}(arg, res, iw, w, 0);
  }}
  free(arg); free(res); free(iw); free(w);
  return flag;
}}
"""


def rows_driver(f) -> str:
    """The C of ``{name}_rows``, which evaluates the generated Function ``f`` over rows."""
    return _ROWS_DRIVER.format(f=f.name(), n_in=f.n_in(), n_out=f.n_out())


def write_function(f, folder: Path, file: str, extra_c: str = "") -> list[Path]:
    """Generate ``f`` (a Function or a list of them, with their dependencies) into ``folder /
    file`` and its header with ``C_OPTIONS``, ``extra_c`` appended: the one writer of
    generated C (the runtime kernels, the deadbeat driver's Functions, the standalone export).
    Each file appears whole (written in a temporary folder beside it, then moved); a failure
    of the code generator (a full disk) is an ``OSError`` naming ``folder``. Returns the paths
    written."""
    import errno

    import casadi as ca

    cg = ca.CodeGenerator(file, dict(C_OPTIONS))
    for g in (f if isinstance(f, (list, tuple)) else [f]):
        cg.add(g)
    folder = Path(folder)
    written = []
    with tempfile.TemporaryDirectory(dir=folder, prefix=".slipopt-") as tmp, pending(tmp):
        try:
            cg.generate(tmp + os.sep)
        except RuntimeError as e:  # CasADi reports a failed write as its own assertion
            raise OSError(errno.EIO, f"the code generator could not write {file} ({str(e).strip()[-120:]})",
                          str(folder)) from None
        for src in sorted(Path(tmp).iterdir()):
            if src.name == file and extra_c:
                with open(src, "a") as fh:
                    fh.write(extra_c)
            os.replace(src, folder / src.name)
            written.append(folder / src.name)
    return written


def _signature(f) -> dict:
    return {"name": f.name(), "name_in": list(f.name_in()), "name_out": list(f.name_out()),
            "rows_in": [f.size1_in(i) for i in range(f.n_in())],
            "rows_out": [f.size1_out(i) for i in range(f.n_out())]}


_POOL: ThreadPoolExecutor | None = None


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(threads(), thread_name_prefix="slipopt-kernel")
    return _POOL


def run_rows(call: Callable[[int, int], int], n: int, what: str) -> None:
    """``call(i0, i1)`` over ``[0, n)``: in this thread for small ``n``, else split over the
    kernel threads; ``RuntimeError`` if any part fails."""
    k = threads()
    if n < _THREAD_MIN_ROWS or k == 1:
        flags = [call(0, n)]
    else:
        # more parts than threads: rows differ in cost, and the parts even it out
        edges = np.linspace(0, n, 4 * k + 1).astype(int)
        flags = list(_pool().map(lambda j: call(int(edges[j]), int(edges[j + 1])), range(4 * k)))
    if any(flags):
        raise RuntimeError(f"{what} failed in generated code (flag {max(flags)})")


class RowKernel:
    """A Function evaluated over the rows of numpy arrays by compiled C (module docstring).

    ``build()`` returns the Function; it is called only when the library must be compiled, or
    to fall back to the virtual machine. ``options`` name the Function's definition in the cache
    key, ``module`` the module ``build`` runs in (``compiled``); ``shared`` names the inputs
    common to every row.
    """

    def __init__(self, name: str, options: tuple, build: Callable, module: str, shared: tuple = (),
                 what: str | None = None):
        self.name, self._build, self._f = name, build, None

        def write(folder: Path) -> dict:
            f = self.function
            meta = _signature(f)
            write_function(f, folder, f"{name}.c", rows_driver(f))
            return dict(meta, sources=[f"{name}.c"])

        self.lib = compiled(name, options, write, module, what)
        meta = self.lib.meta if self.lib is not None else _signature(self.function)
        self.name_in, self.name_out = meta["name_in"], meta["name_out"]
        self.rows_in, self.rows_out = meta["rows_in"], meta["rows_out"]
        self.shared = tuple(self.name_in.index(s) for s in shared)
        self._c = None
        if self.lib is not None:
            fn = getattr(self.lib.dll, meta["name"] + "_rows")
            fn.restype = ctypes.c_int
            fn.argtypes = [ctypes.POINTER(_VP), _LL, ctypes.POINTER(_VP), _LL, ctypes.c_longlong,
                           ctypes.c_longlong]
            self._c = fn
        self._in_s = (ctypes.c_longlong * len(self.rows_in))(
            *[0 if i in self.shared else r for i, r in enumerate(self.rows_in)])
        self._out_s = (ctypes.c_longlong * len(self.rows_out))(*self.rows_out)

    @property
    def function(self):
        """The CasADi Function (built on first use)."""
        if self._f is None:
            self._f = self._build()
        return self._f

    @property
    def compiled(self) -> bool:
        return self._c is not None

    def __call__(self, *inputs) -> list[np.ndarray]:
        """Evaluate at ``n`` points: per-row inputs ``(n, rows)`` (or ``(n,)`` for one row),
        shared ones scalars or ``(rows,)``; returns one ``(n, rows)`` array per output."""
        ins, n = [], None
        for i, a in enumerate(inputs):
            if i in self.shared:
                a = np.asarray(a, dtype=float)
                ins.append(a.reshape(1).copy() if a.size == 1 and self.rows_in[i] == 1 else
                           np.ascontiguousarray(np.broadcast_to(a, (self.rows_in[i],))))
                continue
            a = np.ascontiguousarray(a, dtype=float)
            a = a.reshape(a.shape[0], -1)
            n = a.shape[0] if n is None else n
            if a.shape != (n, self.rows_in[i]):
                raise ValueError(f"input {self.name_in[i]!r} of {self.name} must be "
                                 f"({n}, {self.rows_in[i]}), got {a.shape}")
            ins.append(a)
        n = 1 if n is None else n
        outs = [np.empty((n, r)) for r in self.rows_out]
        if self._c is None:
            return self._vm(ins, outs, n)
        in_p = (_VP * len(ins))(*[a.ctypes.data for a in ins])
        out_p = (_VP * len(outs))(*[a.ctypes.data for a in outs])
        in_s, out_s, c_fn = self._in_s, self._out_s, self._c
        run_rows(lambda i0, i1: c_fn(in_p, in_s, out_p, out_s, i0, i1), n, self.name)
        return outs

    def _vm(self, ins, outs, n):
        from .symbolic import mapped

        fm = mapped(self.function, n)
        args = [a if i in self.shared else a.T for i, a in enumerate(ins)]
        res = fm(*args)
        res = res if isinstance(res, (list, tuple)) else [res]
        for o, r in zip(outs, res, strict=True):
            o[:] = np.asarray(r.full()).T
        return outs
