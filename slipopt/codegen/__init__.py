"""Code generation: slipopt's maps and controllers as standalone C, for robots without Python
(``export``).

The runtime compile cache that makes the batch simulator and the maps fast inside Python is a
different thing and lives in ``slipopt.jit``; its names are re-exported here for code written
against earlier versions (``from slipopt.codegen import BlockFunction``).
"""

from ..jit import BlockFunction, cache_dir, library
from .export import CEntry, write_c

__all__ = ["CEntry", "write_c", "BlockFunction", "cache_dir", "library"]
