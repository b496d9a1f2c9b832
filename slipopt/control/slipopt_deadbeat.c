/* slipopt's deadbeat solver in C (slipopt_deadbeat.h): the driver of the generated Functions of
   one deadbeat problem. slipopt_db_config.h, written by slipopt for one mode and one map, names
   those Functions, their sizes and output positions, the layouts' positions and the constants
   (slipopt.control.driver); everything else is here, once, for the Python controllers, the
   batch solver and the standalone program alike.

   Projected Gauss-Newton (slipopt.control.gauss_newton): at z, clipped into its box, the
   residual r and its Jacobian J, the step dz of the generated update, and the longest of the
   steps 1, 1/2, ..., 1/256 that lowers |r|^2 / 2 after clipping (the same choice as the SX
   iteration the virtual machine runs). A row stops when no control moved by more than STEP_TOL
   of its range, or the cost is below COST_TOL.

   A solve starts from the caller's start if there is one (a warm start), then from its guide's
   when the configuration names one (a cheaper map's solution, compiled from this same file
   with another configuration: DB_CONFIG_HEADER and DB_API), then from the grid; the exact
   model's controller starts from its guide map's answer with the stance durations, and flies
   every ok on the exact simulator before it says so. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#ifdef DB_CONFIG_HEADER /* a guide's driver (slipopt_guideN_driver.c) names its own */
#include DB_CONFIG_HEADER
#else
#include "slipopt_db_config.h"
#endif
#include "slipopt_deadbeat.h"

/* the exported names: slipopt_db_* for the problem itself, the guide's own prefix in a guide's
   driver (its configuration defines DB_API) */
#ifndef DB_API
#define DB_API(name) slipopt_db_##name
#endif

#ifndef CASADI_SYMBOL_EXPORT
#if defined(_WIN32)
#define CASADI_SYMBOL_EXPORT __declspec(dllexport)
#else
#define CASADI_SYMBOL_EXPORT __attribute__((visibility("default")))
#endif
#endif

/* the points of the grid of starting points */
#define DB_GRID (DB_GRID_ANGLES * DB_GRID_SECOND)

/* the work memory of one call of any generated Function of the problem */
typedef struct {
  const double* arg[DB_SZ_ARG];
  double* res[DB_SZ_RES];
  long long iw[DB_SZ_IW > 0 ? DB_SZ_IW : 1];
  double w[DB_SZ_W > 0 ? DB_SZ_W : 1];
} db_work;

static int db_box(db_work* m, const double* p, const double* ulo, const double* uhi, double* lb,
                  double* ub) {
  m->arg[0] = p; m->arg[1] = ulo; m->arg[2] = uhi;
  m->res[0] = lb; m->res[1] = ub;
  return DB_BOX(m->arg, m->res, m->iw, m->w, 0);
}

static double db_half_sumsqr(const double* r) {
  double c = 0;
  for (int i = 0; i < DB_NR; ++i) c += r[i] * r[i];
  return 0.5 * c;
}

static void db_clip(double* z, const double* lb, const double* ub) {
  for (int j = 0; j < DB_NZ; ++j) z[j] = fmin(fmax(z[j], lb[j]), ub[j]);
}

/* what the judge reads of a solution's evaluation (DB_EVAL, or DB_EVAL_LIGHT without the
   Jacobian: stationarity and n_held NaN) */
typedef struct {
  double u[DB_NU], apex[DB_NA], g[DB_NG], g_lo[DB_NG], g_hi[DB_NG];
  double valid, rnorm, target_rnorm, stationarity, n_held, n_at_bound, x_toe;
  int flag;  /* the generated code's */
} db_eval_out;

static int db_evaluate(db_work* m, int light, const double* z, const double* p,
                       const double* ulo, const double* uhi, db_eval_out* e) {
  e->valid = 0; e->rnorm = NAN; e->target_rnorm = NAN; e->stationarity = NAN; e->n_held = 0;
  e->n_at_bound = 0; e->x_toe = NAN;
  for (int j = 0; j < DB_SZ_RES; ++j) m->res[j] = NULL;
  m->arg[0] = z; m->arg[1] = p; m->arg[2] = ulo; m->arg[3] = uhi;
  m->res[DB_EV_u] = e->u;
  m->res[DB_EV_apex_next] = e->apex;
  m->res[DB_EV_valid] = &e->valid;
  m->res[DB_EV_g] = e->g;
  m->res[DB_EV_g_lo] = e->g_lo;
  m->res[DB_EV_g_hi] = e->g_hi;
  m->res[DB_EV_rnorm] = &e->rnorm;
  m->res[DB_EV_target_rnorm] = &e->target_rnorm;
  m->res[DB_EV_stationarity] = &e->stationarity;
  m->res[DB_EV_n_held] = &e->n_held;
  m->res[DB_EV_n_at_bound] = &e->n_at_bound;
  m->res[DB_EV_x_toe] = &e->x_toe;
  return e->flag = (light ? DB_EVAL_LIGHT : DB_EVAL)(m->arg, m->res, m->iw, m->w, 0);
}

/* Gauss-Newton from z (overwritten with the solution); returns the flag of the generated code
   (0 on success). The full step is tried with the Jacobian: taken (the usual case near a
   solution), its residual and Jacobian start the next iteration. Where the residual falls
   quadratically and the next full step is expected to end the solve, the step is tried
   without its Jacobian, which is evaluated only if the solve goes on: the iterates are the
   same either way. With `last` given, that step is tried by the light evaluation, which the
   judge then reads (*last_at_z: it is the evaluation at the returned z). */
