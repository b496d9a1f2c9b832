"""Controllers: the deadbeat modes of chapter 5 (``modes``) and the controllers built on any
model (``deadbeat``). A controller is built once and called per step, ``make_step(apex, target)``."""

from .deadbeat import DeadbeatResult
from .modes import MODES, Mode

__all__ = ["Mode", "MODES", "DeadbeatResult"]
