/* bench: times the generated $model apex map and the $mode deadbeat solver in a loop.

   Reads deadbeat problems in the format of ./deadbeat ($in_fields) on stdin, solves each
   `repeat` times (argument 1, default 200) and evaluates the apex map at each answer as often;
   prints the median over the problems of the time per call [us]. Written by slipopt codegen. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "slipopt_deadbeat.h"
#include "slipopt_map.h"

#define N_IN $n_in

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int cmp(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

int main(int argc, char** argv) {
  int repeat = argc > 1 ? atoi(argv[1]) : 200, n = 0, cap = 1024;
  double* in = malloc(sizeof(double) * N_IN * cap);
  while (n < 100000) {
    if (n == cap) in = realloc(in, sizeof(double) * N_IN * (cap *= 2));
    int got = 0;
    for (int j = 0; j < N_IN; ++j) got += scanf("%lf", in + N_IN * n + j) == 1;
    if (got < N_IN) break;
    ++n;
  }
  if (n == 0 || repeat < 1) { fprintf(stderr, "bench: no problems on stdin\n"); return 2; }
  slipopt_db_setup s;
  slipopt_db_default_setup(&s);
  double* t_db = malloc(sizeof(double) * n);
  double* t_map = malloc(sizeof(double) * n);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  ${apex_map}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg > 7 ? sz_arg : 7));
  casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res > 7 ? sz_res : 7));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  double y_ground = 0, next[3], valid, sink = 0;
  int ok = 0;
  for (int i = 0; i < n; ++i) {
    const double* v = in + N_IN * i;
    double k = N_IN == 7 ? v[6] : 0;
    slipopt_db_result r;
    double t0 = now();
    for (int rep = 0; rep < repeat; ++rep) slipopt_db_solve(&s, v, v + 3, k, &r);
    t_db[i] = (now() - t0) / repeat * 1e6;
    ok += r.status == SLIPOPT_DB_OK;
    for (int j = 0; j < 7; ++j) res[j] = NULL;
    arg[0] = v; arg[1] = r.u; arg[2] = &y_ground; arg[3] = &s.m; arg[4] = &s.l0; arg[5] = &s.g;
    arg[6] = &s.f_wind;
    res[0] = next; res[6] = &valid;
    t0 = now();
    for (int rep = 0; rep < repeat; ++rep) { ${apex_map}(arg, res, iw, w, 0); sink += next[0]; }
    t_map[i] = (now() - t0) / repeat * 1e6;
  }
  qsort(t_db, n, sizeof(double), cmp);
  qsort(t_map, n, sizeof(double), cmp);
  printf("problems %d\nok %d\ndeadbeat_solve_us %.3f\napex_map_us %.4f\n", n, ok, t_db[n / 2],
         t_map[n / 2]);
  if (sink == 12345.678) printf("%g\n", sink);  /* keeps the loop */
  return 0;
}
