"""Which cheaper problem starts which deadbeat problem's cold solve in C (``gauss_newton.Guide``).

A map with a ``guide`` (``StanceMap.guide``: ``momentum_vs`` has ``simple_vs``, ``momentum``
has ``geyer``) starts from the guide's point: Gauss-Newton on the guide from its grid's best
point for a few iterations (``driver.GUESS_ITER``), then on the map itself; only if that
does not reach the target does the map's own grid follow. The guide's grid costs a fifth of the
map's, and its point is a few iterations from the map's root. The exact problem starts from its
guide map's whole solve (``EXACT_GUIDE``, itself guided) with the stance durations.

The statuses do not depend on the start: every answer is judged from itself (``judge``), and
where the solution is unique every start that reaches it gives the same control.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..maps.catalog import get_map
from .driver import GuideParts, solver_config
from .gauss_newton import gn_parts, least_effort_solver
from .modes import Mode
from .problem import Problem, map_key, map_problem, problem_name

__all__ = ["Guide", "EXACT_GUIDE", "guide_of", "map_guide"]


@dataclass(frozen=True)
class Guide:
    """A cheaper problem whose solution starts a deadbeat problem's cold solve in C (its driver
    is ``slipopt_deadbeat.c`` compiled again with its own configuration, ``driver.write_solver``):
    ``name`` the prefix of its names, ``key`` what identifies its definition (in the cache key
    of the library that holds it), ``build`` its ``Problem`` (called only when C is written),
    ``guide`` its own guide; ``full``: the guide's whole solve is used (the exact problem's
    guide), the free mode's least effort included. ``control.guides`` says which problem guides
    which."""

    name: str
    key: tuple
    build: Callable[[], Problem]
    guide: Guide | None = None
    full: bool = False

    def chain(self) -> tuple:
        """The keys of this guide and of the guides below it."""
        return (self.key, self.full) + (self.guide.chain() if self.guide is not None else ())

    def parts(self) -> GuideParts:
        """The generated Functions and configuration of the chain, for ``write_solver``."""
        problem = self.build()
        fns = gn_parts(problem, self.name)
        if self.full and problem.mode.least_effort:
            fns["nlp"] = least_effort_solver(problem, self.name)
        return GuideParts(self.name, fns, solver_config(problem),
                          None if self.guide is None else self.guide.parts())


#: the map whose solution starts the exact-dynamics controller
EXACT_GUIDE = "momentum_vs"


def map_guide(mode: Mode, model: str, full: bool = False) -> Guide:
    """``mode``'s problem on the map ``model`` (default options) as a guide, with the map's own
    guide below it; ``full``: its whole solve is used (``Guide.full``)."""
    method = get_map(model)
    key = map_key(mode, method)
    return Guide(problem_name(key), key,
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
