"""The analytic stance maps and the apex return maps built on them (chapters 2 and 3).

Each map is written once as CasADi SX (``geyer``, ``gravity``, ``schwind``, ``momentum``, on the
shared pieces of ``common`` and the interface of ``base``); ``functions`` turns a map into named
``casadi.Function`` objects, ``apex_map_batch`` evaluates its apex return map at many points
through compiled C, and ``map_step`` predicts one step as a ``StepResult``. A map is one kind of
*model* (``slipopt.models``): the exact simulator is the other.
"""

from .base import StanceMap
from .batch import MapBatch, apex_map_batch
from .catalog import ITERATIVE, MAPS, get_map
from .functions import MapFunctions, functions, functions_of
from .map_step import map_step

__all__ = ["StanceMap", "MAPS", "ITERATIVE", "get_map", "functions", "functions_of",
           "MapFunctions", "apex_map_batch", "MapBatch", "map_step"]
