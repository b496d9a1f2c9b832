"""Controllers: the deadbeat modes of chapter 5 (``modes``), the problems they pose on any model
(``problem``), the solvers (``gauss_newton``, ``nlp``), the controller (``deadbeat``) and the
thesis's nested searches for comparison (``nested``), and the apex-sequence tracking runs of
section 5.3 (``tracking``, with their figures in ``figures``). A controller is built once and
called per step, ``make_step(apex, target)``; ``deadbeat_batch`` solves many problems at once
in compiled C (``batch``, the driver in ``c_solver``)."""

from .batch import DeadbeatBatch, deadbeat_batch
from .bounds import Bounds
from .deadbeat import Deadbeat, DeadbeatResult
from .modes import MODES, Mode

__all__ = ["Deadbeat", "DeadbeatResult", "Bounds", "Mode", "MODES", "deadbeat_batch", "DeadbeatBatch"]
