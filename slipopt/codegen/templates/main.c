/* deadbeat: slipopt's $mode deadbeat controller on the $model map, as a program.

   Usage: ./deadbeat [--warm]. Reads lines of $n_in numbers on stdin: $in_fields
   and prints per line: theta_td r_td r_lo k_c k_d x_pred y_pred vx_pred status
   (status ok, closest, infeasible or failed; units m, m/s, rad, N/m). A malformed line prints
   "line N: error: why" on stderr and a line of nan fields with status "error" on stdout, so that
   output line i always answers input line i; blank lines are skipped. Exit status 1 if any line
   was malformed, else 0 (2 for an unknown argument, 3 when the answers cannot be written: a
   full disk, a closed standard output). A NUL byte makes its line malformed (the
   line is still answered). With --warm each line starts from the answer of the line before it
   when that was ok (slipopt_db_solve_warm: a robot's steps, one after another), and is solved
   cold when that does not reach the target; a malformed line leaves the start as it was.
   Written by slipopt codegen; do not edit. */
#define _POSIX_C_SOURCE 200809L /* getline, poll */
#include <errno.h>
#include <poll.h>
#include <string.h>

#include "slipopt_lines.h"

/* the answers so far go out now unless more input is already waiting: a program that writes
   a line and waits for its answer gets it at once, and a file or a pipe full of lines is not
   answered by one write per line */
static void flush_unless_more(void) {
  struct pollfd in = {0, POLLIN, 0};
  if (poll(&in, 1, 0) != 1 || !(in.revents & POLLIN)) fflush(stdout);
}

int main(int argc, char** argv) {
  int warm = 0;
  for (int i = 1; i < argc; ++i) {
    if (strcmp(argv[i], "--warm") == 0) { warm = 1; continue; }
    fprintf(stderr, "deadbeat: unknown argument %s (usage: deadbeat [--warm] < lines)\n", argv[i]);
    return 2;
  }
  slipopt_db_setup setup;
  slipopt_db_default_setup(&setup);
  slipopt_db_result prev;
  int have_prev = 0;
  char* line = NULL;
  size_t cap = 0;
  long long lineno = 0;
  int bad = 0;
  ssize_t len;
  while ((len = getline(&line, &cap, stdin)) != -1) {
    double v[N_IN], k = 0;
    const char* why = "";
    ++lineno;
    /* a NUL inside the line would end it for the parser: the line is malformed, not blank */
    int n = strlen(line) != (size_t)len ? (why = "a NUL byte in the line", -1) : parse(line, v, &why);
    if (n == 0) continue;
    if (n > 0 && invalid(v, &why)) n = -1;
    if (n > 0 && N_IN == 7) k = v[N_IN - 1];
    if (n < 0) {
      fprintf(stderr, "line %lld: error: %s (expected %d numbers: %s)\n", lineno, why, N_IN,
              "$in_fields");
      printf("nan nan nan nan nan nan nan nan error\n");
      flush_unless_more();
      bad = 1;
      continue;
    }
    slipopt_db_result r;
    slipopt_db_solve_warm(&setup, v, v + 3, k, warm && have_prev ? &prev : NULL, &r);
    prev = r;
    have_prev = 1;
    char out[512];
    answer(out, sizeof out, &r);
    fputs(out, stdout);
    flush_unless_more();
    if (ferror(stdout)) break; /* nobody reads the answers: stop solving */
  }
  free(line);
  if (fflush(stdout) != 0 || ferror(stdout)) {
    fprintf(stderr, "deadbeat: cannot write the answers to standard output: %s\n", strerror(errno));
    return 3;
  }
  return bad;
}
