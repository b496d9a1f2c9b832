"""The ball hopper's true motion over the actual ground, with the wind (section 6.2.1): the
planning core's ``World`` for the ball. Ballistic flight until the body meets the virtual
ground (``l0`` above the terrain), the bounce of eq. 6.3, and the rise to the next apex."""

from __future__ import annotations

import numpy as np

from ...dynamics import flight
from ...layouts import APEX, BALL_CONTROL
from ...quantities import Params
from ...symbolic import evaluate
from ...terrain import QuadraticPath, Terrain
from ..core.geometry import Ground, raised
from ..core.protocols import Flight, as_start
from . import formulas as ball

__all__ = ["BallWorld"]

#: longest fall looked at [s]: 5 s falls 123 m, past any ground of a terrain file
_T_MAX = 5.0


class BallWorld:
    """The ball over ``terrain`` in a constant horizontal ``wind`` [N] (default: the
    parameters' ``f_wind``)."""

    def __init__(self, terrain: Terrain | str, params: Params | None = None,
                 wind: float | None = None):
        self.terrain = Terrain.load(terrain)
        self.params = params or Params()
        self.wind = self.params.f_wind if wind is None else float(wind)
        self.virtual = raised(self.terrain, self.params.l0)
        self._ground = Ground(self.virtual)

    def _pr(self):
        p = self.params
        return dict(m=p.m, g=p.g, f_wind=self.wind)

    def _path(self, x, y, vx, vy) -> QuadraticPath:
        return flight.flight_path(x, y, vx, vy, self.params.m, self.params.g, self.wind)

    @staticmethod
    def _trace(path: QuadraticPath, t_end: float, n: int = 24) -> np.ndarray:
        return np.array([path.at(t) for t in np.linspace(0.0, t_end, n)])

    def free(self, X: np.ndarray) -> np.ndarray:
        """Whether the ball can be at each apex: at least ``l0`` above the ground under it."""
        return self._ground.clear(X, 0.0)

    def check_start(self, apex: object) -> np.ndarray:
        """``apex`` (an ``Apex`` or three numbers ``x, y, vx``) as an ``APEX`` array."""
        return as_start(apex, self.free)

    def stride(self, apex, u) -> Flight:
        """One stride from ``apex`` with the control ``u`` (``BALL_CONTROL``)."""
        a = APEX.unpack(np.asarray(apex, dtype=float))
        c = BALL_CONTROL.unpack(np.asarray(u, dtype=float))
        down = self._path(a["x"], a["y"], a["vx"], 0.0)
        hit = self.virtual.first_entry(down, _T_MAX)
        if hit is None:
            return Flight("crashed", "hole", path=self._trace(down, 1.0))
        fall = self._trace(down, hit.t)
        if hit.face == "wall":
            return Flight("crashed", "wall", path=fall)
        if hit.segment is None or not self.virtual.segments[hit.segment].foothold:
            return Flight("crashed", "hole", path=fall)
        td = evaluate(flight.ballistic(), x0=a["x"], y0=a["y"], vx0=a["vx"], vy0=0.0, t=hit.t,
                      **self._pr())
        # on the surface exactly: a root's rounding below it would read as inside the ground
        y_td = self.virtual.segments[hit.segment].height
        lo = evaluate(ball.stance(), x_td=hit.x, y_td=y_td, vx_td=td["vx"], vy_td=td["vy"],
                      dx=c["dx"], theta=c["theta"], k=c["k"])
        if not lo["vy_lo"] > 0:
            return Flight("crashed", "no_liftoff", hit.x, y_td, path=fall)
        if self.virtual.is_solid(lo["x_lo"], lo["y_lo"]):
            return Flight("crashed", "wall", hit.x, y_td, lo["x_lo"], path=fall)
        up = self._path(lo["x_lo"], lo["y_lo"], lo["vx_lo"], lo["vy_lo"])
        ap = evaluate(flight.liftoff_to_apex(), x=lo["x_lo"], y=lo["y_lo"], vx=lo["vx_lo"],
                      vy=lo["vy_lo"], **self._pr())
        bump = self.virtual.first_entry(up, ap["t_rise"])
        if bump is not None:
            return Flight("crashed", "wall", hit.x, y_td, lo["x_lo"],
                          path=np.vstack([fall, self._trace(up, bump.t)]))
        nxt = APEX.pack(x=ap["x_apex"], y=ap["y_apex"], vx=ap["vx_apex"])
        return Flight("ok", "", hit.x, y_td, lo["x_lo"], nxt,
                      np.vstack([fall, self._trace(up, ap["t_rise"])]))

