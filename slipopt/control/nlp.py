"""A deadbeat problem as one CasADi NLP, built once and solved by IPOPT or ``sqpmethod``.

``x`` are the free controls ``z`` (the box of ``Problem.lbz``, ``ubz``), the NLP parameters are
``(p, ulo, uhi)``, so one built solver serves every step, target and bounds. The constraints
``g``, in order: the exact model's bottom and liftoff conditions (``= 0``), the mode's
constraints (TPSC's ``k_d``), the toe inside its foothold segment (``x_toe`` within bounds the
caller gives; unbounded on flat ground), and in the free mode the target itself (``= 0``).

Objective: the least squares ``|r|^2 / 2`` of the target residual (LLC, LSC, TPSC), or the
free mode's effort (``problem.effort``) with the target's three conditions as constraints (the
free controls do not fix the energy change, so height and speed are two conditions there).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..layouts import CONTROL
from .problem import Problem, effort

__all__ = ["NLP", "SOLVERS"]

#: the nlpsol back-ends a deadbeat NLP can be solved with
SOLVERS = ("ipopt", "sqpmethod")


def _options(kind: str, verbose: bool = False) -> dict:
    """Silent solvers unless ``verbose``: then IPOPT's iteration log and timing, sqpmethod's
    iterations and status."""
    if verbose:
        o = _options(kind)
        if kind == "ipopt":
            o["ipopt"].update(print_level=5, sb="no")
            o["print_time"] = True
        else:
            o.update(print_header=True, print_iteration=True, print_status=True, print_time=True)
        return o
    if kind == "ipopt":
        # no relaxed bounds, tight constraints: an answer is an allowed control
        return {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12, "acceptable_tol": 1e-10,
                          "max_iter": 200, "bound_relax_factor": 0.0, "constr_viol_tol": 1e-10},
                "print_time": False, "calc_lam_p": False, "show_eval_warnings": False}
    return {"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False,
                                               "print_info": False, "error_on_fail": False},
            "print_header": False, "print_iteration": False, "print_status": False,
            "tol_pr": 1e-12, "tol_du": 1e-12, "max_iter": 100, "error_on_fail": False,
            "print_time": False, "calc_lam_p": False, "show_eval_warnings": False}


#: sqpmethod's options for the free mode on a stance map (SX): its Lagrangian is not convex
#: away from its minima, and with the Hessian's negative eigenvalues clipped 161 instead of 131
#: of 236 free-mode steps on momentum_vs reached their targets from Gauss-Newton's answer
#: (where both did, the clipped one found the lower effort in 12 of the 13 that differed), in
#: half the time. Not on the exact problem (there its steps took 260 ms instead of 30), nor for
#: LLC's least squares (40 of its 160 bench steps were no longer reached).
MAP_SQP = {"convexify_strategy": "eigen-clip"}


@dataclass
class NLP:
    """The built NLP of one problem and its solvers (built on first use)."""

    problem: Problem
    consistent: bool
    name: str
    verbose: bool = False

    def __post_init__(self):
        pr = self.problem
        r = pr.residual
        rows = pr.target_rows
        events = [r[i] for i in range(rows, r.numel())]
        cons = [c for c, _, _ in pr.constraints]
        self.free_mode = pr.mode.least_effort
        u = CONTROL.unpack(pr.u)
        if self.free_mode:
            # free controls do not fix the energy change: height and speed are two conditions
            target = [r[i] for i in range(rows)]
            f = effort(u, pr.p)
        else:
            target, f = [], 0.5 * ca.sumsqr(r[:rows])
        g = ca.vertcat(*events, *cons, pr.x_toe, *target)
        self.n_events, self.n_target = len(events), len(target)
        self.nlp = {"x": pr.z, "p": ca.vertcat(pr.p, pr.ulo, pr.uhi), "f": f, "g": g}
        # the terms of the Lagrangian's gradient, for the certificate of an answer (``certify``)
        x, pa = pr.z, self.nlp["p"]
        lam_g = type(x).sym("lam_g", g.numel())
        rt = r[:rows]
        # the largest each component of grad f = J' r could be, |J_i| |r|: the scale of the
        # certificate, as Gauss-Newton's stationarity
        cap = ca.sqrt(ca.sum1(ca.jacobian(rt, x) ** 2)).T * ca.norm_2(rt)
        self._kkt = ca.Function(f"{self.name}_kkt", [x, pa, lam_g],
                                [ca.gradient(f, x), ca.mtimes(ca.jacobian(g, x).T, lam_g), g, cap])
        empty = type(pr.p).zeros(0, 1)
        glo = ca.vertcat(*[lo for _, lo, _ in pr.constraints]) if cons else empty
        ghi = ca.vertcat(*[hi for _, _, hi in pr.constraints]) if cons else empty
        self.bounds = ca.Function(f"{self.name}_nlp_bounds", [pr.p, pr.ulo, pr.uhi],
                                  [pr.lbz, pr.ubz, glo, ghi])
        self._solvers: dict = {}

    def solver(self, kind: str, expand: bool = True) -> ca.Function:
        """The ``nlpsol`` of ``kind`` on this NLP. ``expand``: the exact problem's MX graphs
        expanded to SX (for CasADi's virtual machine); without it they keep the stance's
        ``mapaccum`` loops, which generated code holds once (``solve_function``)."""
        if kind not in SOLVERS:
            raise ValueError(f"unknown solver {kind!r}; solvers: {', '.join(SOLVERS)}")
        expand = expand and isinstance(self.problem.z, ca.MX)
        if (kind, expand) not in self._solvers:
            options = _options(kind, self.verbose)
            if kind == "sqpmethod" and self.free_mode and isinstance(self.problem.z, ca.SX):
                options.update(MAP_SQP)
            if expand:
                # the exact problem (its stance integrated in MX): expanded to SX graphs once,
                # its evaluations at each iteration run 2 to 3 times faster in the virtual
                # machine (the free mode's least effort, sqpmethod on this NLP: 6.4 ms a step
                # on the status campaign's median instead of 18 to 23, the same statuses), for
                # about 1.5 s more to build
                options["expand"] = True
            self._solvers[(kind, expand)] = ca.nlpsol(f"{self.name}_{kind}", kind, self.nlp, options)
        return self._solvers[(kind, expand)]

    def solve_function(self, kind: str = "sqpmethod", name: str | None = None) -> ca.Function:
        """``(z0, p, ulo, uhi, toe) -> z``: one solve from ``z0`` with the toe kept in
        ``[toe[0], toe[1]]`` [m] (``-inf, inf`` on flat ground), bounds and all, as one MX
        Function: what the C driver calls for the free mode's least effort, in ``slipopt
        codegen``'s code and in the Python controller's compiled library (``sqpmethod`` with
        ``qrqp`` generates libm-only C), and the exact free mode's compiled least effort
        (``ProblemSpec.least_effort``). Its solver's own flag and iterations are not returned:
        the caller judges ``z``. The exact problem is not expanded here: its generated code
        keeps the stance's loops (1.7 MB of C, 9 s to compile at -O1, instead of 11 MB)."""
        pr = self.problem
        z0, toe = ca.MX.sym("z0", pr.z.numel()), ca.MX.sym("toe", 2)
        p, ulo, uhi = (ca.MX.sym(n, v.numel()) for n, v in (("p", pr.p), ("ulo", pr.ulo), ("uhi", pr.uhi)))
        lbz, ubz, glo, ghi = self.bounds(p, ulo, uhi)
        zeros = ca.MX.zeros
        lbg = ca.vertcat(zeros(self.n_events), glo, toe[0], zeros(self.n_target))
        ubg = ca.vertcat(zeros(self.n_events), ghi, toe[1], zeros(self.n_target))
        sol = self.solver(kind, expand=False)(x0=ca.fmin(ca.fmax(z0, lbz), ubz), p=ca.vertcat(p, ulo, uhi),
                                lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
        return ca.Function(name or f"{self.name}_{kind}_solve", [z0, p, ulo, uhi, toe], [sol["x"]],
                           ["z0", "p", "ulo", "uhi", "toe"], ["z"])

    def certify(self, z, p, ulo, uhi, lam: dict, toe=(-np.inf, np.inf), tol: float = 1e-6) -> tuple[bool, bool]:
        """Whether ``z`` is a KKT point of the NLP with the multipliers ``lam`` (``solve``) given
        the signs their bounds allow, and whether a bound or an inequality holds it there:
        ``(certified, held)``. Each multiplier of an inequality or a bound that is not active
        is set to 0 and each active one's is kept only with the sign that says the bound holds
        the solution in (CasADi: positive at an upper bound, negative at a lower one); then the
        Lagrangian's gradient ``grad f + J_g' lam_g + lam_x`` must vanish to ``tol`` of the size
        of its terms, component by component. The solver's own success flag is not read.
        Only an answer whose objective is the least squares of the target (not the free mode's
        effort) can be certified as the closest allowed control."""
        if self.free_mode:
            return False, False
        lbz, ubz, glo, ghi = (np.asarray(v).ravel() for v in self.bounds(p, ulo, uhi))
        lbg = np.r_[np.zeros(self.n_events), glo, toe[0]]
        ubg = np.r_[np.zeros(self.n_events), ghi, toe[1]]
        z = np.asarray(z, dtype=float).ravel()
        pa = np.r_[p, ulo, uhi]
        lam_g, lam_x = np.asarray(lam["lam_g"], dtype=float), np.asarray(lam["lam_x"], dtype=float)

        def signed(lam_v, v, lo, hi):
            near = lambda b: np.isfinite(b) & (np.abs(v - b) <= 1e-8 * np.maximum(1.0, np.abs(b)))  # noqa: E731 - a one-line local formula, named for its use
            eq = lo == hi
            up, down = near(hi) & ~eq, near(lo) & ~eq
            kept = np.where(up, np.fmax(lam_v, 0), np.where(down, np.fmin(lam_v, 0), 0.0))
            return np.where(eq, lam_v, kept), up | down

        g = np.asarray(self._kkt(z, pa, np.zeros(lam_g.size))[2]).ravel()
        lg, g_act = signed(lam_g, g, lbg, ubg)
        lx, x_act = signed(lam_x, z, lbz, ubz)
        grad_f, jg, _, cap = (np.asarray(v).ravel() for v in self._kkt(z, pa, lg))
        scale = cap + np.abs(jg) + np.abs(lx) + 1e-300
        certified = bool(np.all(np.abs(grad_f + jg + lx) <= tol * scale))
        ineq = np.r_[lbg != ubg]
        size = np.max(scale)
        held = bool(np.any((np.abs(lg) > tol * size) & g_act & ineq) or np.any((np.abs(lx) > tol * size) & x_act))
        return certified, held

    def solve(self, kind: str, z0, p, ulo, uhi, toe=(-np.inf, np.inf)):
        """Solve from ``z0``; returns ``(z, iterations, success flag, multipliers)``."""
        lbz, ubz, glo, ghi = (np.asarray(v).ravel() for v in self.bounds(p, ulo, uhi))
        lbg = np.r_[np.zeros(self.n_events), glo, toe[0], np.zeros(self.n_target)]
        ubg = np.r_[np.zeros(self.n_events), ghi, toe[1], np.zeros(self.n_target)]
        z0 = np.clip(np.asarray(z0, dtype=float).ravel(), lbz, ubz)
        args = dict(x0=z0, p=np.r_[p, ulo, uhi], lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
        S = self.solver(kind)
        res = S(**args)
        st = S.stats()
        lam = {"lam_x": np.asarray(res["lam_x"]).ravel(), "lam_g": np.asarray(res["lam_g"]).ravel()}
        return np.asarray(res["x"]).ravel(), int(st.get("iter_count", 0)), bool(st.get("success")), lam