static int db_gn(db_work* m, double* z, const double* p, const double* ulo, const double* uhi,
                 long long max_iter, double step_tol, double cost_tol, long long* iters,
                 double* cost, db_eval_out* last, int* last_at_z) {
  double lb[DB_NZ], ub[DB_NZ], span[DB_NZ], r[DB_NR], J[DB_NR * DB_NZ], dz[DB_NZ], zt[DB_NZ],
      rt[DB_NR], Jt[DB_NR * DB_NZ], held[DB_NZ], pgrad = 0, r_prev = INFINITY;
  int flag = db_box(m, p, ulo, uhi, lb, ub);
  if (flag) return flag;
  for (int j = 0; j < DB_NZ; ++j) span[j] = fmax(ub[j] - lb[j], 1e-300);
  db_clip(z, lb, ub);
  *iters = 0;
  *cost = NAN;
  m->arg[0] = z; m->arg[1] = p;
  m->res[0] = r; m->res[1] = J;
  if ((flag = DB_RJ(m->arg, m->res, m->iw, m->w, 0))) return flag;
  if (last_at_z) *last_at_z = 0;
  if (db_half_sumsqr(r) <= cost_tol) {  /* the start solves the problem already */
    *cost = db_half_sumsqr(r);
    return 0;
  }
  while (*iters < max_iter) {
    double c0 = db_half_sumsqr(r), c_new = c0, rn = sqrt(2 * c0);
    /* the quadratic model |r_next| ~ |r|^3 / |r_prev|^2 at the stop's residual or below */
    int lazy = isfinite(r_prev) && rn < r_prev &&
               rn * rn * rn <= sqrt(2 * cost_tol) * r_prev * r_prev;
    m->arg[0] = z; m->arg[1] = lb; m->arg[2] = ub; m->arg[3] = r; m->arg[4] = J;
    m->res[0] = dz; m->res[1] = &pgrad; m->res[2] = held;
    if ((flag = DB_UPDATE(m->arg, m->res, m->iw, m->w, 0))) return flag;
    double a = 1.0, step = 0.0;
    int taken = 0, have_j = 0;
    /* the decrease the linearised residual promises: below the rounding of the cost, no step
       can show one (a least-squares minimum to machine precision), and none is tried */
    double pred = 0;
    for (int i = 0; i < DB_NR; ++i) {
      double jd = 0;
      for (int j = 0; j < DB_NZ; ++j) jd += J[i + DB_NR * j] * dz[j];
      pred -= r[i] * jd + 0.5 * jd * jd;
    }
    int worth = pred > DB_NO_DECREASE * c0;
    int light = 0;
    for (int t = 0; worth && t < DB_N_ALPHAS && !taken; ++t, a *= 0.5) {
      int with_j = t == 0 && !lazy;
      double ct;
      for (int j = 0; j < DB_NZ; ++j) zt[j] = z[j] + a * dz[j];
      db_clip(zt, lb, ub);
      light = t == 0 && lazy && last != NULL;
      if (light) {  /* the judge's evaluation at once: its residual norm is the step's */
        if ((flag = db_evaluate(m, 1, zt, p, ulo, uhi, last))) return flag;
        ct = 0.5 * last->rnorm * last->rnorm;
      } else {
        m->arg[0] = zt; m->arg[1] = p;
        m->res[0] = rt; m->res[1] = with_j ? Jt : NULL;
        if ((flag = (with_j ? DB_RJ : DB_R)(m->arg, m->res, m->iw, m->w, 0))) return flag;
        ct = db_half_sumsqr(rt);
      }
      if (ct < c0) {  /* false for NaN: a step out of the map's domain is never taken */
        for (int j = 0; j < DB_NZ; ++j) {
          double d = fabs(zt[j] - z[j]) / span[j];
          if (d > step) step = d;
          z[j] = zt[j];
        }
        if (!light)
          for (int i = 0; i < DB_NR; ++i) r[i] = rt[i];
        have_j = with_j;
        if (have_j)
          for (int i = 0; i < DB_NR * DB_NZ; ++i) J[i] = Jt[i];
        c_new = ct;
        taken = 1;
      }
    }
    ++*iters;
    *cost = c_new;
    r_prev = rn;
    if (last_at_z) *last_at_z = taken && light;
    if (step <= step_tol || c_new <= cost_tol) break;
    if (last_at_z) *last_at_z = 0;
    if (taken && !have_j) {  /* a shortened or lazy step: its Jacobian is still to come */
      m->arg[0] = z; m->arg[1] = p;
      m->res[0] = r; m->res[1] = J;
      if ((flag = DB_RJ(m->arg, m->res, m->iw, m->w, 0))) return flag;
    }
  }
  return 0;
}

/* Gauss-Newton on rows i0 <= i < i1 (the Python controllers' solver): z0, p, ulo, uhi row by
   row; z_out and info = (iterations, cost) row by row. */
CASADI_SYMBOL_EXPORT int DB_API(gn_rows)(const double* z0, const double* p, const double* ulo,
                                         const double* uhi, double* z_out, double* info,
                                         long long max_iter, double step_tol, double cost_tol,
                                         long long i0, long long i1) {
  db_work* m = malloc(sizeof(db_work));
  if (!m) return 2;
  int flag = 0;
  for (long long i = i0; i < i1 && !flag; ++i) {
    double* z = z_out + i * DB_NZ;
    long long it = 0;
    double cost = 0;
    for (int j = 0; j < DB_NZ; ++j) z[j] = z0[i * DB_NZ + j];
    flag = db_gn(m, z, p + i * DB_NP, ulo + i * DB_NU, uhi + i * DB_NU, max_iter, step_tol,
                 cost_tol, &it, &cost, NULL, NULL);
    info[DB_NGI * i + DB_GNI_iterations] = (double)it;
    info[DB_NGI * i + DB_GNI_cost] = cost;
  }
  free(m);
  return flag;
}

/* --- one deadbeat solve ------------------------------------------------------------------ */

typedef struct {
  double z[DB_NZ];
  double u[DB_NU];
  double apex[DB_NA];
  double residual;
  int status;
  int violates;  /* a constraint the box cannot hold (TPSC's k_d) is violated */
  int mirror;    /* failed as a mirror root: another start can find the right root */
} db_solution;

static int db_tight(double v, double b) {
  return isfinite(b) && fabs(v - b) <= 1e-9 * fmax(1.0, fabs(b));
}

#if DB_HAS_STEP
/* the exact simulator's step (slipopt/exact/step_rows.c in slipopt_step.c: the code of
   slipopt.exact.batch.step_batch) */
int slipopt_step_rows(const double* apex, const double* control, const double* y_ground,
                      const double* par, double* td_rows, double* b_rows, double* lo_rows,
                      double* apex_next, double* x_toe_out, double* stance_time, double* t_apex,
                      double* status_out, long long i0, long long i1);

/* One exact step of u from (x, y, vx) over flat ground at y_ground, with the physical
   parameters m, l0, g, f_wind, in the apex's frame (x = 0 there, as step_batch): the next apex
   and the toe's position; returns the step's status code (DB_STEP_OK: it reached its apex). */
