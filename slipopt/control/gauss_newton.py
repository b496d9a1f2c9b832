"""slipopt's fixed-iteration solver of a deadbeat problem: projected Gauss-Newton with
backtracking, its step written in SX, its loop in C (``slipopt_deadbeat.c``).

One iteration from ``z`` (clipped into its box ``[lbz, ubz]``): the residual ``r`` and its
Jacobian ``J``; the bounds whose gradient ``J' r`` pushes outwards are held (projected Newton);
the step ``dz = -(J'J + mu diag(J'J))^-1 J' r`` on the others (with more controls than
conditions, the least-norm step ``-J' (J J' + mu)^-1 r``); the largest of the steps
``1, 1/2, ..., 1/256`` that lowers ``|r|^2 / 2`` after clipping is taken, else none. It converges
quadratically to a zero residual and to the bound-constrained least-squares minimum otherwise.
A row stops when the relative step or the cost is below its tolerance. Without a compiler the
same Functions run in CasADi's virtual machine (``gn_iterate``).

The compiled library of one problem holds the generated Functions and the C driver
(``slipopt.control.driver``): Gauss-Newton over rows for the Python controllers, whole
deadbeat solves over rows for ``deadbeat_batch``; ``slipopt codegen`` writes the same files for
robots.
"""

from __future__ import annotations

import casadi as ca

from .nlp import NLP
from .problem import Problem

__all__ = ["gn_parts", "gn_iterate", "gn_functions",
           "stationarity", "STEP_TOL", "COST_TOL", "EXACT_COST_TOL", "MAX_ITER", "ALPHAS",
           "NO_DECREASE", "cost_tol", "least_effort_solver"]

#: stop when no control moved by more than this share of its range
STEP_TOL = 1e-15
#: or when the cost |r|^2 / 2 is below this: a residual of 1e-12, three decades inside TOL (a
#: picometre; from 1e-13 it saved one Jacobian in three on the cold momentum_vs solve)
COST_TOL = 0.5 * 1e-12**2
#: the exact problem's: a residual of 1e-11, what its RK8 integration resolves (``EXACT_STEPS``),
#: a hundredth of TOL: the iterations after it only shuffle digits below the integration's
#: error, at 80 us a Jacobian in C
EXACT_COST_TOL = 0.5 * 1e-11**2
#: iterations at most
MAX_ITER = 40
#: the step lengths tried, longest first
ALPHAS = tuple(0.5**i for i in range(9))
#: no step is tried when the linearised residual promises a decrease of the cost below this
#: share of it (a few roundings of a double): the point is a least-squares minimum already
NO_DECREASE = 1e-15
# Levenberg-Marquardt damping: only against a singular J'J
_MU = 1e-12


def _update(n: int, m: int, name: str = "gn_update") -> ca.Function:
    """The projected Gauss-Newton step at ``z`` in ``[lb, ub]`` from the residual ``r`` (``m``)
    and its Jacobian ``J`` (``m x n``): ``(dz, projected gradient norm, held)``."""
    z, lb, ub = (ca.SX.sym(s, n) for s in ("z", "lb", "ub"))
    r, J = ca.SX.sym("r", m), ca.SX.sym("J", m, n)
    span = ca.fmax(ub - lb, 1e-300)
    grad = ca.mtimes(J.T, r)
    H = ca.mtimes(J.T, J)
    eps = 1e-12 * span
    held = ca.logic_or(ca.logic_and(z <= lb + eps, grad > 0), ca.logic_and(z >= ub - eps, grad < 0))
    free = 1 - held
    D = ca.diag(free)
    if m >= n:  # normal equations on the free controls
        Hf = ca.mtimes(ca.mtimes(D, H), D) + ca.diag(held) + _MU * ca.diag(free * (ca.diag(H) + 1e-30))
        dz = -ca.solve(Hf, free * grad)
    else:  # more controls than conditions (the free mode): the least-norm step, in units of
        # each control's range (so that no control is preferred for its units)
        S = ca.diag(span)
        Jf = ca.mtimes(ca.mtimes(J, D), S)
        JJ = ca.mtimes(Jf, Jf.T)
        JJ = JJ + (_MU * ca.trace(JJ) / m + 1e-300) * ca.SX.eye(m)
        dz = -ca.mtimes(S, ca.mtimes(Jf.T, ca.solve(JJ, r)))
    return ca.Function(name, [z, lb, ub, r, J], [dz, ca.norm_inf(free * grad), held],
                       ["z", "lb", "ub", "r", "J"], ["dz", "pgrad", "held"], {"cse": True})


