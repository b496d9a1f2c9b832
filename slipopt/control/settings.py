"""What a deadbeat controller is built for, as one frozen, hashable value: the mode, the model
(and its options), the body's parameters, the bounds ``U``, the solver, the foothold rules and
the tolerance of the exact controller's verification. Equal settings make equal controllers, so
the settings are also the key under which ``slipopt deadbeat`` keeps the controllers it has
built."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..layouts import CONTROL
from ..quantities import Params, check_positive, excerpt
from .bounds import Bounds, nominal_stiffness
from .modes import get_mode
from .problem import EXACT_STEPS

__all__ = ["Settings", "SOLVER_NAMES", "EXACT_VERIFY"]

#: the solvers a controller takes
SOLVER_NAMES = ("auto", "gauss_newton", "ipopt", "sqpmethod")
#: how close the exact simulator must land to the target before the exact controller says
#: ``ok`` [m, m/s] (its solutions reach targets to about 1e-12; the simulators agree to 1e-11)
EXACT_VERIFY = 1e-7


@dataclass(frozen=True)
class Settings:
    """A deadbeat controller's settings (``Deadbeat``'s parameters but ``verbose``).

    Attributes
    ----------
    mode : str
        ``"LLC"``, ``"LSC"``, ``"TPSC"`` or ``"free"``.
    model : str
        A stance map's name, or ``"exact"``.
    params : Params
    bounds : Bounds
        ``U``; ``None`` or a dictionary are read by ``Bounds.from_dict`` (default
        ``Bounds.default(params)``).
    solver : str
        One of ``SOLVER_NAMES``.
    margin : float
        How far inside its segment the toe must land on a terrain [m].
    max_candidates : int
        Foothold segments tried per step.
    k_nom : float
        The free mode's nominal stiffness [N/m] (``None``: ``nominal_stiffness(params)``).
    exact_steps : int
        RK8 steps per stance subphase of the exact problem.
    exact_verify : float
        How close the exact simulator must land before the exact controller says ``ok``
        [m, m/s].
    options : tuple
        The stance map's options as sorted ``(name, value)`` pairs.
    free_x : bool
        Targets of height and speed only: the next apex's ``x`` is left free (the target's
        ``x`` is not read); the free mode chooses it by its least effort. Stance maps only.
    """

    mode: str = "LSC"
    model: str = "momentum_vs"
    params: Params = field(default_factory=Params)
    bounds: Any = None
    solver: str = "auto"
    margin: float = 0.02
    max_candidates: int = 4
    k_nom: Any = None
    exact_steps: int = EXACT_STEPS
    exact_verify: float = EXACT_VERIFY
    options: tuple[tuple[str, Any], ...] = ()
    free_x: bool = False

    def __post_init__(self) -> None:
        get_mode(self.mode)
        if not isinstance(self.model, str):
            raise ValueError(f"model must be a name, got {excerpt(self.model)}")
        if not isinstance(self.params, Params):
            raise ValueError("params must be a Params")
        if self.solver not in SOLVER_NAMES:
            raise ValueError(f"unknown solver {excerpt(self.solver)}; solvers: {', '.join(SOLVER_NAMES)}")
        if isinstance(self.bounds, Bounds):
            bounds = self.bounds
            bounds.check_against(self.params)
        else:  # read and checked in one (a JSON line's dictionary, or None for the default)
            bounds = Bounds.from_dict(self.bounds, self.params)
        object.__setattr__(self, "bounds", bounds)
        object.__setattr__(self, "margin", check_positive("margin", self.margin) if self.margin != 0 else 0.0)
        n = self.max_candidates
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise ValueError(f"max_candidates must be a positive integer, got {excerpt(n)}")
        k_nom = nominal_stiffness(self.params) if self.k_nom is None else check_positive("k_nom", self.k_nom)
        object.__setattr__(self, "k_nom", k_nom)
        steps = self.exact_steps
        if not isinstance(steps, int) or isinstance(steps, bool) or steps < 2:
            raise ValueError(f"exact_steps must be an integer of at least 2, got {excerpt(steps)}")
        object.__setattr__(self, "exact_verify", check_positive("exact_verify", self.exact_verify))
        object.__setattr__(self, "options", tuple(sorted(dict(self.options).items())))
        if not isinstance(self.free_x, bool):
            raise ValueError(f"free_x must be true or false, got {excerpt(self.free_x)}")
        if self.free_x and self.model == "exact":
            raise ValueError("free_x (targets of height and speed only) is for the stance maps, not exact")
        self._check_rest_legs()

    def _check_rest_legs(self) -> None:
        """TPSC keeps both legs at l0 and LSC one of them: l0 must be allowed."""
        l0, b, mode = self.params.l0, self.bounds, get_mode(self.mode)
        for f in mode.rest_legs:
            i = getattr(CONTROL, f)
            if not b.lo[i] <= l0 <= b.hi[i]:
                raise ValueError(f"mode {mode.name} keeps {f} at l0 = {l0!r} (at least on some "
                                 f"steps), outside bounds.{f} = [{b.lo[i]!r}, {b.hi[i]!r}]")