static int db_fly(double x, double y, double vx, const double* u, double y_ground, double m,
                  double l0, double g, double f_wind, double apex_next[3], double* x_toe) {
  double apex[DB_NA], par[DB_NPAR], rows[3 * DB_EVENT_SIZE], st = NAN, ta = NAN, status = NAN;
  apex[DB_APEX_x] = 0.0; apex[DB_APEX_y] = y; apex[DB_APEX_vx] = vx;
  par[DB_PAR_m] = m; par[DB_PAR_l0] = l0; par[DB_PAR_g] = g; par[DB_PAR_f_wind] = f_wind;
  for (int j = 0; j < DB_NA; ++j) apex_next[j] = NAN;
  *x_toe = NAN;
  if (slipopt_step_rows(apex, u, &y_ground, par, rows, rows + DB_EVENT_SIZE,
                        rows + 2 * DB_EVENT_SIZE, apex_next, x_toe, &st, &ta, &status, 0, 1))
    return -1;
  apex_next[DB_APEX_x] += x;
  *x_toe += x;
  return status == DB_STEP_OK ? DB_STEP_OK : (isfinite(status) ? (int)status : -1);
}

/* The exact simulator's step of the control u from apex over flat ground at height 0 with the
   setup's m, l0, g, f_wind (slipopt.exact.batch.step_batch; a robot's plant for tests): the
   next apex into apex_next (NaN if none). Returns 0 when the step reached its next apex. */
CASADI_SYMBOL_EXPORT int DB_API(simulate)(const slipopt_db_setup* setup, const double apex[3],
                                          const double u[5], double apex_next[3]) {
  double x_toe;
  return db_fly(apex[DB_APEX_x], apex[DB_APEX_y], apex[DB_APEX_vx], u, 0.0, setup->m,
                setup->l0, setup->g, setup->f_wind, apex_next, &x_toe) != DB_STEP_OK;
}
#endif

#if DB_VERIFY
/* Whether the exact simulator's step of u from the apex in p lands on the target within
   DB_VERIFY_TOL (the largest of |dx|, |dy|, |dvx| [m, m/s]) with the toe in [toe[0], toe[1]]:
   Deadbeat._exact_miss, the promise an exact ok keeps. */
static int db_verified(const double* p, const double* u, const double toe[2]) {
  double next[DB_NA], x_toe;
  int code = db_fly(p[DB_P_x], p[DB_P_y], p[DB_P_vx], u, p[DB_P_y_ground], p[DB_P_m],
                    p[DB_P_l0], p[DB_P_g], p[DB_P_f_wind], next, &x_toe);
  double miss = fmax(fabs(next[DB_APEX_x] - p[DB_P_x_target]),
                     fmax(fabs(next[DB_APEX_y] - p[DB_P_y_target]),
                          fabs(next[DB_APEX_vx] - p[DB_P_vx_target])));
  /* false for NaN: a step without an apex is not verified */
  return code == DB_STEP_OK && miss <= DB_VERIFY_TOL && x_toe >= toe[0] - 1e-12 &&
         x_toe <= toe[1] + 1e-12;
}
#endif

/* The status of the solution z from its evaluation e (light: DB_EVAL_LIGHT's, without the
   Jacobian: -1 where that cannot decide, anything but ok); slipopt.control.judge.judge. */
static int db_decide(const db_eval_out* e, int light, const double* z, const double* p,
                     int consistent, const double toe[2], db_solution* s) {
  for (int j = 0; j < DB_NU; ++j) s->u[j] = e->u[j];
  for (int j = 0; j < DB_NA; ++j) s->apex[j] = e->apex[j];
  for (int j = 0; j < DB_NZ; ++j) s->z[j] = z[j];
  s->residual = e->target_rnorm;
  int flag = e->flag;
  int finite = isfinite(e->rnorm) && isfinite(s->residual);
  for (int j = 0; j < DB_NU; ++j) finite = finite && isfinite(s->u[j]);
  for (int j = 0; j < DB_NA; ++j) finite = finite && isfinite(s->apex[j]);
  int g_ok = 1, g_active = 0, g_finite = !flag;
  for (int j = 0; j < DB_NG && !flag; ++j) {
    const double g = e->g[j], lo = e->g_lo[j], hi = e->g_hi[j];
    g_ok = g_ok && g >= lo - 1e-9 * fabs(lo) - 1e-12 && g <= hi + 1e-9 * fabs(hi) + 1e-12;
    g_active = g_active || db_tight(g, lo) || db_tight(g, hi);
    g_finite = g_finite && isfinite(g);
  }
  /* a violated constraint marks the control as not allowed, whatever the status (as
     judge.judge); the toe's segment [toe[0], toe[1]] is one on a terrain */
  s->violates = g_finite && !g_ok;
  s->mirror = 0;
  if (flag || !finite || e->valid < 0.5 || !g_ok) return s->status = SLIPOPT_DB_FAILED;
  double x_toe = e->x_toe;
  if (!(x_toe >= toe[0] - 1e-12 && x_toe <= toe[1] + 1e-12)) {
    s->violates = 1;
    return s->status = SLIPOPT_DB_FAILED;
  }
  g_active = g_active || db_tight(x_toe, toe[0]) || db_tight(x_toe, toe[1]);
  /* the mirror root: a predicted apex moving against the target's speed is never reached */
  double vt = p[DB_P_vx_target], rnorm = e->rnorm;
  int mirror = vt != 0 && s->apex[DB_APEX_vx] * vt <= 0;
  if (rnorm <= DB_TOL && !mirror) return s->status = SLIPOPT_DB_OK;
  if (light) return -1;
  if (mirror) {  /* a root, not a certificate: failed (judge.judge) */
    s->mirror = 1;
    return s->status = SLIPOPT_DB_FAILED;
  }
  /* the exact model's bottom and liftoff rows: a point that misses them is no stance */
  if (sqrt(fmax(rnorm * rnorm - s->residual * s->residual, 0.0)) > DB_TOL)
    return s->status = SLIPOPT_DB_FAILED;
  /* a constraint on its bound (TPSC's k_d, the toe's segment): only an NLP's multipliers
     could certify the answer, and this solver has none */
  if (g_active || !(e->stationarity <= DB_STATIONARY)) return s->status = SLIPOPT_DB_FAILED;
  if (consistent || DB_FREE_MODE || e->n_held > 0) return s->status = SLIPOPT_DB_INFEASIBLE;
  return s->status = SLIPOPT_DB_CLOSEST;
}