def stationarity(r, J, held):
    """How far ``z`` is from a least-squares minimum, free of units and of the residual's size:
    the largest cosine, over the controls not held on a bound, between the residual ``r`` and
    the control's column of ``J`` (``|J_i' r| / (|J_i| |r|)``). At a minimum every free column
    is orthogonal to ``r`` (0); short of one the cosine stays finite however small ``r`` is (an
    absolute gradient ``J' r`` is small near any small residual, converged or not)."""
    cols = ca.sqrt(ca.sum1(J * J)).T
    grad = ca.mtimes(J.T, r)
    return ca.mmax((1 - held) * ca.fabs(grad) / (cols * ca.norm_2(r) + 1e-300))


def gn_parts(problem: Problem, name: str) -> dict:
    """The Functions the C driver (``slipopt_deadbeat.c``) calls, by its names for them:

    ``box(p, ulo, uhi) -> (lbz, ubz)``, ``r(z, p) -> r``, ``rj(z, p) -> (r, J)``,
    ``update(z, lb, ub, r, J) -> (dz, pgrad, held)`` (``_update``), ``eval(z, p, ulo, uhi)``
    (the status of a solution: the control, the prediction, the residuals, the bounds held) and
    ``cost(z, p, ulo, uhi) -> (target_rnorm, rnorm, valid, x_toe)`` (no Jacobian: the grid of
    starting points and the order of foothold candidates). ``eval`` and ``cost`` clip ``z`` into
    its box, as the solver's iterates are."""
    n = problem.z.numel()
    ins = [problem.z, problem.p, problem.ulo, problem.uhi]
    res = problem.residual
    # every output dense: the C driver and the row drivers read plain column-major arrays (a
    # structural zero of the Jacobian would otherwise shift the entries after it)
    D = ca.densify
    R = ca.Function(f"{name}_r", ins[:2], [D(res)], ["z", "p"], ["r"], {"cse": True})
    RJ = ca.Function(f"{name}_rj", ins[:2], [D(res), D(ca.jacobian(res, problem.z))], ["z", "p"],
                     ["r", "J"], {"cse": True})
    box = ca.Function(f"{name}_box", [problem.p, problem.ulo, problem.uhi], [D(problem.lbz), D(problem.ubz)],
                      ["p", "ulo", "uhi"], ["lbz", "ubz"])
    cons = problem.constraints
    zero = 0 * problem.z[0]
    g = ca.vertcat(*[c for c, _, _ in cons]) if cons else zero
    g_lo = ca.vertcat(*[lo for _, lo, _ in cons]) if cons else -ca.inf + zero
    g_hi = ca.vertcat(*[hi for _, _, hi in cons]) if cons else ca.inf + zero
    said = dict(u=problem.u, apex_next=problem.apex_next, x_toe=problem.x_toe, valid=problem.valid,
                g=g, g_lo=g_lo, g_hi=g_hi, **problem.extra)
    model_fn = ca.Function(f"{name}_model", ins, list(said.values()), ["z", "p", "ulo", "uhi"],
                           list(said))
    U = _update(n, res.numel(), f"{name}_update")

    z, p = ca.MX.sym("z", n), ca.MX.sym("p", problem.p.numel())
    ulo, uhi = ca.MX.sym("ulo", problem.ulo.numel()), ca.MX.sym("uhi", problem.uhi.numel())
    lb, ub = box(p, ulo, uhi)
    span = ca.fmax(ub - lb, 1e-300)
    zc = ca.fmin(ca.fmax(z, lb), ub)
    r0, J0 = RJ(zc, p)
    _, _, held = U(zc, lb, ub, r0, J0)
    # the status of a solution, at the clipped point as the solver's iterates are
    at_bound = ca.logic_or(zc <= lb + 1e-9 * span, zc >= ub - 1e-9 * span)
    model = model_fn(zc, p, ulo, uhi)
    outs = dict(zip(said, model, strict=True), rnorm=ca.norm_2(r0), target_rnorm=ca.norm_2(r0[:problem.target_rows]),
                stationarity=stationarity(r0, J0, held), n_held=ca.sum1(held),
                n_at_bound=ca.sum1(at_bound), lbz=lb, ubz=ub)
    evaluate = ca.Function(f"{name}_eval", [z, p, ulo, uhi], [D(v) for v in outs.values()],
                           ["z", "p", "ulo", "uhi"], list(outs))
    # the model's outputs and the residual from one graph: the exact problem's stance is then
    # integrated once for both
    both = ca.Function(f"{name}_both", ins, list(said.values()) + [D(res)], ["z", "p", "ulo", "uhi"],
                       list(said) + ["r"])
    *model_l, rc = both(zc, p, ulo, uhi)
    # the same outputs without the Jacobian (stationarity and the bounds held are NaN): all a
    # reached target's status needs, at a fraction of the exact problem's cost
    nan = ca.DM.nan()
    light = dict(outs, **dict(zip(said, model_l, strict=True)), rnorm=ca.norm_2(rc),
                 target_rnorm=ca.norm_2(rc[:problem.target_rows]), stationarity=nan, n_held=nan)
    evaluate_light = ca.Function(f"{name}_eval_light", [z, p, ulo, uhi], [D(v) for v in light.values()],
                                 ["z", "p", "ulo", "uhi"], list(light))
    cost = ca.Function(f"{name}_cost", [z, p, ulo, uhi],
                       [D(v) for v in (ca.norm_2(rc[:problem.target_rows]), ca.norm_2(rc), model_l[3], model_l[2])],
                       ["z", "p", "ulo", "uhi"], ["target_rnorm", "rnorm", "valid", "x_toe"])
    if isinstance(problem.z, ca.SX):  # a map: one SX graph each, the map evaluated once in it
        evaluate, cost, evaluate_light = _fused(evaluate), _fused(cost), _fused(evaluate_light)
    return dict(box=box, r=R, rj=RJ, update=U, eval=evaluate, cost=cost, eval_light=evaluate_light)


