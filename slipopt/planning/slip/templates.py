"""The SLIP policies' domains and feasible goal sets, computed numerically (eqs. 6.1, 6.2;
docs/planning.md, "The SLIP hopper").

Coordinates. A state is read in a cell's frame as ``(zeta, z, vx)``: ``z`` the apex height above
``l0`` over the cell, ``zeta`` where the body's descent crosses that height ``l0`` (the ball's
virtual-ground touchdown, ``frame.descent``). A goal is read as ``(zeta_g, z_g, vx_g)``, ``zeta_g``
where the ascent to it crossed ``l0`` over the same cell (``frame.liftoff_for_goal``). In these
coordinates a stride's flight is factored out: ``zeta_g - zeta`` is the stance's own travel,
a few decimetres, whatever the heights.

Two stages:

1. **Templates** (``solve_template``, one per speed band and energy level, independent of the
   terrain: the deadbeat and the exact step are the same on every flat cell). A slice
   ``zeta in [0, slice]`` of the band and level is sampled at 27 states (3 x 3 x 3, its corners,
   edges and centre); every node of the goal lattice within the band's reach is solved from the
   centre by ``deadbeat_batch`` (the families' modes in turn, inside ``U`` shrunk by
   ``shrink``), and the nodes reached are solved from the other 26 samples, warm-started from
   the centre's control. Every solution is flown by the exact batch simulator
   (``step_batch``): a pair counts only when the exact step ends within ``miss`` of the goal.
   Kept per node: reached from all 27 or not, the toe's range over the 27 (from the slice's
   start), the exact miss, and the lowest height of every path (descent of the body and of the
   toe, the stance's body, the ascent) per bin of ``profile_bin`` along the ground.
2. **Instances** (``instantiate``, per terrain, cheap). A template placed on a cell at a slice
   offset ``a`` (``zeta in [x0 + a, x0 + a + slice]``) keeps the nodes whose toe range lies
   ``margin`` inside the cell, whose paths clear the terrain's profile by ``clearance`` and
   whose apex the SLIP can be at; its goal set is the union of the lattice boxes whose eight
   corners are kept, its domain the slice times the band's speeds and the level's heights. An
   instance with an empty goal set is not a policy.

The reading of eq. 6.1's "for all u": the toe is constrained to the cell inside the deadbeat
problem (checked on the exact step), and the domain is the set of states from which every goal
point is reached with the toe in the cell (spec-notes, the second reading). The composition
guarantee rests on the samples: every corner of every goal box is reached, with the toe in the
cell and the paths clear, from the slice's 27 samples, with a control inside ``U`` shrunk by
``shrink``; the states and goals between them are covered by the continuity of the solution and
that margin, and the test (``tests/test_slip_policies.py``) checks it on random and boundary
samples with the exact simulator on the terrain.
"""

from __future__ import annotations

import hashlib
import math
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...control import deadbeat_batch
from ...dynamics import flight
from ...exact.batch import step_batch
from ...layouts import APEX, CONTROL, EVENT, FRAME
from ...quantities import Params
from ...symbolic import evaluate_batch
from ..core import frame
from .families import SlipFamilies

__all__ = ["Template", "solve_template", "build", "paths", "descent_zeta", "ascent_zeta", "state_of",
           "goal_of", "SAMPLES", "samples", "sample_order", "solve_pairs", "mirrored"]

#: states sampled per slice axis (zeta, z, vx): its two ends and its middle
SAMPLES = 3
#: time points along each flight path for its profile
_PATH_POINTS = 24
#: heights this close count as level [m]: rounding
TOL = 1e-9
#: the profile's span beyond the reach on either side [m]
_PROFILE_PAD = 1.6


def _pr(params: Params) -> dict:
    return dict(m=params.m, g=params.g, f_wind=params.f_wind)


