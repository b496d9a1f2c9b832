"""Atomic file writes: results appear whole or not at all, even if a run is interrupted.

A write goes to a temporary file ``.slipopt-*.tmp*`` beside its target and is renamed onto it
when complete; an interrupted write leaves only such a file, which ``remove_stale`` clears.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "remove_stale"]

_PREFIX = ".slipopt-"


@contextmanager
def atomic_path(path, suffix: str = ""):
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    ``suffix`` keeps the ending writers insist on (``np.savez`` adds ``.npz`` otherwise).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=_PREFIX, suffix=".tmp" + suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def remove_stale(folder) -> int:
    """Remove the temporary files interrupted writes left in ``folder``; returns how many."""
    n = 0
    for p in Path(folder).glob(_PREFIX + "*.tmp*"):
        try:
            p.unlink()
            n += 1
        except OSError:
            pass
    return n
