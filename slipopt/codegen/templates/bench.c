/* bench: times the generated $mode deadbeat solver on the $model model in a loop$map_what.

   Reads deadbeat problems in the format of ./deadbeat ($in_fields) on stdin, as a sequence of
   steps. Each problem is solved `repeat` times (argument 1, default 200) cold
   (slipopt_db_solve) and `repeat` times warm from the cold answer of the problem before it
   (slipopt_db_solve_warm, as ./deadbeat --warm)$map_how. Prints the number of problems, how
   many were ok cold and warm, how many rows warm and cold agree on (the status, and the
   control to 1e-8 relative), and the median over the problems of the time per call [us]; and
   per line of ./deadbeat and ./deadbeat --warm, its whole path (parsing the line, the solve,
   printing the answer: slipopt_lines.h, into /dev/null). Written by slipopt codegen. */
#define _POSIX_C_SOURCE 200809L /* clock_gettime, getline */
#include <string.h>
#include <time.h>

#include "slipopt_lines.h"
$map_include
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
  char** text = malloc(sizeof(char*) * cap);
  char* line = NULL;
  size_t line_cap = 0;
  const char* why;
  while (n < 100000 && getline(&line, &line_cap, stdin) != -1) {
    if (n == cap) {
      in = realloc(in, sizeof(double) * N_IN * (cap *= 2));
      text = realloc(text, sizeof(char*) * cap);
    }
    if (parse(line, in + N_IN * n, &why) != N_IN || invalid(in + N_IN * n, &why)) continue;
    text[n++] = strdup(line);
  }
  free(line);
  if (n == 0 || repeat < 1) { fprintf(stderr, "bench: no problems on stdin\n"); return 2; }
  FILE* sink = fopen("/dev/null", "w");
  if (!sink) { fprintf(stderr, "bench: cannot open /dev/null\n"); return 2; }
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
  /* a line of ./deadbeat (--warm): parsed, solved, its answer printed, as the program does */
  double* t_line = malloc(sizeof(double) * n);
  double* t_line_warm = malloc(sizeof(double) * n);
  for (int w = 0; w < 2; ++w) {
    for (int i = 0; i < n; ++i) {
      double v[N_IN], t0 = now();
      char out[512];
      for (int rep = 0; rep < repeat; ++rep) {
        slipopt_db_result r;
        parse(text[i], v, &why);
        invalid(v, &why);
        slipopt_db_solve_warm(&s, v, v + 3, N_IN == 7 ? v[N_IN - 1] : 0,
                              w && i > 0 ? cold + i - 1 : NULL, &r);
        answer(out, sizeof out, &r);
        fputs(out, sink);
      }
      (w ? t_line_warm : t_line)[i] = (now() - t0) / repeat * 1e6;
    }
  }
$map_bench
  qsort(t_db, n, sizeof(double), cmp);
  qsort(t_warm, n, sizeof(double), cmp);
  qsort(t_line, n, sizeof(double), cmp);
  qsort(t_line_warm, n, sizeof(double), cmp);
  printf("problems %d\nok %d\nok_warm %d\nwarm_agrees %d\ndeadbeat_solve_us %.3f\n"
         "deadbeat_warm_us %.3f\nline_us %.3f\nline_warm_us %.3f\n", n, ok, ok_warm, agree,
         t_db[n / 2], t_warm[n / 2], t_line[n / 2], t_line_warm[n / 2]);
  fclose(sink);
  return 0;
}
