"""slipopt: model-based control and planning of running robots on the SLIP model, with CasADi.

The exact simulator (``step``, ``step_batch``), neutral angles, the model types and the terrain
are exported here (loaded on first use, so that ``import slipopt`` stays cheap). The layers,
bottom up (docs/architecture.md): ``layouts``, ``model``, ``steps``, ``terrain``; ``dynamics``;
``exact`` and ``maps`` side by side, picked by name through ``models``; ``control``; ``codegen``;
``planning``; the interfaces ``jsonl`` and ``cli``.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys

__version__ = "0.1.0"

_EXPORTS = {
    "Apex": "model", "Control": "model", "Params": "model",
    "Segment": "terrain", "Terrain": "terrain",
    "EventState": "steps", "Status": "steps", "StepResult": "steps", "Trajectory": "steps",
    "step": "exact.reference", "step_batch": "exact.batch", "BatchResult": "exact.batch",
    "neutral_angle": "exact.neutral", "neutral_angle_batch": "exact.neutral",
}
__all__ = list(_EXPORTS)

#: modules that moved, by their earlier names: both names import the same module
MOVED = {
    "slipopt.flight": "slipopt.dynamics.flight",
    "slipopt.coordinates": "slipopt.dynamics.coordinates",
    "slipopt.stance": "slipopt.maps",
    "slipopt.stance.dynamics": "slipopt.dynamics.stance",
    "slipopt.stance.base": "slipopt.maps.base",
    "slipopt.stance.common": "slipopt.maps.common",
    "slipopt.stance.geyer": "slipopt.maps.geyer",
    "slipopt.stance.gravity": "slipopt.maps.gravity",
    "slipopt.stance.momentum": "slipopt.maps.momentum",
    "slipopt.stance.schwind": "slipopt.maps.schwind",
    "slipopt.registry": "slipopt.models",
    "slipopt.exact.results": "slipopt.steps",
    "slipopt.demo": "slipopt.examples.demo",
}


class _MovedFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports a module under its earlier name as the very same module object."""

    def find_spec(self, name, path=None, target=None):
        if name in MOVED:
            return importlib.util.spec_from_loader(name, self)
        return None

    def create_module(self, spec):
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module):
        pass


if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
    # first, so that an old name never loads a second copy of a moved file
    sys.meta_path.insert(0, _MovedFinder())


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'slipopt' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