/* The status of the solution z: a reached target is told by the light evaluation (no
   Jacobian; `known` when Gauss-Newton made it at z already, else NULL); anything else by the
   full one. On the exact model an ok is flown by the exact simulator first, and is failed if it
   misses. */
static int db_judge(db_work* m, const double* z, const double* p, const double* ulo,
                    const double* uhi, int consistent, const double toe[2], db_solution* s,
                    const db_eval_out* known) {
  db_eval_out e;
  if (!known) {
    db_evaluate(m, 1, z, p, ulo, uhi, &e);
    known = &e;
  }
  if (db_decide(known, 1, z, p, consistent, toe, s) < 0) {
    db_evaluate(m, 0, z, p, ulo, uhi, &e);
    db_decide(&e, 0, z, p, consistent, toe, s);
  }
#if DB_VERIFY
  if (s->status == SLIPOPT_DB_OK && !s->violates && !db_verified(p, s->u, toe))
    s->status = SLIPOPT_DB_FAILED;
#endif
  return s->status;
}

/* a key better solutions sort first by (Deadbeat._Solution.key): allowed, status, residual */
static int db_better(const db_solution* a, const db_solution* b) {
  if (a->violates != b->violates) return a->violates < b->violates;
  if (a->status != b->status) return a->status < b->status;
  return a->residual < b->residual;  /* NaN never wins */
}

/* the best answer so far of one solve, and the iterations spent */
typedef struct {
  db_solution top;
  int have;
  long long iterations;
} db_best;

/* whether the starts in turn stop at the best answer: the target reached, or a certified
   least-squares minimum of a map that does not keep the energy, with an allowed control
   (solvers._final) */
static int db_final(const db_best* b) {
  return b->have && !b->top.violates &&
         (b->top.status == SLIPOPT_DB_OK || b->top.status == SLIPOPT_DB_CLOSEST);
}

/* Gauss-Newton from z0 and the status of its answer, kept in b if better; z_end (if given)
   the point it stopped at. Returns the flag of the generated code. */
static int db_try(db_work* m, const double* z0, const double* p, const double* ulo,
                  const double* uhi, int consistent, const double toe[2], db_best* b,
                  double* z_end) {
  double z[DB_NZ], cost;
  long long it = 0;
  db_solution sol;
  for (int j = 0; j < DB_NZ; ++j) z[j] = z0[j];
  db_eval_out last;
  int at_z = 0;
  int flag = db_gn(m, z, p, ulo, uhi, DB_MAX_ITER, DB_STEP_TOL, DB_COST_TOL, &it, &cost, &last,
                   &at_z);
  b->iterations += it;
  if (flag) return flag;
  db_judge(m, z, p, ulo, uhi, consistent, toe, &sol, at_z ? &last : NULL);
  if (!b->have || db_better(&sol, &b->top)) b->top = sol;
  b->have = 1;
  if (z_end)
    for (int j = 0; j < DB_NZ; ++j) z_end[j] = z[j];
  return 0;
}

/* z with every control on a bound of [lb, ub] moved a tenth of its span inside, into zi;
   whether any was (Starts.inward) */
static int db_inward(const double* z, const double* lb, const double* ub, double* zi) {
  int moved = 0;
  for (int j = 0; j < DB_NZ; ++j) {
    double span = ub[j] - lb[j];
    zi[j] = z[j];
    if (z[j] <= lb[j] + 1e-9 * span) { zi[j] = lb[j] + 0.1 * span; moved = 1; }
    else if (z[j] >= ub[j] - 1e-9 * span) { zi[j] = ub[j] - 0.1 * span; moved = 1; }
  }
  return moved;
}

#if !DB_EXACT
#if DB_FREE_MODE || DB_SECOND_IS_STIFFNESS
/* point b of numpy.geomspace(lo, hi, n) */
static double db_geomspace(double lo, double hi, int b, int n) {
  if (b == 0) return lo;
  if (b == n - 1) return hi;
  double a = log10(lo);
  return pow(10.0, b * ((log10(hi) - a) / (n - 1)) + a);
}
#endif

/* slipopt.control.starts.Starts.grid: DB_GRID_ANGLES touchdown angles inside the box by
   DB_GRID_SECOND values of the second control (stiffness geometrically); the free mode: legs at
   rest length, DB_GRID_SECOND stiffnesses. */
static int db_grid(const double* lb, const double* ub, const double* p, int n_angles,
                   int n_second, double* pts) {
  int n = 0;
  /* the same numbers as numpy's linspace and geomspace in Starts.grid */
  double th_step = (ub[0] - lb[0]) / (n_angles + 1);
  for (int a = 1; a <= n_angles; ++a) {
    double th = a * th_step + lb[0];
    for (int b = 0; b < n_second; ++b) {
      double* z = pts + DB_NZ * n++;
#if DB_FREE_MODE
      double k_lo = fmax(lb[DB_U_k_c], lb[DB_U_k_d]), k_hi = fmin(ub[DB_U_k_c], ub[DB_U_k_d]);
      double legs = fmin(fmax(p[DB_P_l0], fmax(lb[DB_U_r_td], lb[DB_U_r_lo])),
                         fmin(ub[DB_U_r_td], ub[DB_U_r_lo]));
      double k = db_geomspace(k_lo, k_hi, b, n_second);
      z[DB_U_theta_td] = th; z[DB_U_r_td] = legs; z[DB_U_r_lo] = legs;
      z[DB_U_k_c] = k; z[DB_U_k_d] = k;
#else
      (void)p;
      z[0] = th;
#if DB_SECOND_IS_STIFFNESS
      z[1] = db_geomspace(fmax(lb[1], 1e-9), ub[1], b, n_second);
#else
      z[1] = (b + 1) * ((ub[1] - lb[1]) / (n_second + 1)) + lb[1];
#endif
#endif
    }
  }
  return n;
}

/* The grid of the box [lb, ub] (pts; n_angles by n_second points) and its first n_best points
   best first (best): valid ones with the toe inside its segment first, then by the residual of
   their targets (candidates.start_order; invalid and key per point). Returns the number of
   points, or -1 on a flag of the generated code. */
