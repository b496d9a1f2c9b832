/* slipopt's deadbeat solver in C (slipopt_deadbeat.h): the driver of the generated Functions of
   one deadbeat problem. slipopt_db_config.h, written by slipopt for one mode and one map, names
   those Functions, their sizes and output positions, the layouts' positions and the constants
   (slipopt.control.c_solver); everything else is here, once, for the Python controllers, the
   batch solver and the standalone program alike.

   Projected Gauss-Newton (slipopt.control.gauss_newton): at z, clipped into its box, the
   residual r and its Jacobian J, the step dz of the generated update, and the longest of the
   steps 1, 1/2, ..., 1/256 that lowers |r|^2 / 2 after clipping (the same choice as the SX
   iteration the virtual machine runs). A row stops when no control moved by more than STEP_TOL
   of its range, or the cost is below COST_TOL. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "slipopt_db_config.h"
#include "slipopt_deadbeat.h"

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

/* Gauss-Newton from z (overwritten with the solution); returns the flag of the generated code
   (0 on success). The full step is tried with the Jacobian: taken (the usual case near a
   solution), its residual and Jacobian start the next iteration. */
static int db_gn(db_work* m, double* z, const double* p, const double* ulo, const double* uhi,
                 long long max_iter, double step_tol, double cost_tol, long long* iters,
                 double* cost) {
  double lb[DB_NZ], ub[DB_NZ], span[DB_NZ], r[DB_NR], J[DB_NR * DB_NZ], dz[DB_NZ], zt[DB_NZ],
      rt[DB_NR], Jt[DB_NR * DB_NZ], held[DB_NZ], pgrad = 0;
  int flag = db_box(m, p, ulo, uhi, lb, ub);
  if (flag) return flag;
  for (int j = 0; j < DB_NZ; ++j) span[j] = fmax(ub[j] - lb[j], 1e-300);
  db_clip(z, lb, ub);
  *iters = 0;
  *cost = NAN;
  m->arg[0] = z; m->arg[1] = p;
  m->res[0] = r; m->res[1] = J;
  if ((flag = DB_RJ(m->arg, m->res, m->iw, m->w, 0))) return flag;
  while (*iters < max_iter) {
    double c0 = db_half_sumsqr(r), c_new = c0;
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
    for (int t = 0; worth && t < DB_N_ALPHAS && !taken; ++t, a *= 0.5) {
      for (int j = 0; j < DB_NZ; ++j) zt[j] = z[j] + a * dz[j];
      db_clip(zt, lb, ub);
      m->arg[0] = zt; m->arg[1] = p;
      m->res[0] = rt; m->res[1] = t == 0 ? Jt : NULL;
      if ((flag = (t == 0 ? DB_RJ : DB_R)(m->arg, m->res, m->iw, m->w, 0))) return flag;
      double ct = db_half_sumsqr(rt);
      if (ct < c0) {  /* false for NaN: a step out of the map's domain is never taken */
        for (int j = 0; j < DB_NZ; ++j) {
          double d = fabs(zt[j] - z[j]) / span[j];
          if (d > step) step = d;
          z[j] = zt[j];
        }
        for (int i = 0; i < DB_NR; ++i) r[i] = rt[i];
        have_j = t == 0;
        if (have_j)
          for (int i = 0; i < DB_NR * DB_NZ; ++i) J[i] = Jt[i];
        c_new = ct;
        taken = 1;
      }
    }
    ++*iters;
    *cost = c_new;
    if (step <= step_tol || c_new <= cost_tol) break;
    if (taken && !have_j) {  /* a shortened step: its Jacobian is still to come */
      m->arg[0] = z; m->arg[1] = p;
      m->res[0] = r; m->res[1] = J;
      if ((flag = DB_RJ(m->arg, m->res, m->iw, m->w, 0))) return flag;
    }
  }
  return 0;
}

/* Gauss-Newton on rows i0 <= i < i1 (the Python controllers' solver): z0, p, ulo, uhi row by
   row; z_out and info = (iterations, cost) row by row. */
CASADI_SYMBOL_EXPORT int slipopt_db_gn_rows(const double* z0, const double* p, const double* ulo,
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
                 cost_tol, &it, &cost);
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