def descent_zeta(X: np.ndarray, h, params: Params) -> dict:
    """``zeta`` [m] (``x_td``), ``z`` [m] and the fall ``t_fall`` [s] of apexes ``X`` over cells at
    height(s) ``h``: the ball's descent onto the virtual ground ``h + l0``."""
    c = APEX.columns(X)
    d = evaluate_batch(frame.descent(), len(X), x=c["x"], y=c["y"], vx=c["vx"], y_ground=h,
                       l0=params.l0, **_pr(params))
    return dict(zeta=d["x_td"], z=d["drop"], t_fall=d["t_fall"])


def ascent_zeta(X: np.ndarray, h, params: Params) -> np.ndarray:
    """``zeta_g`` [m] of goal apexes ``X`` over cells at height(s) ``h``: where the ascent that
    rises to each crossed ``h + l0`` (``frame.liftoff_for_goal``)."""
    c = APEX.columns(X)
    return evaluate_batch(frame.liftoff_for_goal(), len(X), x_g=c["x"], y_g=c["y"], vx_g=c["vx"],
                          y_ground=h, l0=params.l0, **_pr(params))["x_lo"]


def state_of(F: np.ndarray, h, params: Params) -> np.ndarray:
    """The apexes ``(n, 3)`` whose descent coordinates over ground ``h`` are ``F`` (``(n, 3)``,
    ``FRAME``)."""
    f = FRAME.columns(np.atleast_2d(F))
    y = h + params.l0 + f["z"]
    shift = descent_zeta(APEX.stack(x=np.zeros(y.size), y=y, vx=f["vx"]), h, params)["zeta"]
    return APEX.stack(x=f["zeta"] - shift, y=y, vx=f["vx"])


def goal_of(F: np.ndarray, h, params: Params) -> np.ndarray:
    """The goal apexes ``(n, 3)`` whose ascent coordinates over ground ``h`` are ``F`` (``(n, 3)``,
    ``FRAME``)."""
    f = FRAME.columns(np.atleast_2d(F))
    y = h + params.l0 + f["z"]
    shift = ascent_zeta(APEX.stack(x=np.zeros(y.size), y=y, vx=f["vx"]), h, params)
    return APEX.stack(x=f["zeta"] - shift, y=y, vx=f["vx"])


@dataclass(frozen=True)
class Template:
    """One speed band and energy level on a flat cell at height 0, its slice at ``zeta in [0,
    slice]``; the goal lattice ``delta x zg x vg`` (``delta = zeta_g`` from the slice's start).

    ``ok (nd, nz, nv)``: the node is reached from every sample; ``toe_lo, toe_hi``: the toe's
    range over the samples [m from the slice's start]; ``miss``: the largest exact miss over
    the samples ``(nd, nz, nv, 3)``; ``profile (nd, nz, nv, nb)`` float32: the lowest height
    [m above the cell] of any path of the node's 27 steps over each bin ``x0 + i bin`` [m from
    the slice's start] (+inf where none passes); ``solves``: deadbeat solves spent."""

    band: int
    level: int
    slice: float
    delta: np.ndarray
    zg: np.ndarray
    vg: np.ndarray
    ok: np.ndarray
    toe_lo: np.ndarray
    toe_hi: np.ndarray
    miss: np.ndarray
    profile: np.ndarray
    x0: float
    bin: float
    solves: int


def sample_order() -> list[int]:
    """The slice's 27 samples (``samples``' rows) in the order they are solved: the centre, then
    the rest farthest from it first (the corners, which rule out most)."""
    centre = SAMPLES ** 3 // 2
    rest = sorted((i for i in range(SAMPLES ** 3) if i != centre),
                  key=lambda i: -int(np.sum(np.abs(np.unravel_index(i, (SAMPLES,) * 3) - np.ones(3)))))
    return [centre, *rest]