def _fused(f: ca.Function) -> ca.Function:
    """``f`` (a composition of SX Functions) as one SX Function with common subexpressions
    merged: the calls that each evaluate the map at the same point share one evaluation."""
    e = f.expand()
    ins = e.sx_in()
    return ca.Function(f.name(), ins, e.call(ins), f.name_in(), f.name_out(), {"cse": True})


def gn_iterate(parts: dict, name: str) -> ca.Function:
    """One iteration ``(z, p, ulo, uhi) -> (z_next, cost, step, grad)`` as one Function of the
    parts: the C driver's loop body, for CasADi's virtual machine (no compiler). The longest
    step that lowers the cost wins, as in C."""
    R, RJ, box, U = parts["r"], parts["rj"], parts["box"], parts["update"]
    z, p = ca.MX.sym("z", R.size1_in(0)), ca.MX.sym("p", R.size1_in(1))
    ulo, uhi = ca.MX.sym("ulo", box.size1_in(1)), ca.MX.sym("uhi", box.size1_in(2))
    lb, ub = box(p, ulo, uhi)
    span = ca.fmax(ub - lb, 1e-300)
    zc = ca.fmin(ca.fmax(z, lb), ub)
    r0, J0 = RJ(zc, p)
    dz, pgrad, _ = U(zc, lb, ub, r0, J0)
    c0 = 0.5 * ca.sumsqr(r0)
    # the decrease the linearised residual promises; below the cost's rounding no step is tried
    jd = ca.mtimes(J0, dz)
    pred = -ca.dot(r0, jd) - 0.5 * ca.sumsqr(jd)
    worth = pred > NO_DECREASE * c0
    z_new, c_new = zc, c0
    for a in reversed(ALPHAS):
        zt = ca.fmin(ca.fmax(zc + a * dz, lb), ub)
        ct = 0.5 * ca.sumsqr(R(zt, p))
        better = ca.logic_and(worth, ct < c0)
        z_new, c_new = ca.if_else(better, zt, z_new), ca.if_else(better, ct, c_new)
    step = ca.mmax(ca.fabs(z_new - zc) / span)
    return ca.Function(f"{name}_iter", [z, p, ulo, uhi], [z_new, c_new, step, pgrad],
                       ["z", "p", "ulo", "uhi"], ["z_next", "cost", "step", "grad"])


def gn_functions(problem: Problem, name: str):
    """``(iterate, evaluate, cost)`` of ``problem`` (``gn_iterate``, ``gn_parts``)."""
    parts = gn_parts(problem, name)
    return gn_iterate(parts, name), parts["eval"], parts["cost"]


def least_effort_solver(problem: Problem, name: str) -> ca.Function:
    """The free mode's least effort on ``problem`` as one generated Function: ``sqpmethod`` with
    ``qrqp`` (``NLP.solve_function``), libm only, for the C driver to finish a solve with."""
    return NLP(problem, problem.consistent, name).solve_function("sqpmethod", f"{name}_nlp")


def cost_tol(exact: bool) -> float:
    """Where Gauss-Newton stops on the cost: ``EXACT_COST_TOL`` on the exact problem, else
    ``COST_TOL``."""
    return EXACT_COST_TOL if exact else COST_TOL
