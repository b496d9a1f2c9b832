/* The whole exact SLIP step, apex to apex, for rows i0 <= i < i1 of the batch (slipopt.exact.batch).
 *
 * This file is control flow only: every formula is a CasADi-generated function compiled into the
 * same library (touchdown_polar, stance_setup, stance_chunk1, stance_event, polar_to_cartesian,
 * liftoff_to_apex), and every index, event code and status comes from slipopt's layouts, events
 * and statuses through the #defines written above this file at generation time. Each row integrates its own stance with fixed RK8
 * steps until an event surface would be crossed (stance_chunk1), then reaches the event exactly
 * (stance_event); no row computes a step it does not need.
 *
 * Inputs and outputs of the generated functions are placed by name (TD_IN_X, TD_OUT_Q_TD, ...),
 * never by position. Arrays are C-contiguous (n, k): row i of apex at apex + i * APEX_SIZE, and so on. Outputs the
 * caller initialised to NaN stay NaN for events not reached.
 */

#include <stdlib.h>
#include <math.h>

typedef int (*slipopt_fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef int (*slipopt_work_fn)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);

typedef struct {
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real* w;
  casadi_int n_arg, n_res;
} slipopt_mem;

/* No input or output left over from the last call: an output not asked for is not written. */
static void slipopt_clear(slipopt_mem* M) {
  for (casadi_int j = 0; j < M->n_arg; ++j) M->arg[j] = 0;
  for (casadi_int j = 0; j < M->n_res; ++j) M->res[j] = 0;
}

static int slipopt_mem_init(slipopt_mem* M) {
  slipopt_work_fn works[] = {touchdown_polar_work, stance_setup_work, stance_chunk1_work,
                             stance_event_work, polar_to_cartesian_work, liftoff_to_apex_work};
  casadi_int n_arg = 16, n_res = 16, n_iw = 1, n_w = 1;
  for (int j = 0; j < 6; ++j) {
    casadi_int a, r, iw, w;
    works[j](&a, &r, &iw, &w);
    if (a > n_arg) n_arg = a;
    if (r > n_res) n_res = r;
    if (iw > n_iw) n_iw = iw;
    if (w > n_w) n_w = w;
  }
  M->n_arg = n_arg; M->n_res = n_res;
  M->arg = malloc(sizeof(casadi_real*) * n_arg);
  M->res = malloc(sizeof(casadi_real*) * n_res);
  M->iw = malloc(sizeof(casadi_int) * n_iw);
  M->w = malloc(sizeof(casadi_real) * n_w);
  return !(M->arg && M->res && M->iw && M->w);
}

static void slipopt_mem_free(slipopt_mem* M) {
  free(M->arg); free(M->res); free(M->iw); free(M->w);
}

/* The event state row (t, body, polar state) of polar state q at time t about the toe. */
static int slipopt_event_row(slipopt_mem* M, double t, const double* q, double x_toe, double yg,
                             double* row) {
  slipopt_clear(M);
  M->arg[P2C_IN_Q] = q; M->arg[P2C_IN_X_TOE] = &x_toe; M->arg[P2C_IN_Y_GROUND] = &yg;
  M->res[P2C_OUT_X] = row + EVENT_X; M->res[P2C_OUT_Y] = row + EVENT_Y;
  M->res[P2C_OUT_VX] = row + EVENT_VX; M->res[P2C_OUT_VY] = row + EVENT_VY;
  if (polar_to_cartesian(M->arg, M->res, M->iw, M->w, 0)) return 1;
  row[EVENT_T] = t;
  for (int j = 0; j < POLAR_SIZE; ++j) row[EVENT_THETA + j] = q[j];
  return 0;
}

/* One stance subphase from q0 at t0 with stiffness k: returns the event code that ends it
   (CODE_NONE when none did within the time limit) and its state q and time t. */