def samples(fam: SlipFamilies, band: int, level: int) -> np.ndarray:
    """The 27 states ``(27, 3)`` (``FRAME``) sampled in the slice ``zeta in [0, slice]`` of
    ``band`` and ``level``: each axis's two ends and its middle."""
    b, lv = fam.bands[band], fam.levels[level]
    axes = [np.linspace(0.0, b.slice, SAMPLES), np.linspace(*lv.z, SAMPLES), np.linspace(*b.vx, SAMPLES)]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(FRAME.size, -1).T


def solve_pairs(fam: SlipFamilies, params: Params, X: np.ndarray, G: np.ndarray,
           start: np.ndarray | None, modes: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, int]:
    """Every row's control ``(n, 5)`` (NaN where none) and the exact step's miss ``(n, 3)`` (inf
    where it failed), each of ``modes`` in turn on the rows still open; and the solves spent."""
    n = len(G)
    u = np.full((n, CONTROL.size), np.nan)
    miss = np.full((n, APEX.size), np.inf)
    todo = np.arange(n)
    bounds = fam.build_bounds(params)
    tol = np.asarray(fam.miss)
    solves = 0
    for mode in modes:
        if todo.size == 0:
            break
        st = None if start is None else start[todo]
        r = deadbeat_batch(mode, fam.model, X[todo] if len(X) == n else X, G[todo], params=params,
                           bounds=bounds, start=st)
        solves += todo.size
        rows = todo[r.ok]
        if rows.size == 0:
            continue
        e = step_batch(X[rows] if len(X) == n else np.repeat(X, rows.size, 0), r.control[r.ok], params)
        m = np.abs(e.apex - G[rows])
        good = e.ok & np.all(m <= tol, axis=1)
        u[rows[good]] = r.control[r.ok][good]
        miss[rows[good]] = m[good]
        todo = np.setdiff1d(todo, rows[good])
    return u, miss, solves


def paths(X: np.ndarray, u: np.ndarray, td: np.ndarray, bt: np.ndarray, lo: np.ndarray,
          params: Params) -> tuple[np.ndarray, np.ndarray]:
    """Points ``(n, P)`` x and y of every path of the steps from ``X`` with ``u``: the body's and
    the toe's descent, the body in stance (at its lowest event height over its travel) and the
    ascent to the next apex, from the steps' exact touchdown, bottom and lift-off ``td, bt, lo``
    (``EVENT`` rows of ``step_batch(X, u)``, which the caller has already flown)."""
    pc = _pr(params)
    c = CONTROL.unpack(u.T)
    d = evaluate_batch(flight.descent(), len(X), x=X[:, APEX.x], y=X[:, APEX.y], vx=X[:, APEX.vx],
                       theta_td=c["theta_td"], r_td=c["r_td"], **pc)
    s = np.linspace(0.0, 1.0, _PATH_POINTS)
    t_td = td[:, EVENT.t][:, None] * s[None, :]

    def poly(cx, t):
        return cx[0][:, None] + t * (cx[1][:, None] + t * cx[2][:, None])

    xs = [poly(d["body_cx"], t_td), poly(d["toe_cx"], t_td)]
    ys = [poly(d["body_cy"], t_td), poly(d["toe_cy"], t_td)]
    low = np.minimum(np.minimum(td[:, EVENT.y], bt[:, EVENT.y]), lo[:, EVENT.y])
    xs.append(td[:, EVENT.x][:, None] + s[None, :] * (lo[:, EVENT.x] - td[:, EVENT.x])[:, None])
    ys.append(np.repeat(low[:, None], s.size, axis=1))
    a = evaluate_batch(flight.path_coefficients(), len(X), x0=lo[:, EVENT.x], y0=lo[:, EVENT.y],
                       vx0=lo[:, EVENT.vx], vy0=lo[:, EVENT.vy], **pc)
    t_up = (np.maximum(lo[:, EVENT.vy], 0.0) / params.g)[:, None] * s[None, :]
    xs.append(poly(a["cx"], t_up))
    ys.append(poly(a["cy"], t_up))
    return np.hstack(xs), np.hstack(ys)


