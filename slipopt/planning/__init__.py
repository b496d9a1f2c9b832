"""Reactive footstep planning by sequential composition (chapter 6), for any hopper that
implements the planning core's protocols (``core.protocols``: a ``PolicySet`` and a ``World``).

Its rooms (``tests/test_layout.py`` keeps them apart):

* ``core``: what every hopper shares and none owns: the protocols, ground cells from the
  ground's geometry (``cells``), flight paths against the ground (``geometry``), the frame of
  the virtual ground both hoppers' coordinates use (``frame``), the planner's settings
  (``settings``), the prepares graph and the order of policies by cost (``graph``), the
  executors (``executor``), Monte-Carlo robustness (``montecarlo``) and figures (``figures``);
  it imports no hopper;
* ``ball``: the ball hopper of section 6.2.1 (its ``formulas``, ``policies`` and ``world``);
* ``slip``: the SLIP hopper (its ``families``, ``templates``, ``instances``, ``goal``,
  ``policies`` and ``world``);
* ``baselines``: the 2012 ball-on-SLIP baseline, the ball's plan flown by the SLIP;
* on top, ``hoppers`` (the hoppers by name) and ``planner.Planner`` (the whole, built once
  per terrain).

``docs/planning.md`` has the readings of the thesis and the measurements."""

from .planner import Planner

__all__ = ["Planner"]