/* The status of the solution z: slipopt.control.deadbeat.Deadbeat._judge on flat ground. */
static int db_judge(db_work* m, const double* z, const double* p, const double* ulo,
                    const double* uhi, int consistent, const double toe[2], db_solution* s) {
  double valid = 0, rnorm = NAN, stationarity = NAN, n_held = 0, n_at_bound = 0, x_toe = NAN;
  double g[DB_NG], g_lo[DB_NG], g_hi[DB_NG];
  for (int j = 0; j < DB_SZ_RES; ++j) m->res[j] = NULL;
  m->arg[0] = z; m->arg[1] = p; m->arg[2] = ulo; m->arg[3] = uhi;
  m->res[DB_EV_u] = s->u;
  m->res[DB_EV_apex_next] = s->apex;
  m->res[DB_EV_valid] = &valid;
  m->res[DB_EV_g] = g;
  m->res[DB_EV_g_lo] = g_lo;
  m->res[DB_EV_g_hi] = g_hi;
  m->res[DB_EV_rnorm] = &rnorm;
  m->res[DB_EV_target_rnorm] = &s->residual;
  m->res[DB_EV_stationarity] = &stationarity;
  m->res[DB_EV_n_held] = &n_held;
  m->res[DB_EV_n_at_bound] = &n_at_bound;
  m->res[DB_EV_x_toe] = &x_toe;
  int flag = DB_EVAL(m->arg, m->res, m->iw, m->w, 0);
  for (int j = 0; j < DB_NZ; ++j) s->z[j] = z[j];
  int finite = isfinite(rnorm) && isfinite(s->residual);
  for (int j = 0; j < DB_NU; ++j) finite = finite && isfinite(s->u[j]);
  for (int j = 0; j < DB_NA; ++j) finite = finite && isfinite(s->apex[j]);
  int g_ok = 1, g_active = 0, g_finite = !flag;
  for (int j = 0; j < DB_NG && !flag; ++j) {
    g_ok = g_ok && g[j] >= g_lo[j] - 1e-9 * fabs(g_lo[j]) - 1e-12 &&
           g[j] <= g_hi[j] + 1e-9 * fabs(g_hi[j]) + 1e-12;
    g_active = g_active || db_tight(g[j], g_lo[j]) || db_tight(g[j], g_hi[j]);
    g_finite = g_finite && isfinite(g[j]);
  }
  /* a violated constraint marks the control as not allowed, whatever the status (as
     judge.judge); the toe's segment [toe[0], toe[1]] is one on a terrain */
  s->violates = g_finite && !g_ok;
  s->mirror = 0;
  if (flag || !finite || valid < 0.5 || !g_ok) return s->status = SLIPOPT_DB_FAILED;
  if (!(x_toe >= toe[0] - 1e-12 && x_toe <= toe[1] + 1e-12)) {
    s->violates = 1;
    return s->status = SLIPOPT_DB_FAILED;
  }
  g_active = g_active || db_tight(x_toe, toe[0]) || db_tight(x_toe, toe[1]);
  /* the mirror root: a predicted apex moving against the target's speed is never reached */
  double vt = p[DB_P_vx_target];
  int mirror = vt != 0 && s->apex[DB_APEX_vx] * vt <= 0;
  if (rnorm <= DB_TOL && !mirror) return s->status = SLIPOPT_DB_OK;
  if (mirror) {  /* a root, not a certificate: failed (judge.judge) */
    s->mirror = 1;
    return s->status = SLIPOPT_DB_FAILED;
  }
  /* the exact model's bottom and liftoff rows: a point that misses them is no stance */
  if (sqrt(fmax(rnorm * rnorm - s->residual * s->residual, 0.0)) > DB_TOL)
    return s->status = SLIPOPT_DB_FAILED;
  /* a constraint on its bound (TPSC's k_d, the toe's segment): only an NLP's multipliers
     could certify the answer, and this solver has none */
  if (g_active || !(stationarity <= DB_STATIONARY)) return s->status = SLIPOPT_DB_FAILED;
  if (consistent || DB_FREE_MODE || n_held > 0) return s->status = SLIPOPT_DB_INFEASIBLE;
  return s->status = SLIPOPT_DB_CLOSEST;
}