def _centre(fam: SlipFamilies, params: Params, X: np.ndarray, G: np.ndarray,
            shape: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray, int]:
    """``solve_pairs`` from the slice's centre to every node, coarse to fine: the nodes of even index
    along ``delta`` and ``vx_g`` first, then the rest of those next to one reached (a reachable
    region of the lattice is a few nodes wide along both, so the coarse pass meets it)."""
    idx = FRAME.unpack(np.indices(shape).reshape(FRAME.size, -1))
    coarse = (idx["zeta"] % 2 == 0) & (idx["vx"] % 2 == 0)
    u = np.full((G.shape[0], CONTROL.size), np.nan)
    miss = np.full((G.shape[0], APEX.size), np.inf)
    rows = np.flatnonzero(coarse)
    u[rows], miss[rows], solves = solve_pairs(fam, params, X, G[rows], None, fam.modes[:1])
    hit = np.isfinite(u).all(axis=1).reshape(shape)
    near = hit.copy()
    for axis in FRAME.index("zeta", "vx"):  # one after the other: the 3 x 3 square around each node reached
        grown = near.copy()
        for step in (1, -1):
            grown |= np.roll(near, step, axis=axis)
        near = grown
    rows = np.flatnonzero(near.ravel() & ~coarse)
    if rows.size:
        u[rows], miss[rows], s2 = solve_pairs(fam, params, X, G[rows], None, fam.modes[:1])
        solves += s2
    return u, miss, solves


def solve_template(fam: SlipFamilies, params: Params, band: int, level: int) -> Template:
    """Stage 1 for one speed band and energy level (module docstring)."""
    b, lv = fam.bands[band], fam.levels[level]
    delta = fam.lattice(b.reach[0], b.reach[1], fam.step)
    zg = fam.lattice(max(fam.z_g[0], lv.z[0] - fam.reach_z[0]), min(fam.z_g[1], lv.z[1] + fam.reach_z[1]),
                     fam.height, fam.z_g[0])
    vg = fam.lattice(max(fam.vx_g[0], b.vx[0] - fam.reach_v), min(fam.vx_g[1], b.vx[1] + fam.reach_v),
                     fam.speed)
    shape = (delta.size, zg.size, vg.size)
    N = np.array(np.meshgrid(delta, zg, vg, indexing="ij")).reshape(FRAME.size, -1).T
    G = goal_of(N, 0.0, params)
    S = samples(fam, band, level)
    X = state_of(S, 0.0, params)
    centre, *order = sample_order()
    # the centre with the first mode finds the lattice's reachable part; then each other
    # sample, corners first (they rule out most), only on the nodes every sample before it
    # reached, warm-started from the centre's control; the other modes come in where the
    # first fails
    u0, m0, solves = _centre(fam, params, X[centre:centre + 1], G, shape)
    alive = np.flatnonzero(np.isfinite(u0).all(axis=1))
    U = np.full((len(S), N.shape[0], CONTROL.size), np.nan)
    M = np.full((len(S), N.shape[0], APEX.size), np.inf)
    U[0], M[0] = u0, m0  # the centre's first
    Xs = np.concatenate([X[centre:centre + 1], X[order]])
    for j, i in enumerate(order, 1):
        if alive.size == 0:
            break
        u1, m1, s1 = solve_pairs(fam, params, X[i:i + 1], G[alive], u0[alive], fam.modes)
        solves += s1
        U[j, alive], M[j, alive] = u1, m1
        alive = alive[np.isfinite(u1).all(axis=1)]
    good = alive
    U, M = U[:, good], M[:, good]
    ok = np.zeros(N.shape[0], dtype=bool)
    ok[good] = True
    toe_lo, toe_hi = np.full(N.shape[0], np.nan), np.full(N.shape[0], np.nan)
    miss = np.full((N.shape[0], APEX.size), np.inf)
    bin_ = fam.profile_bin
    x0 = b.reach[0] - _PROFILE_PAD
    nb = int(math.ceil((b.reach[1] + b.slice + 2 * _PROFILE_PAD - b.reach[0]) / bin_))
    profile = np.full((N.shape[0], nb), np.inf, dtype=np.float32)
    if good.size:
        ns = U.shape[0]
        Xr = np.repeat(Xs, good.size, axis=0)
        Ur = U.reshape(-1, CONTROL.size)
        e = step_batch(Xr, Ur, params)
        toe = e.x_toe.reshape(ns, good.size)
        toe_lo[good], toe_hi[good] = toe.min(axis=0), toe.max(axis=0)
        miss[good] = M.max(axis=0)
        px, py = paths(Xr, Ur, e.touchdown, e.bottom, e.liftoff, params)
        node = np.repeat(np.tile(np.arange(good.size), ns)[:, None], px.shape[1], axis=1)
        k = np.clip(np.floor((px - x0) / bin_).astype(int), 0, nb - 1)
        flat = np.full(good.size * nb, np.inf)
        np.minimum.at(flat, (node * nb + k).ravel(), py.ravel())
        profile[good] = flat.reshape(good.size, nb)
    return Template(band, level, b.slice, delta, zg, vg, ok.reshape(shape), toe_lo.reshape(shape),
                    toe_hi.reshape(shape), miss.reshape(shape + (APEX.size,)),
                    profile.reshape(shape + (nb,)), x0, bin_, solves)


