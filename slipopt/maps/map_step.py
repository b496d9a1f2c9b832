"""One step predicted by a stance map, as the same ``StepResult`` the exact simulator returns."""

from __future__ import annotations

from ..dynamics.events import event_state
from ..dynamics.footholds import find_foothold, low_apex_message
from ..quantities import Apex, Control, Params, check_leg_mass, clearance_of
from ..results import Status, StepResult
from ..symbolic import evaluate
from ..terrain import Terrain
from .catalog import get_map
from .functions import functions_of

__all__ = ["map_step"]


def map_step(name: str, apex: Apex, control: Control, params: Params = Params(), terrain=None,
             clearance: float | None = None, leg_mass: float = 0.0, **options) -> StepResult:
    """One step predicted by stance map ``name``, as a ``StepResult`` like the exact simulator's.

    The foothold is found on ``terrain`` exactly as by ``slipopt.step`` (the descent is exact);
    the stance is the map's. ``Status.INVALID`` when the map leaves its domain. Event times
    count from the starting apex; ``bottom`` comes from the map's touchdown-to-bottom part.
    ``leg_mass``: the exact simulator's leg-mass model (``slipopt.step``), a leg of that share of
    the body's mass latched at liftoff.
    """
    leg_mass = check_leg_mass(leg_mass)
    method = get_map(name, **options)
    terrain = Terrain.load(terrain)
    control.check_against(params)
    if not method.two_phase and control.k_d != control.k_c:
        raise ValueError(f"k_d = {control.k_d!r} must equal k_c = {control.k_c!r}: "
                         f"{name!r} is a single-stiffness map (use a *_vs map)")
    clearance = clearance_of(clearance, params)
    # in the frame of the starting apex, as the exact simulator
    local = Apex(0.0, apex.y, apex.vx)
    return _local_step(name, method, local, control, params, terrain.shifted(apex.x),
                       clearance, apex.x, leg_mass).translated(apex.x)


def _local_step(name, method, apex, control, params, terrain, clearance, frame_x, leg_mass=0.0) -> StepResult:
    fh = find_foothold(apex, control, params, terrain, frame_x)
    if fh.status is not Status.OK:
        return StepResult(fh.status, fh.message)
    yg = fh.y_ground
    assert yg is not None  # a descent that ends OK has found its foothold
    d = evaluate(functions_of(method).apex_detail, apex=apex.as_list(), u=control.as_list(),
                 y_ground=yg, m=params.m, l0=params.l0, g=params.g, f_wind=params.f_wind, leg_mass=leg_mass)
    x_toe, t_td = d["x_toe"], d["t_td"]
    events = dict(touchdown=event_state(t_td, d["q_td"], x_toe, yg), x_toe=x_toe, y_ground=yg)
    if d["valid"] < 0.5:
        return StepResult(Status.INVALID, f"the {name} map leaves its domain (no liftoff on its "
                                          "arc, or a negative square-root argument)", **events)
    if d["valid_bottom"] > 0.5:
        events["bottom"] = event_state(t_td + d["t_b"], d["q_b"], x_toe, yg)
    events.update(liftoff=event_state(t_td + d["stance_time"], d["q_lo"], x_toe, yg),
                  stance_time=d["stance_time"])
    nxt = Apex.computed_from(d["apex_next"])
    events.update(apex=nxt, t_apex=d["t_apex"])
    low = low_apex_message(nxt, terrain, yg, clearance)
    return StepResult(Status.LOW_APEX if low else Status.OK, low, **events)
