"""Plants: what a controller's controls are applied to, one stride at a time.

A plant is any object with ``reset(apex)`` and ``stride(control) -> PlantStride`` (``Plant``):
the exact SLIP (``ExactSLIP``, the ideal), or a higher-fidelity model: the planar MuJoCo hopper
(``MujocoHopper``, with ``HopperSettings``; the ``mujoco`` extra). ``track`` runs a
controller on a plant through a sequence of apex targets, with a model-mismatch correction
(``correction``) between the controller's prediction and what the plant did.

Each name is loaded on first use (as the front door's), so that importing the package, or a
module that names ``Plant`` (the planner), costs no simulator: the command line's start-up.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as the type checker sees them; at run time each on first use
    from .base import Plant, PlantStride
    from .compensated import Compensated, compensated_for_leg
    from .correction import Bias, Correction, NoCorrection, Ratio, get_correction
    from .ideal import ExactSLIP
    from .leg_model import LegMassAware
    from .mjcf import HopperSettings
    from .mujoco_hopper import MujocoHopper
    from .track import Track, track

#: public name -> the module (relative to this package) that defines it
_EXPORTS = {
    "Plant": "base", "PlantStride": "base", "Compensated": "compensated",
    "compensated_for_leg": "compensated", "ExactSLIP": "ideal",
    "LegMassAware": "leg_model", "MujocoHopper": "mujoco_hopper", "HopperSettings": "mjcf",
    "Correction": "correction", "NoCorrection": "correction", "Bias": "correction", "Ratio": "correction",
    "get_correction": "correction", "Track": "track", "track": "track",
}
__all__ = ["Plant", "PlantStride", "Compensated", "compensated_for_leg", "ExactSLIP", "LegMassAware", "MujocoHopper",
           "HopperSettings", "Correction", "NoCorrection", "Bias", "Ratio", "get_correction", "Track", "track"]


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'slipopt.plants' has no attribute {name!r}")
    value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