def mirrored(t: Template, band: int) -> Template:
    """The template of ``band``, the mirror image of ``t``'s band (``Band.mirror``), from ``t``
    alone. The dynamics, the deadbeat and the exact step are symmetric under ``x -> -x`` (with
    ``vx -> -vx``, ``theta_td -> -theta_td``): a state at ``zeta`` of ``t``'s slice and a goal at
    ``delta`` are, mirrored about the slice, a state at ``slice - zeta`` and a goal at
    ``slice - delta`` of the other band's, and the 27 samples map onto each other. So the nodes
    reached are the same, the toe's range and the paths' profile are mirrored about the slice,
    and the exact misses are equal. ``test_templates_are_mirror_images`` checks it against a
    mirrored band solved."""
    flip = (slice(None, None, -1), slice(None), slice(None, None, -1))
    nb = t.profile.shape[-1]
    return Template(band, t.level, t.slice, t.slice - t.delta[::-1], t.zg, -t.vg[::-1], t.ok[flip],
                    t.slice - t.toe_hi[flip], t.slice - t.toe_lo[flip], t.miss[flip],
                    t.profile[flip][..., ::-1].copy(), t.slice - t.x0 - nb * t.bin, t.bin, 0)


# -- the disk cache ------------------------------------------------------------------------

def sources_key() -> str:
    """A hash of the sources a template depends on (``sources.dependencies`` of this module:
    the deadbeat, the maps, the exact simulator, the flight formulas and this stage's own code,
    not the planner's, so that the core's changes do not throw the templates away) and of
    CasADi's version."""
    import casadi as ca

    from ...sources import sources_hash

    return hashlib.sha256((sources_hash(__name__) + ca.CasadiMeta.version()).encode()).hexdigest()[:16]