static int slipopt_subphase(slipopt_mem* M, const double* q0, double t0, double k, double r_lo,
                            double phase, const double* par, double* q, double* t, int* flag) {
  double h, t_end, s[STANCE_STATE_SIZE], sn[STANCE_STATE_SIZE], p[STANCE_PARAM_SIZE];
  slipopt_clear(M);
  M->arg[SETUP_IN_Q0] = q0; M->arg[SETUP_IN_K] = &k; M->arg[SETUP_IN_T0] = &t0;
  M->arg[SETUP_IN_M] = par + PARAMS_M; M->arg[SETUP_IN_L0] = par + PARAMS_L0;
  M->arg[SETUP_IN_G] = par + PARAMS_G;
  M->res[SETUP_OUT_H] = &h; M->res[SETUP_OUT_T_END] = &t_end;
  if (stance_setup(M->arg, M->res, M->iw, M->w, 0)) { *flag = 1; return CODE_NONE; }
  for (int j = 0; j < STANCE_STATE_SIZE; ++j) s[j] = 0;
  for (int j = 0; j < POLAR_SIZE; ++j) s[STANCE_STATE_THETA + j] = q0[j];
  s[STANCE_STATE_T] = t0;
  p[STANCE_PARAM_K] = k; p[STANCE_PARAM_H] = h; p[STANCE_PARAM_R_LO] = r_lo;
  p[STANCE_PARAM_PHASE] = phase; p[STANCE_PARAM_M] = par[PARAMS_M];
  p[STANCE_PARAM_L0] = par[PARAMS_L0]; p[STANCE_PARAM_G] = par[PARAMS_G];
  p[STANCE_PARAM_F_WIND] = par[PARAMS_F_WIND];
  for (long long steps = 0;; ++steps) {
    /* the time limit is looked at every TIME_CHECK steps; MAX_STEPS bounds the loop whatever
       the step size (a step too small to advance the time would otherwise never end) */
    if (steps % TIME_CHECK == 0 && steps > 0 && !(s[STANCE_STATE_T] < t_end)) return CODE_NONE;
    if (steps >= MAX_STEPS) return CODE_NONE;
    M->arg[CHUNK_IN_S] = s; M->arg[CHUNK_IN_P] = p; M->res[CHUNK_OUT_S_NEXT] = sn;
    if (stance_chunk1(M->arg, M->res, M->iw, M->w, 0)) { *flag = 1; return CODE_NONE; }
    for (int j = 0; j < STANCE_STATE_SIZE; ++j) s[j] = sn[j];
    if (s[STANCE_STATE_DONE] > 0.5) break;
  }
  slipopt_clear(M);
  M->arg[EVENT_FN_IN_S] = s; M->arg[EVENT_FN_IN_P] = p;
  M->res[EVENT_FN_OUT_Q] = q; M->res[EVENT_FN_OUT_T] = t;
  if (stance_event(M->arg, M->res, M->iw, M->w, 0)) { *flag = 1; return CODE_NONE; }
  return (int) s[STANCE_STATE_CODE];
}

/* slipopt_failure(code): the status of a subphase that ended in another event than its own
   (generated from slipopt.dynamics.events.STATUS_OF_EVENT, above this file) */

