"""Reactive footstep planning by sequential composition (chapter 6), for any hopper that
implements the planning core's protocols (``protocols``: a ``PolicySet`` and a ``World``).

The core: ground cells from the ground's geometry (``cells``), flight paths against the
ground (``geometry``), the planner's settings (``settings``), the prepares graph and the order
of policies by cost (``graph``), the executors (``executor``), the whole built once per
terrain (``planner.Planner``), the hoppers by name (``hoppers``), Monte-Carlo robustness
(``montecarlo``) and figures (``figures``). The ball hopper of section 6.2.1: its formulas
(``ball``), its policies (``ball_policies``) and its world (``ball_world``).
``docs/planning.md`` has the readings of the thesis and the measurements."""

from .planner import Planner

__all__ = ["Planner"]