def _key(*parts: str) -> str:
    h = hashlib.sha256()
    for p in (*parts, sources_key()):
        h.update(p.encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def _template_arrays(t: Template) -> dict[str, Any]:
    return {f: np.asarray(getattr(t, f)) for f in Template.__dataclass_fields__}


def template_path(fam: SlipFamilies, params: Params, band: int, level: int) -> Path:
    """Where the template of ``band`` and ``level`` is cached: ``$SLIPOPT_TEMPLATES`` if set,
    else ``slip_templates/`` in slipopt's cache folder (``jit.cache_dir``)."""
    import os

    from ...jit import cache_dir

    key = _key(fam.as_key(), repr(params), str(band), str(level))
    given = os.environ.get("SLIPOPT_TEMPLATES")
    root = Path(given) if given else cache_dir() / "slip_templates"
    return root / f"{fam.bands[band].name}_{fam.levels[level].name}_{key}.npz"


def load_template(path: Path) -> Template | None:
    """The template cached at ``path``; None when there is none, or when it or its record is
    damaged (``cache_files``: a warning, and it is solved again)."""
    from ...cache_files import load_arrays, warn_damaged

    arrays = load_arrays(path, "SLIP template")
    if arrays is None:
        return None
    try:
        return _from_arrays(arrays)
    except (ValueError, KeyError, TypeError):
        # whole and matching its record, yet not a template of this code: written by another
        warn_damaged("SLIP template", path)
        return None


def _from_arrays(d: dict[str, Any]) -> Template:
    """The template of ``_template_arrays``' arrays (as built, or read from the cache)."""
    scalars = ("band", "level", "solves")
    fields: dict[str, Any] = {f: (int(a) if f in scalars else float(a) if np.ndim(a) == 0 else np.asarray(a))
                              for f, a in d.items()}
    return Template(**fields)


def _solve_job(fam: SlipFamilies, params: Params, band: int, level: int) -> dict[str, Any]:
    return _template_arrays(solve_template(fam, params, band, level))


def build(fam: SlipFamilies, params: Params, scheduler: str | None = None,
          progress: bool = False, workers: int = 1) -> list[Template]:
    """Every template of ``fam``, from the disk cache where it is there (keyed by the families,
    the parameters and slipopt's sources), else solved here or on the Dask ``scheduler``
    (``ADDRESS``) or in ``workers`` local processes, one job per template, each written to the
    cache as it lands; a mirrored band's (``Band.mirror``) is its band's mirrored
    (``mirrored``), solved nowhere."""
    from ...jit import file_lock

    out: dict[tuple[int, int], Template] = {}
    solved = [(b, lv) for b, lv in fam.templates if fam.bands[b].mirror is None]  # mirrored below
    paths = {k: template_path(fam, params, *k) for k in solved}
    absent = {k for k in solved if not paths[k].exists()}
    for k in solved:
        if (t := load_template(paths[k])) is not None:
            out[k] = t
    if len(out) == len(solved):
        return _with_mirrors(fam, out)
    # processes that miss the same families at once (the test suite's workers, two planners)
    # take turns: one solves, the next loads what it wrote (a damaged file, warned of above,
    # is solved again); where the folder cannot hold a lock, no turns
    with ExitStack() as turn:
        lock = paths[solved[0]].parent / f"build_{_key(fam.as_key(), repr(params))}.lock"
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)
            turn.enter_context(file_lock(lock))
        except OSError:
            pass
        for k in absent:
            if (t := load_template(paths[k])) is not None:
                out[k] = t
        jobs = [(k, (fam, params, *k)) for k in solved if k not in out]
        return _build_missing(fam, params, out, jobs, scheduler, progress, workers)


def _with_mirrors(fam: SlipFamilies, out: dict[tuple[int, int], Template]) -> list[Template]:
    for band, level in fam.templates:
        of = fam.bands[band].mirror
        if of is not None:
            out[(band, level)] = mirrored(out[(of, level)], band)
    return [out[k] for k in fam.templates]


def _build_missing(fam: SlipFamilies, params: Params, out: dict[tuple[int, int], Template], jobs: list,
                   scheduler: str | None, progress: bool, workers: int) -> list[Template]:
    from ...runner import Runner, progress_bar

    def store(key, arrays):
        from ...cache_files import save_arrays

        save_arrays(template_path(fam, params, *key), arrays, compress=True)
        out[key] = _from_arrays(arrays)

    runner = Runner(workers, scheduler)
    bar = progress_bar(len(jobs), "SLIP policies", progress and bool(jobs))
    try:
        runner.run(_solve_job, jobs, store, lambda k: bar.update(k) if bar is not None else None)
    finally:
        runner.close()
        if bar is not None:
            bar.close()
    return _with_mirrors(fam, out)
