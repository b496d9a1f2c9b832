"""Which cheaper problem starts which deadbeat problem's cold solve in C (``gauss_newton.Guide``).

A map with a ``guide`` (``StanceMap.guide``: ``momentum_vs`` has ``simple_vs``, ``momentum``
has ``geyer``) starts from the guide's point: Gauss-Newton on the guide from its grid's best
point for a few iterations (``c_solver.GUESS_ITER``), then on the map itself; only if that
does not reach the target does the map's own grid follow. The guide's grid costs a fifth of the
map's, and its point is a few iterations from the map's root. The exact problem starts from its
guide map's whole solve (``EXACT_GUIDE``, itself guided) with the stance durations.

The statuses do not depend on the start: every answer is judged from itself (``judge``), and
where the solution is unique every start that reaches it gives the same control.
"""

from __future__ import annotations

from ..maps.catalog import get_map
from .gauss_newton import Guide
from .modes import Mode
from .problem import map_problem

__all__ = ["EXACT_GUIDE", "guide_of", "map_guide"]

#: the map whose solution starts the exact-dynamics controller
EXACT_GUIDE = "momentum_vs"


def map_guide(mode: Mode, model: str, full: bool = False) -> Guide:
    """``mode``'s problem on the map ``model`` (default options) as a guide, with the map's own
    guide below it; ``full``: its whole solve is used (``Guide.full``)."""
    method = get_map(model)
    key = ("map", mode.name) + method.key()
    return Guide("slipopt_db_" + "_".join(str(k) for k in key), key,
                 lambda: map_problem(mode, method), guide_of(mode, model), full)


def guide_of(mode: Mode, model: str) -> Guide | None:
    """The guide of ``mode``'s problem on ``model`` (a map's name or ``"exact"``), or None."""
    if model == "exact":
        return map_guide(mode, EXACT_GUIDE, full=True)
    name = get_map(model).guide
    # the free mode's least effort is a local minimum of sqpmethod from Gauss-Newton's answer:
    # from a guide's point it found a worse one (legs 9 cm short where the grid's rest-length
    # starts keep them at l0), so the free mode starts from the grid alone
    if name is None or mode.least_effort or (mode.two_phase and not get_map(name).two_phase):
        return None
    return map_guide(mode, name)