CASADI_SYMBOL_EXPORT int slipopt_step_rows(
    const double* apex, const double* control, const double* y_ground, const double* par,
    double* td_rows, double* b_rows, double* lo_rows, double* apex_next, double* x_toe_out,
    double* stance_time, double* t_apex, double* status_out, long long i0, long long i1) {
  slipopt_mem M;
  int flag = slipopt_mem_init(&M);
  for (long long i = i0; i < i1 && !flag; ++i) {
    const double* a = apex + i * APEX_SIZE;
    const double* u = control + i * CONTROL_SIZE;
    double yg = y_ground[i];
    double x_toe, t_fall, valid, q_td[POLAR_SIZE];
    double q_b[POLAR_SIZE], t_b, q_lo[POLAR_SIZE], t_lo;
    int status = STATUS_OK;

    /* descent (eq. 2.5) and the polar touchdown state */
    slipopt_clear(&M);
    M.arg[TD_IN_X] = a + APEX_X; M.arg[TD_IN_Y] = a + APEX_Y; M.arg[TD_IN_VX] = a + APEX_VX;
    M.arg[TD_IN_THETA_TD] = u + CONTROL_THETA_TD; M.arg[TD_IN_R_TD] = u + CONTROL_R_TD;
    M.arg[TD_IN_Y_GROUND] = &yg; M.arg[TD_IN_M] = par + PARAMS_M;
    M.arg[TD_IN_G] = par + PARAMS_G; M.arg[TD_IN_F_WIND] = par + PARAMS_F_WIND;
    M.res[TD_OUT_X_TOE] = &x_toe; M.res[TD_OUT_T_FALL] = &t_fall; M.res[TD_OUT_VALID] = &valid;
    M.res[TD_OUT_Q_TD] = q_td;
    if (touchdown_polar(M.arg, M.res, M.iw, M.w, 0)) { flag = 1; break; }
    if (!(valid > 0.5)) { status = BAD_APEX; goto done; }  /* the leg cannot reach the ground */
    x_toe_out[i] = x_toe;
    if ((flag = slipopt_event_row(&M, t_fall, q_td, x_toe, yg, td_rows + i * EVENT_SIZE))) break;
    if (q_td[POLAR_R_DOT] >= 0) { status = STATUS_NO_LIFTOFF; goto done; }

    /* compression with k_c to the bottom (eq. 2.3) */
    int code = slipopt_subphase(&M, q_td, t_fall, u[CONTROL_K_C], u[CONTROL_R_LO], 0, par,
                                q_b, &t_b, &flag);
    if (flag) break;
    if (code != CODE_BOTTOM) { status = slipopt_failure(code); goto done; }
    q_b[POLAR_R_DOT] = 0.0;
    if ((flag = slipopt_event_row(&M, t_b, q_b, x_toe, yg, b_rows + i * EVENT_SIZE))) break;
    if (q_b[POLAR_R] >= u[CONTROL_R_LO]) { status = STATUS_NO_LIFTOFF; goto done; }

    /* decompression with k_d to liftoff (eq. 2.4) */
    code = slipopt_subphase(&M, q_b, t_b, u[CONTROL_K_D], u[CONTROL_R_LO], 1, par, q_lo, &t_lo,
                            &flag);
    if (flag) break;
    if (code != CODE_LIFTOFF) { status = slipopt_failure(code); goto done; }
    q_lo[POLAR_R] = u[CONTROL_R_LO];
    double* lo = lo_rows + i * EVENT_SIZE;
    if ((flag = slipopt_event_row(&M, t_lo, q_lo, x_toe, yg, lo))) break;
    stance_time[i] = t_lo - t_fall;

    /* ascent (eq. 2.8, corrected) */
    {
      double ax, ay, avx, t_rise, ok;
      slipopt_clear(&M);
      M.arg[ASC_IN_X] = lo + EVENT_X; M.arg[ASC_IN_Y] = lo + EVENT_Y;
      M.arg[ASC_IN_VX] = lo + EVENT_VX; M.arg[ASC_IN_VY] = lo + EVENT_VY;
      M.arg[ASC_IN_M] = par + PARAMS_M; M.arg[ASC_IN_G] = par + PARAMS_G;
      M.arg[ASC_IN_F_WIND] = par + PARAMS_F_WIND;
      M.res[ASC_OUT_X_APEX] = &ax; M.res[ASC_OUT_Y_APEX] = &ay; M.res[ASC_OUT_VX_APEX] = &avx;
      M.res[ASC_OUT_T_RISE] = &t_rise; M.res[ASC_OUT_VALID] = &ok;
      if (liftoff_to_apex(M.arg, M.res, M.iw, M.w, 0)) { flag = 1; break; }
      if (!(ok > 0.5)) { status = STATUS_LOW_APEX; goto done; }
      double* an = apex_next + i * APEX_SIZE;
      an[APEX_X] = ax; an[APEX_Y] = ay; an[APEX_VX] = avx;
      t_apex[i] = lo[EVENT_T] + t_rise;
    }
  done:
    status_out[i] = status;
  }
  slipopt_mem_free(&M);
  return flag;
}
