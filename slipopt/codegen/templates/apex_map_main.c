/* apex_map: the $model apex return map (eq. 5.1) as a program.

   Reads lines of 8 numbers on stdin: x y vx theta_td r_td r_lo k_c k_d
   and prints per line: x_next y_next vx_next valid (flat ground at 0, the generated setup's
   m, l0, g, f_wind). A malformed line prints "line N: error: why" on stderr and
   "nan nan nan error" on stdout; a NUL byte makes its line malformed. Exit status 1 if any
   line was malformed, 3 when the answers cannot be written. Written by slipopt codegen; do not
   edit. */
#define _POSIX_C_SOURCE 200809L /* getline */
#include <ctype.h>
#include <errno.h>
#include <string.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "slipopt_deadbeat.h"
#include "slipopt_map.h"

int main(void) {
  slipopt_db_setup s;
  slipopt_db_default_setup(&s);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  ${apex_map}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg > 7 ? sz_arg : 7));
  casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res > 7 ? sz_res : 7));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  char* line = NULL;
  size_t cap = 0;
  long long lineno = 0;
  int bad = 0;
  double y_ground = 0;
  ssize_t len;
  while ((len = getline(&line, &cap, stdin)) != -1) {
    double v[8], next[3], valid = 0;
    const char* p = line;
    const char* why = NULL;
    int k = 0;
    ++lineno;
    if (strlen(line) != (size_t)len) why = "a NUL byte in the line";
    while (!why) {
      while (isspace((unsigned char)*p)) ++p;
      if (!*p) break;
      if (k == 8) { why = "too many numbers"; break; }
      char* end;
      double x = strtod(p, &end);
      if (end == p || (*end && !isspace((unsigned char)*end))) { why = "not a number"; break; }
      if (!isfinite(x)) { why = "not a finite number"; break; }
      v[k++] = x;
      p = end;
    }
    if (!why && k == 0) continue;
    if (!why && k < 8) why = "too few numbers";
    if (why) {
      fprintf(stderr, "line %lld: error: %s (expected 8 numbers: x y vx theta_td r_td r_lo k_c k_d)\n",
              lineno, why);
      printf("nan nan nan error\n");
      bad = 1;
      continue;
    }
    for (int j = 0; j < 7; ++j) res[j] = NULL;
    arg[0] = v; arg[1] = v + 3; arg[2] = &y_ground; arg[3] = &s.m; arg[4] = &s.l0; arg[5] = &s.g;
    arg[6] = &s.f_wind;
    res[0] = next; res[6] = &valid;
    ${apex_map}(arg, res, iw, w, 0);
    printf("%.17g %.17g %.17g %d\n", next[0], next[1], next[2], valid > 0.5);
    if (ferror(stdout)) break; /* nobody reads the answers */
  }
  free(line); free(arg); free(res); free(iw); free(w);
  if (fflush(stdout) != 0 || ferror(stdout)) {
    fprintf(stderr, "apex_map: cannot write the answers to standard output: %s\n", strerror(errno));
    return 3;
  }
  return bad;
}
