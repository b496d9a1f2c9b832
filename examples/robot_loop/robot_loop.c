/* robot_loop: a robot's control loop around slipopt's generated deadbeat solver.

   At every apex the robot measures its state, solves for the control that takes it to the
   next target apex (warm-started from the step before: slipopt_db_solve_warm), and flies the
   step; here the plant is slipopt's exact simulator (slipopt_db_simulate), so that the apex of
   each step is the one the real dynamics reach, not the model's prediction.

   Input on stdin: the start apex `x y vx`, then one target apex per line `x y vx` (LLC: and its
   stiffness `k`), as examples/robot_loop.py writes a scenario of problems/deadbeat/. Prints a
   line per step: the step, the solver's status, its iterations, the solve time [us] and the
   achieved apex error (x, y, vx) [m, m, m/s]; then the largest error and the median solve time.
   With --cold every step is solved cold. Exit status 1 if a step was not ok or fell.

   Build against any `slipopt codegen` folder (`make lib` there):
     cc -O2 -I OUT robot_loop.c -L OUT -lslipopt_db -lm -o robot_loop */
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "slipopt_deadbeat.h"

#define MAX_STEPS 10000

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
  int warm = !(argc > 1 && strcmp(argv[1], "--cold") == 0);
  slipopt_db_setup setup;
  slipopt_db_default_setup(&setup);
  double apex[3], target[4] = {0, 0, 0, 0};
  if (scanf("%lf %lf %lf", apex, apex + 1, apex + 2) != 3) {
    fprintf(stderr, "robot_loop: no start apex on stdin\n");
    return 2;
  }
  /* LLC reads a stiffness after each target; the other modes ignore it */
  int with_k = argc > 2 && strcmp(argv[2], "--llc") == 0;
  static double times[MAX_STEPS];
  slipopt_db_result r;
  int have = 0, n = 0, bad = 0;
  double worst = 0;
  printf("step status iterations solve_us err_x err_y err_vx\n");
  while (n < MAX_STEPS && scanf("%lf %lf %lf", target, target + 1, target + 2) == 3) {
    if (with_k && scanf("%lf", target + 3) != 1) break;
    double t0 = now();
    slipopt_db_solve_warm(&setup, apex, target, target[3], warm && have ? &r : NULL, &r);
    times[n] = (now() - t0) * 1e6;
    have = 1;
    if (r.status != SLIPOPT_DB_OK) {
      printf("%d %s %lld %.1f - - -\n", n + 1, slipopt_db_status_name(r.status), r.iterations,
             times[n]);
      bad = 1;
      break;
    }
    double next[3];
    if (slipopt_db_simulate(&setup, apex, r.u, next)) {
      printf("%d fell %lld %.1f - - -\n", n + 1, r.iterations, times[n]);
      bad = 1;
      break;
    }
    double e[3];
    for (int j = 0; j < 3; ++j) {
      e[j] = next[j] - target[j];
      if (fabs(e[j]) > worst) worst = fabs(e[j]);
      apex[j] = next[j];  /* the robot is where the dynamics took it, not where it aimed */
    }
    printf("%d ok %lld %.1f %.3g %.3g %.3g\n", n + 1, r.iterations, times[n], e[0], e[1], e[2]);
    ++n;
  }
  if (n > 0) {
    qsort(times, n, sizeof(double), cmp);
    printf("steps %d largest_error %.3g median_solve_us %.1f\n", n, worst, times[n / 2]);
  }
  return bad;
}
