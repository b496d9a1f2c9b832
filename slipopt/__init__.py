"""slipopt: model-based control and planning of running robots on the SLIP model, with CasADi.

The exact simulator (``step``, ``step_batch``), the model types and the terrain are exported
here; symbolic maps live in ``slipopt.flight``, ``slipopt.coordinates`` and ``slipopt.stance``.
"""

from .exact.batch import BatchResult, step_batch
from .exact.neutral import neutral_angle, neutral_angle_batch
from .exact.reference import step
from .exact.results import EventState, Status, StepResult, Trajectory
from .model import Apex, Control, Params
from .terrain import Segment, Terrain

__version__ = "0.1.0"

__all__ = ["Apex", "Control", "Params", "Segment", "Terrain", "step", "step_batch",
           "neutral_angle", "neutral_angle_batch", "BatchResult", "EventState", "Status",
           "StepResult", "Trajectory"]
