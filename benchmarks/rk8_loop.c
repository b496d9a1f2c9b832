/* A hand-written reference for benchmarks/bench_exact.py: the exact SLIP step, apex to apex, as a
 * plain compiled fixed-step RK8 loop, written directly in C (no CasADi). It does what
 * slipopt.step_batch does: the same Dormand-Prince 8 tableau (rk8_stages.h, written by the
 * benchmark from slipopt/exact/tableau.py), the same step size 0.1 / omega_ref, the same event
 * surfaces and the same exact event location (one RK8 step in the event function, Henon's trick),
 * so its apexes agree with step_batch's to rounding. It exists to measure how close the generated
 * kernels come to hand-written code; it is not part of slipopt.
 *
 * Rows: apex (x, y, vx), control (theta_td, r_td, r_lo, k_c, k_d); out: apex (x, y, vx), status
 * (0 ok, 1 failed).
 */
#include <math.h>

typedef struct { double k, m, l0, g, aw; } par_t;

static void rhs(const double* q, const par_t* P, double* dq) {
  double s = sin(q[0]), c = cos(q[0]);
  dq[0] = q[1];
  dq[1] = (P->g * s - P->aw * c - 2 * q[3] * q[1]) / q[2];
  dq[2] = q[3];
  dq[3] = q[2] * q[1] * q[1] + P->k * (P->l0 - q[2]) / P->m - P->g * c - P->aw * s;
}

/* step(z, h, P, cev, out): one RK8 step of the 5-vector z = (q, t) under dz = f(z) scaled by
   1 / rate (the event mode when cev is given: rate = cev . f, the event function's derivative),
   with the stages unrolled from the tableau's nonzero coefficients (rk8_stages.h, written by
   the benchmark) */
#define STAGE(K)                                                              \
  {                                                                           \
    double f_[4];                                                             \
    rhs(y, P, f_);                                                            \
    double rate = 1.0;                                                        \
    if (cev) {                                                                \
      rate = cev[0] * f_[0] + cev[1] * f_[1] + cev[2] * f_[2] + cev[3] * f_[3]; \
      if (fabs(rate) < 1e-300) rate = 1e-300;                                 \
    }                                                                         \
    for (int j = 0; j < 4; ++j) K[j] = f_[j] / rate;                          \
    K[4] = 1.0 / rate;                                                        \
  }
#include "rk8_stages.h"

/* surfaces g = c . q + d, crossed when g >= 0 */
static int subphase(double* z, int phase, double r_lo, const par_t* P) {
  double c[6][4] = {{0, 0, 0, 1}, {0, 0, 1, 0}, {0, 0, 0, -1}, {1, 0, 0, 0}, {-1, 0, 0, 0}, {0, 0, -1, 0}};
  double d[6] = {0, -r_lo, 0, -M_PI / 2, -M_PI / 2, 0.01 * P->l0};
  int active[6] = {!phase, phase, phase, 1, 1, 1};
  double h = 0.1 / sqrt(P->k / P->m + 4 * z[1] * z[1] + P->g / P->l0);
  double t_end = z[4] + 20.0 * 2 * M_PI / sqrt(P->k / P->m);
  for (long long n = 0;; ++n) {
    if (n % 8 == 0 && n > 0 && !(z[4] < t_end)) return 0;
    double zn[5];
    step(z, h, P, 0, zn);
    int code = 0;
    double best = 2.0;
    for (int e = 0; e < 6; ++e) {
      if (!active[e]) continue;
      double g0 = 0, g1 = 0;
      for (int j = 0; j < 4; ++j) { g0 += c[e][j] * z[j]; g1 += c[e][j] * zn[j]; }
      g0 += d[e]; g1 += d[e];
      if (g1 >= 0) {
        double frac = g0 / fmin(g0 - g1, -1e-300);
        if (frac < best) { best = frac; code = e + 1; }
      }
    }
    if (code) {
      double g0 = d[code - 1];
      for (int j = 0; j < 4; ++j) g0 += c[code - 1][j] * z[j];
      double zn2[5];
      step(z, -g0, P, c[code - 1], zn2);
      for (int j = 0; j < 5; ++j) z[j] = zn2[j];
      return code;
    }
    for (int j = 0; j < 5; ++j) z[j] = zn[j];  /* the time advances with dt/dt = 1 */
  }
}

void rk8_steps(const double* apex, const double* control, double m, double l0, double g,
               double* out, double* status, long long n) {
  for (long long i = 0; i < n; ++i) {
    const double* a = apex + 3 * i;
    const double* u = control + 5 * i;
    double th = u[0], r_td = u[1], r_lo = u[2];
    double drop = a[1] - r_td * cos(th);
    double t = sqrt(2 * fmax(drop, 0) / g);
    double x_td = a[0] + a[2] * t, y_td = a[1] - g * t * t / 2, vx = a[2], vy = -g * t;
    double x_toe = x_td + r_td * sin(th);
    double dx = x_td - x_toe, dy = y_td;
    double r = sqrt(dx * dx + dy * dy);
    double z[5] = {th, (dx * vy - dy * vx) / (r * r), r_td, (dx * vx + dy * vy) / r, t};
    status[i] = 1;
    if (z[3] >= 0) continue;
    par_t P = {u[3], m, l0, g, 0};
    if (subphase(z, 0, r_lo, &P) != 1) continue;
    z[3] = 0;
    if (z[2] >= r_lo) continue;
    P.k = u[4];
    if (subphase(z, 1, r_lo, &P) != 2) continue;
    z[2] = r_lo;
    double s = sin(z[0]), c = cos(z[0]);
    double x = x_toe - z[2] * s, y = z[2] * c;
    vx = -z[3] * s - z[2] * c * z[1];
    vy = z[3] * c - z[2] * s * z[1];
    if (vy <= 0) continue;
    double tr = vy / g;
    out[3 * i] = x + vx * tr;
    out[3 * i + 1] = y + vy * tr - g * tr * tr / 2;
    out[3 * i + 2] = vx;
    status[i] = 0;
  }
}
