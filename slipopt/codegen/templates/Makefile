# Written by slipopt codegen ($model map, $mode deadbeat). `make` builds ./deadbeat and
# ./apex_map; `make bench` the timing program. Only libc and libm are linked.
CC ?= cc
CFLAGS ?= -O2
LDLIBS = -lm

SOLVER = slipopt_deadbeat.o slipopt_db.o

all: deadbeat apex_map

deadbeat: main.o $$(SOLVER)
	$$(CC) $$(CFLAGS) -o $$@ $$^ $$(LDLIBS)

apex_map: apex_map_main.o slipopt_map.o $$(SOLVER)
	$$(CC) $$(CFLAGS) -o $$@ $$^ $$(LDLIBS)

bench: bench.o slipopt_map.o $$(SOLVER)
	$$(CC) $$(CFLAGS) -o $$@ $$^ $$(LDLIBS)

# CasADi's generated functions take (arg, res, iw, w, mem) whether they use them or not: their
# unused parameters are CasADi's, not warnings about this code (kept apart from CFLAGS, so that
# `make CFLAGS="-Wall -Wextra -Werror"` holds every other line to them)
CASADI_CFLAGS = -Wno-unused-parameter

slipopt_db.o: slipopt_db.c
	$$(CC) $$(CFLAGS) $$(CASADI_CFLAGS) -c -o $$@ $$<

slipopt_map.o: slipopt_map.c
	$$(CC) $$(CFLAGS) $$(CASADI_CFLAGS) -c -o $$@ $$<

main.o bench.o apex_map_main.o slipopt_deadbeat.o: slipopt_deadbeat.h slipopt_db_config.h
apex_map_main.o bench.o: slipopt_map.h

clean:
	rm -f deadbeat apex_map bench *.o

.PHONY: all clean
