"""The SLIP's goal policies (Table 6.2's FindGoalPolicies): eq. 6.2 solved at the global goal
itself (docs/planning.md, "The SLIP hopper").

A goal set is a union of lattice boxes, each kept when its eight corners are reached from every
sample of the domain (``slip.instances``): an inner approximation, which leaves out a point
reached from the whole domain whenever one corner of its box is not. Near the goal that loss
is the plan's: on ``rough`` the boxes hold the goal of ``slip_hopper``'s benchmark in 7 goal
sets, the slow band's at two slice offsets only, and a stride a few centimetres short of them
(a wrong map of the ground) meets only slices that, by the boxes, cannot reach it. The point test asks
eq. 6.2 of the goal alone, with the build's own rules: from each of the domain's 27 samples
(``slip.templates``), the deadbeat of the families' modes inside ``U`` shrunk by ``shrink``
reaches the goal, the exact step ends within ``miss``, its toe lands ``margin`` inside the cell
and its paths clear the walls by ``clearance``. The guarantee rests on the same samples as the
boxes' (``slip.templates``' module docstring), and ``tests/test_slip_policies.py`` checks it on
random and corner states of every such policy with the exact simulator.
"""

from __future__ import annotations

import numpy as np

from ...exact.batch import step_batch
from ...layouts import APEX, CONTROL, FRAME
from ...quantities import Params
from ..core.geometry import Ground
from .families import SlipFamilies
from .instances import terrain_top
from .templates import TOL, ascent_zeta, paths, sample_order, samples, solve_pairs, state_of

__all__ = ["goal_reached"]


def goal_reached(fam: SlipFamilies, params: Params, ground: Ground, start: np.ndarray,
                 cell_x0: np.ndarray, cell_x1: np.ndarray, h: np.ndarray, band: np.ndarray,
                 level: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """``(n,)`` bool: whether the goal apex ``goal`` (``APEX``) is in the feasible goal set of
    each candidate policy, by the module docstring's test. A policy is its slice's ``start``
    [m], its cell ``[cell_x0, cell_x1)`` at height ``h`` [m], its ``band`` and ``level``
    (indices into the families); all ``(n,)``. Each sample is solved only for the policies every
    sample before it reached, warm-started from the centre's control."""
    n = len(start)
    ok = np.ones(n, dtype=bool)
    if n == 0:
        return ok
    ok &= ground.clear(goal[None, :], params.l0 + fam.miss[APEX.y]).repeat(n)
    zeta_g = ascent_zeta(np.repeat(goal[None, :], n, axis=0), h, params)
    # only a policy whose lattice spans the goal can have it between its nodes
    reach = np.array([fam.bands[b].reach for b in band]).reshape(n, 2)
    d = zeta_g - start
    ok &= (d >= reach[:, 0] - TOL) & (d <= reach[:, 1] + TOL)
    z_lim = np.array([fam.goal_heights(lv) for lv in level]).reshape(n, 2)
    z_g = goal[APEX.y] - h - params.l0
    ok &= (z_g >= z_lim[:, 0] - TOL) & (z_g <= z_lim[:, 1] + TOL)
    v_lim = np.array([fam.goal_speeds(b) for b in band]).reshape(n, 2)
    v = goal[APEX.vx]
    ok &= (v >= v_lim[:, 0] - TOL) & (v <= v_lim[:, 1] + TOL)
    S = {(b, lv): samples(fam, b, lv) for b, lv in set(zip(band.tolist(), level.tolist(), strict=True))}
    warm = np.full((n, CONTROL.size), np.nan)
    for j, s in enumerate(sample_order()):
        rows = np.flatnonzero(ok)
        if rows.size == 0:
            break
        F = np.array([S[int(band[i]), int(level[i])][s] for i in rows])
        F[:, FRAME.zeta] += start[rows]
        lift = np.zeros((rows.size, APEX.size))
        lift[:, APEX.y] = h[rows]
        X = state_of(F, h[rows], params) - lift
        G = goal[None, :] - lift
        u, _, _ = solve_pairs(fam, params, X, G, None if j == 0 else warm[rows], fam.modes)
        good = np.isfinite(u).all(axis=1)
        if good.any():
            g = np.flatnonzero(good)
            e = step_batch(X[g], u[g], params)
            r = rows[g]
            toe = e.x_toe
            fine = e.ok & (toe >= cell_x0[r] + fam.margin) & (toe <= cell_x1[r] - fam.margin)
            px, py = paths(X[g], u[g], e.touchdown, e.bottom, e.liftoff, params)
            # as the instances' profiles: the ground's highest point within a bin either side
            # of every path point; only ground above the cell is a wall
            bin_ = fam.profile_bin
            top = terrain_top(ground, px.ravel() - bin_, 2 * bin_, 1).reshape(px.shape) - h[r][:, None]
            wall = top > TOL
            fine &= np.all(~wall | (py - top >= fam.clearance), axis=1)
            good[g] = fine
        ok[rows[~good]] = False
        if j == 0:
            warm[rows[good]] = u[good]
    return ok

