"""slipopt: model-based control and planning of running robots on the SLIP model, with CasADi.

The front door (each name is loaded on first use, so that ``import slipopt`` stays cheap)::

    import slipopt
    r = slipopt.step(slipopt.Apex(0.0, 1.2, 3.0), slipopt.Control(0.3, 1.0, 1.0, 500, 500))
    slipopt.models.get("momentum_vs").step(apex, control)          # a stance map, same result type
    slipopt.Deadbeat("LSC", "momentum_vs").make_step(apex, target)  # one deadbeat step
    slipopt.Planner("rough").order((10.6, 1.7, 0.0))                # chapter 6

The layers, bottom up (docs/architecture.md): the vocabulary (``layouts``, ``model``, ``steps``,
``terrain``, ``atomic_write``...); ``dynamics``; ``exact`` and ``maps`` side by side, picked by
name through ``models``; ``accuracy`` and ``control``; ``codegen``; ``planning``; the interfaces
``jsonl`` and ``cli``.
"""

from __future__ import annotations

#: the package version; ``pyproject.toml`` reads it from here (one source of truth)
__version__ = "0.1.0"

# public name -> the module (relative to this package) that defines it; ``None``: the module
# of that name itself
_EXPORTS = {
    # the exact simulator and the step vocabulary
    "Apex": "quantities", "Control": "quantities", "Params": "quantities",
    "Segment": "terrain", "Terrain": "terrain",
    "EventState": "results", "Status": "results", "StepResult": "results", "Trajectory": "results",
    "step": "exact.reference", "step_batch": "exact.batch", "BatchResult": "exact.batch",
    "neutral_angle": "exact.neutral", "neutral_angle_batch": "exact.neutral",
    # every model by name (exact or a stance map), and the maps in bulk
    "models": None, "apex_map_batch": "maps.batch",
    # deadbeat control (chapter 5)
    "Deadbeat": "control.deadbeat", "DeadbeatResult": "control.deadbeat",
    "Bounds": "control.bounds", "deadbeat_batch": "control.batch",
    # footstep planning (chapter 6)
    "Planner": "planning.planner",
}
__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'slipopt' has no attribute {name!r}")
    from importlib import import_module

    where = _EXPORTS[name]
    module = import_module(f".{where or name}", __name__)
    value = module if where is None else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
