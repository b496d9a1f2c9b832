"""Registry of step models reachable by name (``slipopt models``, ``"model"`` in ``slipopt step``).

Each entry maps a request (apex, control, params, terrain, extra options) to a JSON-ready dict
with the fields of ``StepResult.as_dict``. Later modules register their maps here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .exact.reference import step
from .maps import ITERATIVE, METHODS, map_step
from .model import Apex, Control, Params
from .terrain import Terrain

__all__ = ["ModelEntry", "MODELS", "register", "get"]


@dataclass(frozen=True)
class ModelEntry:
    """A named step model: ``run(apex, control, params, terrain, options) -> dict``."""

    name: str
    description: str
    run: Callable[[Apex, Control, Params, Terrain, dict], dict]
    options: tuple[str, ...] = ()


MODELS: dict[str, ModelEntry] = {}


def register(entry: ModelEntry) -> None:
    MODELS[entry.name] = entry


def get(name) -> ModelEntry:
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(MODELS)}")
    return MODELS[name]


def _exact(apex, control, params, terrain, options):
    return step(apex, control, params, terrain, clearance=options.get("clearance")).as_dict()


def _map_runner(name):
    def run(apex, control, params, terrain, options):
        return map_step(name, apex, control, params, terrain, **options).as_dict()
    return run


register(ModelEntry("exact", "exact hybrid SLIP dynamics: analytic flight, DOP853 stance "
                    "(rtol 1e-12) with exact events, on any piecewise-flat terrain",
                    _exact, ("clearance",)))

for _name, _cls in METHODS.items():
    register(ModelEntry(_name, _cls.description, _map_runner(_name),
                        ("clearance", "iterations", "bottom") if _name in ITERATIVE else ("clearance",)))
