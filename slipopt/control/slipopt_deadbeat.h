/* slipopt's deadbeat solver in C: the control that takes the SLIP from one apex to a target apex
   (position, height, speed) on flat ground, for one mode on one stance map.

   It is the solver slipopt's Python controllers run (slipopt.control.gauss_newton) and the one
   `slipopt codegen` writes for robots: projected Gauss-Newton with backtracking from the best
   points of a grid of starting points (first from a cheaper map's solution where the map has
   one, and from the caller's warm start), and a status decided from the solution itself (the
   residual, the bounds held, the gradient), never from an iteration count. It needs libc and
   libm only and is re-entrant (each call works in its own stack memory); on a map it allocates
   nothing (the exact model's check by the exact simulator allocates its work memory).

   Vectors: apex and target (x, y, vx) [m, m, m/s]; the control u in slipopt's CONTROL layout
   (theta_td [rad], r_td [m], r_lo [m], k_c [N/m], k_d [N/m]); the bounds ulo, uhi in the same
   layout. */
#ifndef SLIPOPT_DEADBEAT_H
#define SLIPOPT_DEADBEAT_H

#ifdef __cplusplus
extern "C" {
#endif

/* the statuses of slipopt.control.deadbeat */
#define SLIPOPT_DB_OK 0          /* the target is reached in the model (residual <= TOL) */
#define SLIPOPT_DB_CLOSEST 1     /* on a map that does not keep the mode's energy balance: the
                                    least-squares minimum inside the bounds, short of the
                                    target by the residual */
#define SLIPOPT_DB_INFEASIBLE 2  /* the bounds or the mode keep the target out of reach; the
                                    control is the allowed one closest to the target */
#define SLIPOPT_DB_FAILED 3      /* neither: the solver stopped short, or the map left its domain */

typedef struct {
  double m, l0, g;     /* mass [kg], leg rest length [m], gravity [m/s^2] */
  double f_wind;       /* horizontal wind force [N] */
  double k_nom;        /* the free mode's nominal stiffness [N/m] */
  double ulo[5], uhi[5];  /* the bounds U of every control (CONTROL layout) */
} slipopt_db_setup;

/* the most free variables a problem has (the exact free mode: five controls, two durations) */
#define SLIPOPT_DB_MAX_Z 8

typedef struct {
  double u[5];         /* the control (CONTROL layout) */
  double apex[3];      /* the next apex the map predicts for u (x, y, vx) */
  double residual;     /* weighted distance of apex from the target: positions in l0, speed in
                          sqrt(g l0) */
  int status;          /* SLIPOPT_DB_OK, _CLOSEST, _INFEASIBLE or _FAILED */
  long long iterations;  /* Gauss-Newton iterations, summed over the starting points */
  int least_effort;    /* the free mode: 1 when u is the generated sqpmethod's least effort,
                          0 when it is Gauss-Newton's (sqpmethod did not reach the target) */
  double z[SLIPOPT_DB_MAX_Z];  /* the solver's free variables at u (the mode's free controls;
                          the exact model's stance durations after them): the next solve's warm
                          start (slipopt_db_solve_warm); NaN without a solution */
  int nz;              /* how many of z there are */
} slipopt_db_result;

/* The setup the code was generated with (its params and bounds). */
void slipopt_db_default_setup(slipopt_db_setup* setup);

/* One deadbeat solve from `apex` to `target`; `k` is LLC's fixed stiffness [N/m] (ignored by
   the other modes). Returns the status (also in out->status). */
int slipopt_db_solve(const slipopt_db_setup* setup, const double apex[3], const double target[3],
                     double k, slipopt_db_result* out);

/* The same solve, warm: first from previous->z (the answer of the step before, when it was
   ok), and cold as slipopt_db_solve only if that does not reach the target with an allowed
   control. previous may be NULL (then it is slipopt_db_solve) and may be out itself. Where the
   solution is unique, warm and cold give the same status and control. */
int slipopt_db_solve_warm(const slipopt_db_setup* setup, const double apex[3],
                          const double target[3], double k, const slipopt_db_result* previous,
                          slipopt_db_result* out);

/* The exact simulator's step of the control u (CONTROL layout) from apex over flat ground at
   height 0, with the setup's m, l0, g and f_wind: the next apex into apex_next (NaN if none).
   Returns 0 when the step reached its next apex. Compiled by slipopt codegen beside every
   solver (slipopt_step.c), a plant for testing a control loop; it allocates its work memory. */
int slipopt_db_simulate(const slipopt_db_setup* setup, const double apex[3], const double u[5],
                        double apex_next[3]);

/* The name of the status code: "ok", "closest", "infeasible" or "failed". */
const char* slipopt_db_status_name(int status);

#ifdef __cplusplus
}
#endif
#endif
