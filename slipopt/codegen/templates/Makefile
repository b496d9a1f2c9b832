# Written by slipopt codegen ($model model, $mode deadbeat). `make` builds $programs;
# `make bench` the timing program. Only libc and libm are linked.
CC ?= cc
CFLAGS ?= -O2
LDLIBS = -lm

# the deadbeat solver: its generated Functions, the driver (and its guides' drivers)
SOLVER = $solver_objs
GENERATED = $generated_objs
DRIVERS = $driver_objs

all: $programs

# the solver as a library, to embed in your own program: cc ... -L. -lslipopt_db -lm
lib: libslipopt_db.a

libslipopt_db.a: $$(SOLVER)
	$$(AR) rcs $$@ $$^

deadbeat: main.o $$(SOLVER)
	$$(CC) $$(CFLAGS) -o $$@ $$^ $$(LDLIBS)

${apex_map_rule}bench: bench.o $bench_objs $$(SOLVER)
	$$(CC) $$(CFLAGS) -o $$@ $$^ $$(LDLIBS)

# CasADi's generated functions take (arg, res, iw, w, mem) whether they use them or not, and in
# the exact model's multiple-shooting code gcc cannot see that every scalar of a conditional is
# set before its use: their unused parameters and maybe-uninitialised scalars are CasADi's, not
# warnings about this code (kept apart from CFLAGS, so that `make CFLAGS="-Wall -Wextra -Werror"`
# holds every other line to them)
CASADI_CFLAGS = -Wno-unused-parameter -Wno-uninitialized

$$(GENERATED): %.o: %.c
	$$(CC) $$(CFLAGS) $$(CASADI_CFLAGS) -c -o $$@ $$<

main.o bench.o apex_map_main.o $$(DRIVERS): slipopt_deadbeat.h slipopt_db_config.h
main.o bench.o: slipopt_lines.h
$$(DRIVERS): slipopt_deadbeat.c $$(wildcard slipopt_guide*_config.h)

clean:
	rm -f deadbeat apex_map bench libslipopt_db.a *.o

.PHONY: all lib clean
