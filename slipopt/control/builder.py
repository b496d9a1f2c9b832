"""The deadbeat problem a controller's settings name, ready to compile: which problem
(``map_problem`` or ``exact_problem``), its library's name and cache key, and the guide that
starts its cold solve. The controller (``Deadbeat``), the batch solver (``deadbeat_batch``) and
code generation (``slipopt codegen``) all take their problem from here, so code generation
reads the problem's Functions without building a controller or compiling its runtime library.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..jit import RowKernel
from ..maps.catalog import get_map
from .driver import GaussNewton
from .gauss_newton import least_effort_solver
from .guides import Guide, guide_of
from .modes import Mode, get_mode
from .problem import Problem, exact_problem, map_key, map_problem, problem_name
from .settings import Settings

__all__ = ["ProblemSpec", "problem_spec"]


@dataclass(frozen=True)
class ProblemSpec:
    """One mode's deadbeat problem on one model (``problem_spec``).

    Attributes
    ----------
    mode : Mode
    model : str
        A stance map's name or ``"exact"``.
    name : str
        The problem's C prefix and library name (``slipopt_db_...``).
    key : tuple
        What defines the problem (the mode, the model and its options, the exact problem's
        steps): its library's cache key.
    build : callable
        ``() -> Problem``, called only when the problem is compiled or evaluated symbolically.
    guide : Guide or None
        The cheaper problem whose answer starts the cold solve (``guides``).
    consistent : bool
        Whether the model keeps the mode's energy balance (a reachable target has a zero
        residual), before any wind.
    """

    mode: Mode
    model: str
    name: str
    key: tuple
    build: Callable[[], Problem]
    guide: Guide | None
    consistent: bool

    @property
    def exact(self) -> bool:
        return self.model == "exact"

    def compiled(self) -> GaussNewton:
        """The problem's compiled solver (``GaussNewton``: its library from the cache, compiled
        on a miss)."""
        return GaussNewton(self.name, self.key, self.build, __name__, self.guide, exact=self.exact,
                           what=f"the {self.mode.name} deadbeat solver for {self.model}")

    def least_effort(self) -> RowKernel | None:
        """The exact free mode's least effort as one compiled call, ``(z0, p, ulo, uhi, toe) ->
        z`` (``NLP.solve_function``: CasADi's sqpmethod with qrqp as generated C, its library
        from the cache, compiled on a miss); None for any other problem. A map's free mode has
        its generated sqpmethod inside its driver's library already (``GaussNewton``); the
        exact controller's sequence starts it from the guide map's answer instead
        (``Strategy._solve_exact``), so it is called on its own: 2.8 ms a solve instead of 6.2
        ms for the same sqpmethod in CasADi's virtual machine."""
        if not (self.exact and self.mode.least_effort):
            return None
        name = f"{self.name}_least_effort"
        return RowKernel(name, self.key + ("least_effort",), lambda: least_effort_solver(self.build(), name),
                         __name__, shared=("p", "ulo", "uhi", "toe"),
                         what=f"the {self.mode.name} least effort for {self.model}")


def problem_spec(settings: Settings) -> ProblemSpec:
    """The problem of ``settings`` (its mode, model, map options and exact steps). Raises
    ``ValueError`` where the model cannot carry the mode: options on the exact model, a
    two-phase mode on a single-stiffness map."""
    mode, options = get_mode(settings.mode), dict(settings.options)
    if settings.model == "exact":
        if options:
            raise ValueError(f"the exact model takes no options, got {sorted(options)}")
        steps = settings.exact_steps
        key: tuple = ("exact", mode.name, steps)
        return ProblemSpec(mode, "exact", problem_name(key), key, lambda: exact_problem(mode, steps),
                           guide_of(mode, "exact"), True)
    method = get_map(settings.model, **options)
    if mode.two_phase and not method.two_phase:
        raise ValueError(f"mode {mode.name} sets k_c and k_d apart: it needs a two-phase "
                         f"model (a *_vs map or exact), not {settings.model!r}")
    key = map_key(mode, method) + (("free_x",) if settings.free_x else ())
    # a map with options has no guide: the guides are the default maps'; nor targets without x
    guide = None if options or settings.free_x else guide_of(mode, settings.model)
    return ProblemSpec(mode, settings.model, problem_name(key), key,
                       lambda: map_problem(mode, method, settings.free_x), guide, method.energy_consistent)
