"""Plants: what a controller's controls are applied to, one stride at a time.

A plant is any object with ``reset(apex)`` and ``stride(control) -> PlantStride`` (``Plant``):
the exact SLIP (``ExactSLIP``, the ideal), or a higher-fidelity model: the planar MuJoCo hopper
(``MujocoHopper``, with ``HopperSettings``; the ``mujoco`` extra). ``track`` runs a
controller on a plant through a sequence of apex targets, with a model-mismatch correction
(``correction``) between the controller's prediction and what the plant did.
"""

from __future__ import annotations

from .base import Plant, PlantStride
from .compensated import Compensated
from .correction import Bias, Correction, NoCorrection, Ratio, get_correction
from .ideal import ExactSLIP
from .leg_model import LegMassAware
from .mjcf import HopperSettings
from .mujoco_hopper import MujocoHopper
from .track import Track, track

__all__ = ["Plant", "PlantStride", "Compensated", "ExactSLIP", "LegMassAware", "MujocoHopper", "HopperSettings",
           "Correction", "NoCorrection", "Bias", "Ratio", "get_correction", "Track", "track"]
