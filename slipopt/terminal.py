"""Where slipopt speaks to a person: progress bars and one-line notices go to standard error
only when it is a terminal. Kept apart from the runner so the compile cache (``jit``) can ask
without depending on the study machinery (a kernel's key covers what its builder imports).
"""

from __future__ import annotations

import sys

__all__ = ["on_terminal"]


def on_terminal() -> bool:
    """Whether standard error is a terminal, where progress bars and notices go (not when it
    is a pipe, a file, or closed: ``2>&-`` leaves ``sys.stderr`` None)."""
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (OSError, ValueError):
        return False
