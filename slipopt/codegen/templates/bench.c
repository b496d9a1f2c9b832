/* bench: times the generated $mode deadbeat solver on the $model model in a loop$map_what.

   Reads deadbeat problems in the format of ./deadbeat ($in_fields) on stdin, as a sequence of
   steps. Each problem is solved `repeat` times (argument 1, default 200) cold
   (slipopt_db_solve) and `repeat` times warm from the cold answer of the problem before it
   (slipopt_db_solve_warm, as ./deadbeat --warm)$map_how. Prints the number of problems, how
   many were ok cold and warm, how many rows warm and cold agree on (the status, and the
   control to 1e-8 relative), and the median over the problems of the time per call [us].
   Written by slipopt codegen. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "slipopt_deadbeat.h"
$map_include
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

static int same(const slipopt_db_result* a, const slipopt_db_result* b) {
  if (a->status != b->status) return 0;
  for (int j = 0; j < 5; ++j) {
    double x = a->u[j], y = b->u[j];
    if (isnan(x) && isnan(y)) continue;
    if (!(fabs(x - y) <= 1e-8 * fmax(1.0, fabs(y)))) return 0;
  }
  return 1;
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
  double* t_warm = malloc(sizeof(double) * n);
  slipopt_db_result* cold = malloc(sizeof(slipopt_db_result) * n);
  int ok = 0, ok_warm = 0, agree = 0;
  for (int i = 0; i < n; ++i) {
    const double* v = in + N_IN * i;
    double k = N_IN == 7 ? v[6] : 0;
    double t0 = now();
    for (int rep = 0; rep < repeat; ++rep) slipopt_db_solve(&s, v, v + 3, k, cold + i);
    t_db[i] = (now() - t0) / repeat * 1e6;
    ok += cold[i].status == SLIPOPT_DB_OK;
  }
  for (int i = 0; i < n; ++i) {
    const double* v = in + N_IN * i;
    double k = N_IN == 7 ? v[6] : 0;
    slipopt_db_result r;
    double t0 = now();
    for (int rep = 0; rep < repeat; ++rep)
      slipopt_db_solve_warm(&s, v, v + 3, k, i > 0 ? cold + i - 1 : NULL, &r);
    t_warm[i] = (now() - t0) / repeat * 1e6;
    ok_warm += r.status == SLIPOPT_DB_OK;
    agree += same(&r, cold + i);
  }
$map_bench
  qsort(t_db, n, sizeof(double), cmp);
  qsort(t_warm, n, sizeof(double), cmp);
  printf("problems %d\nok %d\nok_warm %d\nwarm_agrees %d\ndeadbeat_solve_us %.3f\n"
         "deadbeat_warm_us %.3f\n", n, ok, ok_warm, agree, t_db[n / 2], t_warm[n / 2]);
  return 0;
}