static int db_order_n(db_work* m, const double* p, const double* ulo, const double* uhi,
                      const double toe[2], const double* lb, const double* ub, int n_angles,
                      int n_second, int n_best, double* pts, int* invalid, double* key,
                      int* best) {
  int n = db_grid(lb, ub, p, n_angles, n_second, pts);
  for (int i = 0; i < n; ++i) {
    double target_rnorm = NAN, rnorm = NAN, valid = 0, x_toe = NAN;
    m->arg[0] = pts + DB_NZ * i; m->arg[1] = p; m->arg[2] = ulo; m->arg[3] = uhi;
    m->res[DB_CO_target_rnorm] = &target_rnorm; m->res[DB_CO_rnorm] = &rnorm;
    m->res[DB_CO_valid] = &valid; m->res[DB_CO_x_toe] = &x_toe;
    if (DB_COST(m->arg, m->res, m->iw, m->w, 0)) return -1;
    int ok = valid > 0.5;
    invalid[i] = !(ok && x_toe >= toe[0] && x_toe <= toe[1]);
    key[i] = !ok || !isfinite(target_rnorm) ? INFINITY : target_rnorm;
  }
  /* every point in order (a stable selection: the first of equals first, as numpy's lexsort) */
  int used[DB_GRID] = {0};
  for (int t = 0; t < n && t < n_best; ++t) {
    int pick = -1;
    for (int i = 0; i < n; ++i) {
      if (used[i]) continue;
      if (pick < 0 || invalid[i] < invalid[pick] ||
          (invalid[i] == invalid[pick] && key[i] < key[pick]))
        pick = i;
    }
    best[t] = pick;
    used[pick] = 1;
  }
  return n;
}

/* db_order_n on the whole grid, every point in order */
static int db_order(db_work* m, const double* p, const double* ulo, const double* uhi,
                    const double toe[2], const double* lb, const double* ub, double* pts,
                    int* invalid, double* key, int* best) {
  return db_order_n(m, p, ulo, uhi, toe, lb, ub, DB_GRID_ANGLES, DB_GRID_SECOND, DB_GRID, pts,
                    invalid, key, best);
}

/* The grid's stage of a cold solve: Gauss-Newton from each of the grid's best points in turn
   until one reaches the target (the first DB_N_STARTS are tried; the rest only while no start
   has reached anything but failed, as GaussNewtonSolver.solve), then a second opinion from the
   best answer moved off the bounds of the box (Starts.inward). */
static int db_grid_stage(db_work* m, const double* p, const double* ulo, const double* uhi,
                         int consistent, const double toe[2], const double* lb,
                         const double* ub, db_best* b) {
  double pts[DB_GRID * DB_NZ], key[DB_GRID];
  int invalid[DB_GRID], best[DB_GRID];
  int n = db_order(m, p, ulo, uhi, toe, lb, ub, pts, invalid, key, best);
  if (n < 0) return 1;
  int flag = 0, tried = 0;
  for (int t = 0; t < n && !flag; ++t) {
    if (tried >= DB_N_STARTS && !(b->top.status == SLIPOPT_DB_FAILED || b->top.mirror)) break;
    flag = db_try(m, pts + DB_NZ * best[t], p, ulo, uhi, consistent, toe, b, NULL);
    ++tried;
    if (db_final(b)) return flag;
  }
  /* a minimum on a bound of the box can be a local one: a second opinion from the answer with
     every control on a bound moved a tenth of its span inside */
  if (b->have && !flag && !DB_FREE_MODE &&
      (b->top.status == SLIPOPT_DB_INFEASIBLE || b->top.status == SLIPOPT_DB_FAILED)) {
    double zi[DB_NZ];
    if (db_inward(b->top.z, lb, ub, zi)) flag = db_try(m, zi, p, ulo, uhi, consistent, toe, b, NULL);
  }
  return flag;
}
#endif

#if DB_HAS_GUIDE
/* the guide's driver: the same code compiled for a cheaper problem (slipopt_db_config.h names
   it): DB_GUIDE(guess) a start for this map's problem, DB_GUIDE(timed) and DB_GUIDE(polished)
   the exact problem's starts (the map's controls and its stance durations) */
int DB_GUIDE(guess)(const double* p, const double* ulo, const double* uhi, const double* toe,
                    double* z_out);
int DB_GUIDE(timed)(const double* p, const double* ulo, const double* uhi, const double* toe,
                    long long consistent, double* z_out, double* info);
int DB_GUIDE(polished)(const double* p, const double* ulo, const double* uhi, const double* toe,
                       long long count, double* z_out);
#endif

#if DB_EXACT
/* The exact problem's cold stage (Strategy._solve_exact): from the guide map's answer with its
   stance durations; if that does not reach the target, from it moved off the bounds, from
   where it stopped, and from the guide's answers from each of its grid's 2 DB_N_STARTS best
   points, in turn until one reaches the target. */
static int db_exact_stage(db_work* m, const double* p, const double* ulo, const double* uhi,
                          int consistent, const double toe[2], const double* lb,
                          const double* ub, db_best* b) {
  double z0[DB_NZ], z_end[DB_NZ], zi[DB_NZ], info[DB_NSI], more[2 * DB_N_STARTS * DB_NZ];
  int flag = DB_GUIDE(timed)(p, ulo, uhi, toe, consistent, z0, info);
  b->iterations += (long long)info[DB_SI_iterations];
  if (flag) return flag;
  int usable = 1;
  for (int j = 0; j < DB_NZ; ++j) usable = usable && isfinite(z0[j]);
  if (usable) {
    if ((flag = db_try(m, z0, p, ulo, uhi, consistent, toe, b, z_end)) || db_final(b)) return flag;
    if (db_inward(z0, lb, ub, zi) &&
        ((flag = db_try(m, zi, p, ulo, uhi, consistent, toe, b, NULL)) || db_final(b)))
      return flag;
    if ((flag = db_try(m, z_end, p, ulo, uhi, consistent, toe, b, NULL)) || db_final(b))
      return flag;
  }
  int n = DB_GUIDE(polished)(p, ulo, uhi, toe, 2 * DB_N_STARTS, more);
  if (n < 0) return 1;
  for (int t = 0; t < n && !flag && !db_final(b); ++t) {
    const double* z = more + DB_NZ * t;
    int ok = z[DB_NZ - 2] > 0 && z[DB_NZ - 1] > 0;  /* false for NaN */
    for (int j = 0; j < DB_NZ; ++j) ok = ok && isfinite(z[j]);
    if (ok) flag = db_try(m, z, p, ulo, uhi, consistent, toe, b, NULL);
  }
  return flag;
}
#endif

