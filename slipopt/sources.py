"""Which of slipopt's source files a module depends on, and a hash of them: the key of
everything slipopt caches on disk (compiled kernels, ``jit``; the SLIP's policy templates).

A module depends on itself, on every slipopt module it imports, at any depth (also the imports
inside functions, which run later but run), and on the C sources and headers beside any of them
(``exact/step_rows.c``, ``control/slipopt_deadbeat.c``...), which the modules compile. A
package's ``__init__`` counts where a name is taken from it (``from ..maps import
apex_map_batch``), not where an import only passes through it (``from ..maps.batch import
...``): slipopt's ``__init__``s re-export and register nothing, so the code they run on the
way defines nothing a kernel is made of. The imports are read from the syntax tree, not by
importing, so a key costs no import and sees a function-level import before it runs. A cache
keyed this way survives an edit of any file its module does not depend on: an edit in
``planning/`` leaves the maps' and the deadbeat's kernels warm.
"""

from __future__ import annotations

import ast
import hashlib
from functools import cache
from pathlib import Path

__all__ = ["ROOT", "dependencies", "sources_hash"]

#: the package folder (``slipopt/``)
ROOT = Path(__file__).resolve().parent
_PACKAGE = "slipopt"
#: what else a module's folder holds that its code compiles or reads as source
_BESIDE = (".c", ".h")


def _file_of(module: str, root: Path) -> Path | None:
    """The file of ``module`` (``slipopt.a.b``) under ``root``, or None when it is not there
    (a name imported from a module, not a module)."""
    parts = module.split(".")[1:]
    if not parts:
        return root / "__init__.py"
    p = root.joinpath(*parts)
    if (p / "__init__.py").is_file():
        return p / "__init__.py"
    f = p.with_suffix(".py")
    return f if f.is_file() else None


def _imports(path: Path, module: str, root: Path) -> set[str]:
    """The slipopt modules ``path`` (the module ``module``) imports anywhere in its code."""
    tree = ast.parse(path.read_bytes(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == _PACKAGE)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.split(".")[0] != _PACKAGE:
                continue
            # ``from . import x`` names the module ``x``; ``from .m import f`` a name of ``m``
            subs = {f"{name}.{a.name}" for a in node.names if _file_of(f"{name}.{a.name}", root) is not None}
            found.update(subs)
            if len(subs) < len(node.names):
                found.add(name)
    return found


def dependencies(module: str, root: Path | None = None) -> list[Path]:
    """The files ``module`` (``"slipopt.maps.batch"``) depends on (module docstring), sorted,
    under ``root`` (default: this package's folder)."""
    root = ROOT if root is None else Path(root)
    seen: set[str] = set()
    todo = [module]
    files: set[Path] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        f = _file_of(name, root)
        if f is None:
            continue
        files.add(f)
        files.update(p for p in f.parent.iterdir() if p.suffix in _BESIDE and p.is_file())
        todo.extend(_imports(f, name, root) - seen)
    return sorted(files)


@cache
def _hash(module: str, root: Path) -> str:
    h = hashlib.sha256()
    for f in dependencies(module, root):
        h.update(str(f.relative_to(root)).encode())
        h.update(b"\0")
        h.update(f.read_bytes())
    return h.hexdigest()


def sources_hash(module: str, root: Path | None = None) -> str:
    """A hash of the names and contents of the files ``module`` depends on (``dependencies``);
    computed once per process."""
    return _hash(module, ROOT if root is None else Path(root).resolve())
