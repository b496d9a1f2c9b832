"""Controllers: the deadbeat modes of chapter 5 (``modes``), the problems they pose on any model
(``problem``), the solvers (``gauss_newton``, ``nlp``) and the controller (``deadbeat``; the
studies that use it, tracking and the thesis's nested searches, are ``slipopt.studies``). A
controller is built once and
called per step, ``make_step(apex, target)``; ``deadbeat_batch`` solves many problems at once
in compiled C (``batch``, the driver in ``driver``)."""

from .batch import DeadbeatBatch, deadbeat_batch
from .bounds import Bounds
from .deadbeat import Deadbeat, DeadbeatResult
from .modes import MODES, Mode

__all__ = ["Deadbeat", "DeadbeatResult", "Bounds", "Mode", "MODES", "deadbeat_batch", "DeadbeatBatch"]
