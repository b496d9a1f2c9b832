"""Code generation: slipopt's maps and controllers as standalone C for robots without Python
(``standalone``, written through ``export``), and generated code used from Python
(``external``: ``casadi.external`` on the system compiler's output).

The runtime compile cache that makes the batch simulator and the maps fast inside Python is a
different thing and lives in ``slipopt.jit``.
"""

from .export import CEntry, write_c
from .external import compiled_function, compiled_map
from .standalone import generate

__all__ = ["CEntry", "write_c", "generate", "compiled_function", "compiled_map"]