#if DB_FREE_MODE || DB_SECOND_IS_STIFFNESS
/* point b of numpy.geomspace(lo, hi, DB_GRID_SECOND) */
static double db_geomspace(double lo, double hi, int b) {
  if (b == 0) return lo;
  if (b == DB_GRID_SECOND - 1) return hi;
  double a = log10(lo);
  return pow(10.0, b * ((log10(hi) - a) / (DB_GRID_SECOND - 1)) + a);
}
#endif

/* slipopt.control.deadbeat.Deadbeat._grid: DB_GRID_ANGLES touchdown angles inside the box by
   DB_GRID_SECOND values of the second control (stiffness geometrically); the free mode: legs at
   rest length, DB_GRID_SECOND stiffnesses. */
static int db_grid(const double* lb, const double* ub, const double* p, double* pts) {
  int n = 0;
  /* the same numbers as numpy's linspace and geomspace in Deadbeat._grid */
  double th_step = (ub[0] - lb[0]) / (DB_GRID_ANGLES + 1);
  for (int a = 1; a <= DB_GRID_ANGLES; ++a) {
    double th = a * th_step + lb[0];
    for (int b = 0; b < DB_GRID_SECOND; ++b) {
      double* z = pts + DB_NZ * n++;
#if DB_FREE_MODE
      double k_lo = fmax(lb[DB_U_k_c], lb[DB_U_k_d]), k_hi = fmin(ub[DB_U_k_c], ub[DB_U_k_d]);
      double legs = fmin(fmax(p[DB_P_l0], fmax(lb[DB_U_r_td], lb[DB_U_r_lo])),
                         fmin(ub[DB_U_r_td], ub[DB_U_r_lo]));
      double k = db_geomspace(k_lo, k_hi, b);
      z[DB_U_theta_td] = th; z[DB_U_r_td] = legs; z[DB_U_r_lo] = legs;
      z[DB_U_k_c] = k; z[DB_U_k_d] = k;
#else
      (void)p;
      z[0] = th;
#if DB_SECOND_IS_STIFFNESS
      z[1] = db_geomspace(fmax(lb[1], 1e-9), ub[1], b);
#else
      z[1] = (b + 1) * ((ub[1] - lb[1]) / (DB_GRID_SECOND + 1)) + lb[1];
#endif
#endif
    }
  }
  return n;
}

/* The grid of the box [lb, ub] (pts) and its points best first (best): valid ones with the toe
   inside its segment first, then by the residual of their targets (candidates.start_order;
   invalid and key per point). Returns the number of points, or -1 on a flag of the generated
   code. */
