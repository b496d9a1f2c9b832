"""Reactive footstep planning by sequential composition (chapter 6), for the ball hopper of
section 6.2.1: the hopper's formulas (``ball``), flight paths against the ground
(``geometry``), single-step policies with their domains and goal sets (``policies``), the
prepares graph and the order of policies by cost (``graph``), the executors that run a hopper
through them (``executor``), the whole built once per terrain (``planner.Planner``), Monte-Carlo
robustness (``montecarlo``) and figures (``figures``). ``docs/planning.md`` has the readings
of the thesis and the measurements."""

from .planner import Planner

__all__ = ["Planner"]
