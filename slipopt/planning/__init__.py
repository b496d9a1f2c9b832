"""Reactive footstep planning by sequential composition (chapter 6): single-step policies with
domains and goal sets (``policies``), the prepares graph and the order of policies by cost
(``graph``), and the executors that run a hopper through them (``executor``)."""