static int db_order(db_work* m, const double* p, const double* ulo, const double* uhi,
                    const double toe[2], const double* lb, const double* ub, double* pts,
                    int* invalid, double* key, int* best) {
  int n = db_grid(lb, ub, p, pts);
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
  for (int t = 0; t < n; ++t) {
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

/* a key better solutions sort first by (Deadbeat._Solution.key): allowed, status, residual */
static int db_better(const db_solution* a, const db_solution* b) {
  if (a->violates != b->violates) return a->violates < b->violates;
  if (a->status != b->status) return a->status < b->status;
  return a->residual < b->residual;  /* NaN never wins */
}

static int db_solve_p(db_work* m, const double* p, const double* ulo, const double* uhi,
                      int consistent, const double toe[2], double* z_out, slipopt_db_result* out) {
  double lb[DB_NZ], ub[DB_NZ], pts[DB_GRID * DB_NZ], key[DB_GRID];
  int invalid[DB_GRID], best[DB_GRID];
  int flag = db_box(m, p, ulo, uhi, lb, ub);
  /* crossed bounds: no control of U keeps the mode's energy relation (Deadbeat._empty_box);
     infeasible with no control, as Python's None */
  for (int j = 0; j < DB_NZ && !flag; ++j) {
    if (!(lb[j] <= ub[j] + 1e-12 * fmax(1.0, fabs(ub[j])))) {
      for (int i = 0; i < DB_NU; ++i) out->u[i] = NAN;
      for (int i = 0; i < DB_NA; ++i) out->apex[i] = NAN;
      out->residual = NAN;
      out->iterations = 0;
      out->least_effort = 0;
      return out->status = SLIPOPT_DB_INFEASIBLE;
    }
  }
  int n = flag ? 0 : db_order(m, p, ulo, uhi, toe, lb, ub, pts, invalid, key, best);
  if (n < 0) { n = 0; flag = 1; }
  int n_best = n;
  /* Gauss-Newton from each start in turn: the first that reaches the target, else the best (the
     first DB_N_STARTS are tried; the rest only while no start has reached anything but
     failed, as GaussNewtonSolver.solve) */
  db_solution sol, top;
  memset(&top, 0, sizeof top);
  int have = 0, least_effort = 0;
  out->iterations = 0;
  for (int t = 0; t < n_best && !flag; ++t) {
    if (t >= DB_N_STARTS && !(top.status == SLIPOPT_DB_FAILED || top.mirror)) break;
    double z[DB_NZ], cost;
    long long it = 0;
    for (int j = 0; j < DB_NZ; ++j) z[j] = pts[DB_NZ * best[t] + j];
    flag = db_gn(m, z, p, ulo, uhi, DB_MAX_ITER, DB_STEP_TOL, DB_COST_TOL, &it, &cost);
    out->iterations += it;
    if (flag) break;
    db_judge(m, z, p, ulo, uhi, consistent, toe, &sol);
    if (!have || db_better(&sol, &top)) top = sol;
    have = 1;
    if ((top.status == SLIPOPT_DB_OK || top.status == SLIPOPT_DB_CLOSEST) && !top.violates) break;
  }
  /* a minimum on a bound of the box can be a local one: a second opinion from the answer with
     every control on a bound moved a tenth of its span inside (Deadbeat._inward) */
  if (have && !flag && !DB_FREE_MODE &&
      (top.status == SLIPOPT_DB_INFEASIBLE || top.status == SLIPOPT_DB_FAILED)) {
    double z[DB_NZ], cost;
    long long it = 0;
    int moved = 0;
    for (int j = 0; j < DB_NZ; ++j) {
      double span = ub[j] - lb[j];
      z[j] = top.z[j];
      if (top.z[j] <= lb[j] + 1e-9 * span) { z[j] = lb[j] + 0.1 * span; moved = 1; }
      else if (top.z[j] >= ub[j] - 1e-9 * span) { z[j] = ub[j] - 0.1 * span; moved = 1; }
    }
    if (moved) {
      flag = db_gn(m, z, p, ulo, uhi, DB_MAX_ITER, DB_STEP_TOL, DB_COST_TOL, &it, &cost);
      out->iterations += it;
      if (!flag) {
        db_judge(m, z, p, ulo, uhi, consistent, toe, &sol);
        if (db_better(&sol, &top)) top = sol;
      }
    }
  }
#if DB_HAS_NLP
  /* the free mode: the least effort by the generated sqpmethod, from the Gauss-Newton answer
     (as Deadbeat._solve_free); its own flag is ignored and its answer judged, kept only if it
     reaches the target with an allowed control */
  if (have && !flag) {
    double z[DB_NZ];
    int mem = DB_NLP_CHECKOUT();
    m->arg[0] = top.z; m->arg[1] = p; m->arg[2] = ulo; m->arg[3] = uhi; m->arg[4] = toe;
    m->res[0] = z;
    int f2 = mem < 0 ? 1 : DB_NLP(m->arg, m->res, m->iw, m->w, mem);
    if (mem >= 0) DB_NLP_RELEASE(mem);
    if (!f2) {
      db_judge(m, z, p, ulo, uhi, consistent, toe, &sol);
      if (sol.status == SLIPOPT_DB_OK && !sol.violates) {
        top = sol;
        least_effort = 1;
      }
    }
  }
#endif
  if (!have) {
    if (z_out)
      for (int j = 0; j < DB_NZ; ++j) z_out[j] = NAN;
    for (int j = 0; j < DB_NU; ++j) out->u[j] = NAN;
    for (int j = 0; j < DB_NA; ++j) out->apex[j] = NAN;
    out->residual = NAN;
    out->least_effort = 0;
    return out->status = SLIPOPT_DB_FAILED;
  }
  /* the best found breaks a bound the box cannot hold (TPSC's k_d): no control to offer, as
     Python's None */
  if (z_out)
    for (int j = 0; j < DB_NZ; ++j) z_out[j] = top.z[j];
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

void slipopt_db_default_setup(slipopt_db_setup* s) {
  static const double ulo[DB_NU] = DB_DEFAULT_ULO, uhi[DB_NU] = DB_DEFAULT_UHI;
  s->m = DB_DEFAULT_M; s->l0 = DB_DEFAULT_L0; s->g = DB_DEFAULT_G;
  s->f_wind = DB_DEFAULT_F_WIND; s->k_nom = DB_DEFAULT_K_NOM;
  for (int j = 0; j < DB_NU; ++j) { s->ulo[j] = ulo[j]; s->uhi[j] = uhi[j]; }
}

CASADI_SYMBOL_EXPORT int slipopt_db_solve(const slipopt_db_setup* setup, const double apex[3],
                                          const double target[3], double k,
                                          slipopt_db_result* out) {
  db_work m;
  double p[DB_NP];
  db_pack(setup, apex, target, k, p);
  return db_solve_p(&m, p, setup->ulo, setup->uhi, DB_CONSISTENT && setup->f_wind == 0, DB_FLAT,
                    NULL, out);
}

const char* slipopt_db_status_name(int status) {
  return status == SLIPOPT_DB_OK ? "ok" : status == SLIPOPT_DB_CLOSEST ? "closest"
         : status == SLIPOPT_DB_INFEASIBLE ? "infeasible" : "failed";
}

/* Deadbeat solves on rows i0 <= i < i1 (slipopt.control.batch): apex, target (3 per row), k (one
   per row), the setup shared; u (5 per row), apex_next (3 per row) and info = (residual, status,
   iterations) per row. */
CASADI_SYMBOL_EXPORT int slipopt_db_solve_rows(const slipopt_db_setup* setup, const double* apex,
                                               const double* target, const double* k, double* u,
                                               double* apex_next, double* info, long long i0,
                                               long long i1) {
  db_work* m = malloc(sizeof(db_work));
  if (!m) return 2;
  int consistent = DB_CONSISTENT && setup->f_wind == 0;
  for (long long i = i0; i < i1; ++i) {
    double p[DB_NP];
    slipopt_db_result r;
    db_pack(setup, apex + DB_NA * i, target + DB_NA * i, k[i], p);
    db_solve_p(m, p, setup->ulo, setup->uhi, consistent, DB_FLAT, NULL, &r);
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
   into ev[0 .. DB_N_EV - 1], for the caller's own judge. Returns 0, or the flag of the
   generated code. */
CASADI_SYMBOL_EXPORT int slipopt_db_solve_one(const double* p, const double* ulo,
                                              const double* uhi, const double* toe,
                                              long long consistent, double* z, double* info,
                                              double** ev) {
  db_work* m = malloc(sizeof(db_work));
  if (!m) return 2;
  slipopt_db_result r;
  db_solve_p(m, p, ulo, uhi, (int)consistent, toe, z, &r);
  db_info(&r, info);
  m->arg[0] = z; m->arg[1] = p; m->arg[2] = ulo; m->arg[3] = uhi;
  for (int j = 0; j < DB_SZ_RES; ++j) m->res[j] = j < DB_N_EV ? ev[j] : NULL;
  int flag = DB_EVAL(m->arg, m->res, m->iw, m->w, 0);
  free(m);
  return flag;
}

/* The foothold candidates' promise (slipopt.control.deadbeat.Deadbeat._rank): for each of the
   n_cand parameter rows p (DB_NP each, the candidate's ground height in it) with the toe's
   interval toe (2 each), the target residual of the best point of its grid (db_order) if that
   point is valid with the toe inside, else INFINITY, into score. */
CASADI_SYMBOL_EXPORT int slipopt_db_rank(const double* p, const double* ulo, const double* uhi,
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
