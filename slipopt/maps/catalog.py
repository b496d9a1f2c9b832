"""The stance maps by name: the catalogue every interface looks a map up in."""

from __future__ import annotations

from .base import StanceMap
from .geyer import Geyer, SimpleVS
from .gravity import Gravity, GravityVS
from .momentum import Momentum, MomentumVS
from .near_exact import NearExact
from .schwind import IterativeVS, Schwind
from .split import Split, SplitVS

__all__ = ["MAPS", "ITERATIVE", "get_map"]

#: every stance map by model name, in the order ``slipopt models`` lists them
MAPS: dict[str, type[StanceMap]] = {cls.name: cls for cls in (
    Geyer, Schwind, Gravity, SimpleVS, IterativeVS, GravityVS, Momentum, MomentumVS, Split, SplitVS,
    NearExact)}
#: maps that take options (``iterations``, ``bottom``, ``xi_touchdown``, ``zeroth``)
ITERATIVE = ("schwind", "iterative_vs")


def get_map(name: str, **options) -> StanceMap:
    """The stance map ``name``; options go to iterative maps (``iterations``, ``bottom``, ...)."""
    if not isinstance(name, str) or name not in MAPS:
        raise ValueError(f"unknown stance map {name!r}; known: {', '.join(MAPS)}")
    if options and name not in ITERATIVE:
        raise ValueError(f"stance map {name!r} takes no options, got {sorted(options)}")
    return MAPS[name](**options)
