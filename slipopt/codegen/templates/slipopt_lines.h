/* slipopt_lines.h: one line of ./deadbeat in ($in_fields) and its answer out
   (theta_td r_td r_lo k_c k_d x_pred y_pred vx_pred status): the parsing and the printing that
   ./deadbeat does and ./bench times. Written by slipopt codegen; do not edit. */
#ifndef SLIPOPT_LINES_H
#define SLIPOPT_LINES_H
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "slipopt_deadbeat.h"

#define N_IN $n_in

/* the numbers of one line: their count, 0 for a blank line, -1 (with why) if malformed */
static int parse(const char* s, double* v, const char** why) {
  int k = 0;
  for (;;) {
    while (isspace((unsigned char)*s)) ++s;
    if (!*s) break;
    if (k == N_IN) { *why = "too many numbers"; return -1; }
    char* end;
    double x = strtod(s, &end);
    if (end == s || (*end && !isspace((unsigned char)*end))) { *why = "not a number"; return -1; }
    if (!isfinite(x)) { *why = "not a finite number"; return -1; }
    v[k++] = x;
    s = end;
  }
  if (k > 0 && k < N_IN) { *why = "too few numbers"; return -1; }
  return k;
}

/* a parsed line's values that are no problem (why): an apex or target at or below the ground,
   LLC's stiffness not positive; 0 if none */
static int invalid(const double* v, const char** why) {
  if (v[1] <= 0 || v[4] <= 0) { *why = "the apex heights y and y_target must be above the ground (0)"; return 1; }
  if (N_IN == 7 && !(v[N_IN - 1] > 0)) { *why = "the stiffness k must be positive"; return 1; }
  return 0;
}

/* the answer line of r into buf (at most cap bytes); its length */
static int answer(char* buf, size_t cap, const slipopt_db_result* r) {
  return snprintf(buf, cap, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %s\n", r->u[0], r->u[1],
                  r->u[2], r->u[3], r->u[4], r->apex[0], r->apex[1], r->apex[2],
                  slipopt_db_status_name(r->status));
}

#endif