/* One deadbeat solve of the parameters p: from z_start first if given (a warm start: its
   answer stands if it reaches the target with an allowed control), then cold: from the guide's
   start (a map with a guide: its answer stands on the same terms), then the grid's stage (the
   exact problem: its own stage); the free mode then the least effort. */
static int db_solve_p(db_work* m, const double* p, const double* ulo, const double* uhi,
                      int consistent, const double toe[2], const double* z_start,
                      double* z_out, slipopt_db_result* out) {
  double lb[DB_NZ], ub[DB_NZ];
  int flag = db_box(m, p, ulo, uhi, lb, ub), least_effort = 0;
  db_best b;
  b.have = 0;
  b.iterations = 0;
  memset(&b.top, 0, sizeof b.top);
  /* crossed bounds: no control of U keeps the mode's energy relation (Deadbeat._empty_box);
     infeasible with no control, as Python's None */
  for (int j = 0; j < DB_NZ && !flag; ++j) {
    if (!(lb[j] <= ub[j] + 1e-12 * fmax(1.0, fabs(ub[j])))) {
      if (z_out)
        for (int i = 0; i < DB_NZ; ++i) z_out[i] = NAN;
      for (int i = 0; i < DB_NU; ++i) out->u[i] = NAN;
      for (int i = 0; i < DB_NA; ++i) out->apex[i] = NAN;
      for (int i = 0; i < SLIPOPT_DB_MAX_Z; ++i) out->z[i] = NAN;
      out->nz = DB_NZ;
      out->residual = NAN;
      out->iterations = 0;
      out->least_effort = 0;
      return out->status = SLIPOPT_DB_INFEASIBLE;
    }
  }
  int usable = z_start != NULL;
  for (int j = 0; usable && j < DB_NZ; ++j) usable = isfinite(z_start[j]);
  if (usable && !flag) {
#if DB_EXACT
    /* on the exact model the warm start's residual first (no Jacobian, a tenth of its cost): a
       start that solves the problem already is judged as it is, and one farther than
       DB_WARM_MAX is no better than the guide map's answer, which the cold solve starts from */
    double zc[DB_NZ], r[DB_NR];
    for (int j = 0; j < DB_NZ; ++j) zc[j] = fmin(fmax(z_start[j], lb[j]), ub[j]);
    m->arg[0] = zc; m->arg[1] = p;
    m->res[0] = r; m->res[1] = NULL;
    flag = DB_R(m->arg, m->res, m->iw, m->w, 0);
    double rs = sqrt(2 * db_half_sumsqr(r));
    if (!flag && rs <= sqrt(2 * DB_COST_TOL)) {
      db_judge(m, zc, p, ulo, uhi, consistent, toe, &b.top, NULL);
      b.have = 1;
    } else if (!flag && rs <= DB_WARM_MAX) {
      flag = db_try(m, zc, p, ulo, uhi, consistent, toe, &b, NULL);
    }
#else
    flag = db_try(m, z_start, p, ulo, uhi, consistent, toe, &b, NULL);
#endif
  }
  int reached = b.have && !b.top.violates && b.top.status == SLIPOPT_DB_OK;
#if DB_HAS_GUIDE && !DB_EXACT
  if (!reached && !flag) {
    double z0[DB_NZ];
    flag = DB_GUIDE(guess)(p, ulo, uhi, toe, z0);
    usable = !flag;
    for (int j = 0; usable && j < DB_NZ; ++j) usable = isfinite(z0[j]);
    if (usable) flag = db_try(m, z0, p, ulo, uhi, consistent, toe, &b, NULL);
    reached = b.have && !b.top.violates && b.top.status == SLIPOPT_DB_OK;
  }
#endif
#if DB_EXACT
  if (!reached && !flag) flag = db_exact_stage(m, p, ulo, uhi, consistent, toe, lb, ub, &b);
#else
  if (!reached && !flag) flag = db_grid_stage(m, p, ulo, uhi, consistent, toe, lb, ub, &b);
#endif
  db_solution top = b.top;
#if DB_HAS_NLP
  /* the free mode: the least effort by the generated sqpmethod, from the Gauss-Newton answer
     (as Strategy._solve_free); its own flag is ignored and its answer judged, kept only if it
     reaches the target with an allowed control */
  if (b.have && !flag) {
    double z[DB_NZ];
    db_solution sol;
    int mem = DB_NLP_CHECKOUT();
    m->arg[0] = top.z; m->arg[1] = p; m->arg[2] = ulo; m->arg[3] = uhi; m->arg[4] = toe;
    m->res[0] = z;
    int f2 = mem < 0 ? 1 : DB_NLP(m->arg, m->res, m->iw, m->w, mem);
    if (mem >= 0) DB_NLP_RELEASE(mem);
    if (!f2) {
      db_judge(m, z, p, ulo, uhi, consistent, toe, &sol, NULL);
      if (sol.status == SLIPOPT_DB_OK && !sol.violates) {
        top = sol;
        least_effort = 1;
      }
    }
  }
#endif
  out->iterations = b.iterations;
  out->nz = DB_NZ;
  for (int j = 0; j < SLIPOPT_DB_MAX_Z; ++j) out->z[j] = NAN;
  if (!b.have) {
    if (z_out)
      for (int j = 0; j < DB_NZ; ++j) z_out[j] = NAN;
    for (int j = 0; j < DB_NU; ++j) out->u[j] = NAN;
    for (int j = 0; j < DB_NA; ++j) out->apex[j] = NAN;
    out->residual = NAN;
    out->least_effort = 0;
    return out->status = SLIPOPT_DB_FAILED;
  }
  if (z_out)
    for (int j = 0; j < DB_NZ; ++j) z_out[j] = top.z[j];
  for (int j = 0; j < DB_NZ; ++j) out->z[j] = top.z[j];
  /* the best found breaks a bound the box cannot hold (TPSC's k_d): no control to offer, as
     Python's None */
  for (int j = 0; j < DB_NU; ++j) out->u[j] = top.violates ? NAN : top.u[j];
  for (int j = 0; j < DB_NA; ++j) out->apex[j] = top.violates ? NAN : top.apex[j];
  out->residual = top.residual;
  out->least_effort = least_effort;
  return out->status = top.status;
}

