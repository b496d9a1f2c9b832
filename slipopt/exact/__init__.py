"""The exact SLIP: the reference simulator (``reference.step``, scipy DOP853 on any terrain),
the batch simulator (``batch.step_batch``, compiled RK8 on flat ground) and neutral touchdown
angles (``neutral``). Both simulators integrate the stance ODE of ``slipopt.dynamics.stance``."""
