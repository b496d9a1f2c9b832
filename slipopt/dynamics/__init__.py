"""The SLIP's dynamics, each equation written once as CasADi SX: flight (eqs. 2.5, 2.8), the
cartesian/polar transforms about the toe (eqs. 2.6, 2.7), the exact stance ODE (eqs. 2.9-2.12),
the stance events, and the descent onto a terrain's foothold."""