/* info = (residual, status, iterations, least_effort) of one result (SOLVE_INFO) */
static void db_info(const slipopt_db_result* r, double* info) {
  info[DB_SI_residual] = r->residual;
  info[DB_SI_status] = (double)r->status;
  info[DB_SI_iterations] = (double)r->iterations;
  info[DB_SI_least_effort] = (double)r->least_effort;
}

/* flat ground: the toe may land anywhere */
static const double DB_FLAT[2] = {-INFINITY, INFINITY};

static void db_pack(const slipopt_db_setup* s, const double apex[3], const double target[3],
                    double k, double* p) {
  p[DB_P_x] = apex[DB_APEX_x]; p[DB_P_y] = apex[DB_APEX_y]; p[DB_P_vx] = apex[DB_APEX_vx];
  p[DB_P_x_target] = target[DB_APEX_x]; p[DB_P_y_target] = target[DB_APEX_y];
  p[DB_P_vx_target] = target[DB_APEX_vx];
  p[DB_P_k] = k; p[DB_P_y_ground] = 0.0;
  p[DB_P_m] = s->m; p[DB_P_l0] = s->l0; p[DB_P_g] = s->g; p[DB_P_f_wind] = s->f_wind;
  p[DB_P_k_nom] = s->k_nom;
}

void DB_API(default_setup)(slipopt_db_setup* s) {
  static const double ulo[DB_NU] = DB_DEFAULT_ULO, uhi[DB_NU] = DB_DEFAULT_UHI;
  s->m = DB_DEFAULT_M; s->l0 = DB_DEFAULT_L0; s->g = DB_DEFAULT_G;
  s->f_wind = DB_DEFAULT_F_WIND; s->k_nom = DB_DEFAULT_K_NOM;
  for (int j = 0; j < DB_NU; ++j) { s->ulo[j] = ulo[j]; s->uhi[j] = uhi[j]; }
}

CASADI_SYMBOL_EXPORT int DB_API(solve)(const slipopt_db_setup* setup, const double apex[3],
                                       const double target[3], double k,
                                       slipopt_db_result* out) {
  db_work m;
  double p[DB_NP];
  db_pack(setup, apex, target, k, p);
  return db_solve_p(&m, p, setup->ulo, setup->uhi, DB_CONSISTENT && setup->f_wind == 0, DB_FLAT,
                    NULL, NULL, out);
}

CASADI_SYMBOL_EXPORT int DB_API(solve_warm)(const slipopt_db_setup* setup, const double apex[3],
                                            const double target[3], double k,
                                            const slipopt_db_result* previous,
                                            slipopt_db_result* out) {
  db_work m;
  double p[DB_NP];
  db_pack(setup, apex, target, k, p);
  double start[DB_NZ];  /* a copy: previous may be out */
  int warm = previous && previous->status == SLIPOPT_DB_OK && previous->nz == DB_NZ;
  for (int j = 0; warm && j < DB_NZ; ++j) start[j] = previous->z[j];
  return db_solve_p(&m, p, setup->ulo, setup->uhi, DB_CONSISTENT && setup->f_wind == 0, DB_FLAT,
                    warm ? start : NULL, NULL, out);
}

const char* DB_API(status_name)(int status) {
  return status == SLIPOPT_DB_OK ? "ok" : status == SLIPOPT_DB_CLOSEST ? "closest"
         : status == SLIPOPT_DB_INFEASIBLE ? "infeasible" : "failed";
}

/* Deadbeat solves on rows i0 <= i < i1 (slipopt.control.batch): apex, target (3 per row), k (one
   per row), start (DB_NZ per row: a warm start, NaN for none; or NULL), the setup shared;
   u (5 per row), apex_next (3 per row) and info = (residual, status, iterations, least_effort)
   per row. */
CASADI_SYMBOL_EXPORT int DB_API(solve_rows)(const slipopt_db_setup* setup, const double* apex,
                                            const double* target, const double* k,
                                            const double* start, double* u, double* apex_next,
                                            double* info, long long i0, long long i1) {
  db_work* m = malloc(sizeof(db_work));
  if (!m) return 2;
  int consistent = DB_CONSISTENT && setup->f_wind == 0;
  for (long long i = i0; i < i1; ++i) {
    double p[DB_NP];
    slipopt_db_result r;
    db_pack(setup, apex + DB_NA * i, target + DB_NA * i, k[i], p);
    db_solve_p(m, p, setup->ulo, setup->uhi, consistent, DB_FLAT, start ? start + DB_NZ * i : NULL,
               NULL, &r);
    for (int j = 0; j < DB_NU; ++j) u[DB_NU * i + j] = r.u[j];
    for (int j = 0; j < DB_NA; ++j) apex_next[DB_NA * i + j] = r.apex[j];
    db_info(&r, info + DB_NSI * i);
  }
  free(m);
  return 0;
}

/* One deadbeat solve of the parameters p (DB_NP) as given, with the bounds ulo, uhi (DB_NU)
   and the toe kept in [toe[0], toe[1]]: the Python controllers' cold solve of one foothold
   candidate (slipopt.control.solvers.GaussNewtonSolver.cold). Writes the solution z (DB_NZ;
   NaN without one), info as slipopt_db_solve_rows, and the outputs of the generated eval at z
   into ev[0 .. DB_N_EV - 1], for the caller's own judge: of the light eval (stationarity and
   n_held NaN) when the status is ok, which needs no Jacobian. Returns 0, or the flag of the
   generated code. */
CASADI_SYMBOL_EXPORT int DB_API(solve_one)(const double* p, const double* ulo, const double* uhi,
                                           const double* toe, long long consistent, double* z,
                                           double* info, double** ev) {
  db_work* m = malloc(sizeof(db_work));
  if (!m) return 2;
  slipopt_db_result r;
  db_solve_p(m, p, ulo, uhi, (int)consistent, toe, NULL, z, &r);
  db_info(&r, info);
  m->arg[0] = z; m->arg[1] = p; m->arg[2] = ulo; m->arg[3] = uhi;
  for (int j = 0; j < DB_SZ_RES; ++j) m->res[j] = j < DB_N_EV ? ev[j] : NULL;
  int flag = (r.status == SLIPOPT_DB_OK ? DB_EVAL_LIGHT : DB_EVAL)(m->arg, m->res, m->iw, m->w, 0);
  free(m);
  return flag;
}

#if !DB_EXACT
/* The foothold candidates' promise (slipopt.control.starts.Starts.rank): for each of the
   n_cand parameter rows p (DB_NP each, the candidate's ground height in it) with the toe's
   interval toe (2 each), the target residual of the best point of its grid (db_order) if that
   point is valid with the toe inside, else INFINITY, into score. */
CASADI_SYMBOL_EXPORT int DB_API(rank)(const double* p, const double* ulo, const double* uhi,
                                      const double* toe, long long n_cand, double* score) {
  db_work* m = malloc(sizeof(db_work));
  if (!m) return 2;
  double lb[DB_NZ], ub[DB_NZ], pts[DB_GRID * DB_NZ], key[DB_GRID];
  int invalid[DB_GRID], best[DB_GRID], flag = 0;
  for (long long c = 0; c < n_cand && !flag; ++c) {
    const double* pc = p + DB_NP * c;
    flag = db_box(m, pc, ulo, uhi, lb, ub);
    int n = flag ? -1 : db_order(m, pc, ulo, uhi, toe + 2 * c, lb, ub, pts, invalid, key, best);
    if (n < 0) flag = 1;
    score[c] = n > 0 && !invalid[best[0]] ? key[best[0]] : INFINITY;
  }
  free(m);
  return flag;
}

/* --- as a guide: the starts this problem gives a dearer one ------------------------------ */

/* A start for the same mode on a dearer map: Gauss-Newton from the best point of a coarse
   grid (DB_GUESS_ANGLES by DB_GUESS_SECOND) for at most DB_GUESS_ITER iterations (the guide's
   own solution need not be reached: its point is a start). z_out NaN without a valid grid
   point. Returns the flag of the generated code. */
CASADI_SYMBOL_EXPORT int DB_API(guess)(const double* p, const double* ulo, const double* uhi,
                                       const double* toe, double* z_out) {
  db_work m;
  double lb[DB_NZ], ub[DB_NZ], pts[DB_GRID * DB_NZ], key[DB_GRID], cost;
  int invalid[DB_GRID], best[DB_GRID];
  long long it;
  for (int j = 0; j < DB_NZ; ++j) z_out[j] = NAN;
  int flag = db_box(&m, p, ulo, uhi, lb, ub);
  int n = flag ? -1 : db_order_n(&m, p, ulo, uhi, toe, lb, ub, DB_GUESS_ANGLES, DB_GUESS_SECOND,
                                  1, pts, invalid, key, best);
  if (n < 0) return 1;
  if (n == 0 || invalid[best[0]]) return 0;
  for (int j = 0; j < DB_NZ; ++j) z_out[j] = pts[DB_NZ * best[0] + j];
  return db_gn(&m, z_out, p, ulo, uhi, DB_GUESS_ITER, DB_STEP_TOL, DB_COST_TOL, &it, &cost, NULL,
               NULL);
}

#ifdef DB_EV_t_b
/* z_out = (z, its compression time t_b, its decompression time): the map's stance durations,
   the exact problem's start from this map's answer (starts.with_durations) */
static int db_timed(db_work* m, const double* z, const double* p, const double* ulo,
                    const double* uhi, double* z_out) {
  double t_b = NAN, stance_time = NAN;
  for (int j = 0; j < DB_SZ_RES; ++j) m->res[j] = NULL;
  m->arg[0] = z; m->arg[1] = p; m->arg[2] = ulo; m->arg[3] = uhi;
  m->res[DB_EV_t_b] = &t_b; m->res[DB_EV_stance_time] = &stance_time;
  int flag = DB_EVAL_LIGHT(m->arg, m->res, m->iw, m->w, 0);
  for (int j = 0; j < DB_NZ; ++j) z_out[j] = z[j];
  z_out[DB_NZ] = t_b;
  z_out[DB_NZ + 1] = stance_time - t_b;
  return flag;
}

/* This map's whole cold solve (info as slipopt_db_solve_rows) and its answer with its stance
   durations (DB_NZ + 2 values; NaN without one): the exact problem's first start. */
CASADI_SYMBOL_EXPORT int DB_API(timed)(const double* p, const double* ulo, const double* uhi,
                                       const double* toe, long long consistent, double* z_out,
                                       double* info) {
  db_work m;
  double z[DB_NZ];
  slipopt_db_result r;
  db_solve_p(&m, p, ulo, uhi, (int)consistent, toe, NULL, z, &r);
  db_info(&r, info);
  return db_timed(&m, z, p, ulo, uhi, z_out);
}

/* Gauss-Newton from each of the grid's `count` best points, each answer with its stance
   durations (DB_NZ + 2 values a row, into z_out): the exact problem's further starts
   (Strategy._guide_starts). Returns how many rows were written, or -1 on a flag of the
   generated code. */
CASADI_SYMBOL_EXPORT int DB_API(polished)(const double* p, const double* ulo, const double* uhi,
                                          const double* toe, long long count, double* z_out) {
  db_work m;
  double lb[DB_NZ], ub[DB_NZ], pts[DB_GRID * DB_NZ], key[DB_GRID], cost;
  int invalid[DB_GRID], best[DB_GRID];
  long long it;
  if (db_box(&m, p, ulo, uhi, lb, ub)) return -1;
  int n = db_order(&m, p, ulo, uhi, toe, lb, ub, pts, invalid, key, best);
  if (n < 0) return -1;
  if (count < n) n = (int)count;
  for (int t = 0; t < n; ++t) {
    double z[DB_NZ];
    for (int j = 0; j < DB_NZ; ++j) z[j] = pts[DB_NZ * best[t] + j];
    if (db_gn(&m, z, p, ulo, uhi, DB_MAX_ITER, DB_STEP_TOL, DB_COST_TOL, &it, &cost, NULL, NULL) ||
        db_timed(&m, z, p, ulo, uhi, z_out + (DB_NZ + 2) * t))
      return -1;
  }
  return n;
}
#endif
#endif
