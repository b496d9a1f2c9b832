"""The MuJoCo hopper (``slipopt.plants.MujocoHopper``) against independent facts: it becomes the
exact SLIP as its leg's mass vanishes, a heavier leg costs the apex speed the momentum it
shares at liftoff, a terrain becomes MuJoCo boxes whose steps, holes and walls end strides as
the exact simulator's do, and a correction removes most of the leg's mismatch in closed loop."""

import math
import re

import numpy as np
import pytest

from slipopt import Apex, Control, Params, Terrain, step
from slipopt.control import Deadbeat
from slipopt.layouts import APEX
from slipopt.plants import HopperSettings, MujocoHopper, track
from slipopt.plants.mjcf import DEPTH, hopper_xml

pytest.importorskip("mujoco")

P = Params()
A = Apex(0.0, 1.2, 3.0)
U = Control(0.3, 1.0, 1.0, 500.0, 500.0)


def _miss(plant, apex, u, terrain=None):
    plant.reset(apex)
    s = plant.stride(u)
    ref = step(apex, u, P, terrain)
    assert s.ok and ref.ok, (s.status, s.message, ref.status)
    return np.array(s.apex.as_list()) - np.array(ref.apex.as_list())


def test_the_hopper_becomes_the_slip_as_its_leg_mass_vanishes():
    """At 0.01 % leg mass, one stride from (0, 1.2, 3.0) with theta_td = 0.3, k = 500 lands within
    2 mm and 5 mm/s of ``slipopt.step`` (the issue's case), and so do random controls on the
    median; their largest, 3 mm and 5 mm/s, is MuJoCo's 0.1 ms step's (over 18 random strides
    the largest miss is 1.2 / 2.0 / 2.0 mm(/s) at 0.1 ms, 0.9 / 1.5 / 1.0 at 0.05 ms,
    0.5 / 1.1 / 0.7 at 0.025 ms: benchmarks/plant_mismatch.py)."""
    d = _miss(MujocoHopper(leg_mass=1e-4), A, U)
    assert abs(d[APEX.x]) <= 2e-3 and abs(d[APEX.y]) <= 2e-3 and abs(d[APEX.vx]) <= 5e-3
    rng = np.random.default_rng(5)
    misses = []
    plant = MujocoHopper(leg_mass=1e-4)
    while len(misses) < 6:
        a = Apex(0.0, float(rng.uniform(1.1, 1.4)), float(rng.uniform(1.5, 4.0)))
        k = float(rng.uniform(300, 2000))
        u = Control(float(rng.uniform(0.1, 0.4)), float(rng.uniform(0.9, 1.0)), float(rng.uniform(0.9, 1.0)),
                    k, k * float(rng.uniform(0.8, 1.2)))
        if step(a, u, P).ok:
            misses.append(np.abs(_miss(plant, a, u)))
    m = np.array(misses)
    assert np.all(np.median(m, axis=0) <= [1e-3, 1e-3, 2.5e-3]), m
    assert np.all(m.max(axis=0) <= [3e-3, 3e-3, 5e-3]), m


def test_a_heavier_leg_shares_its_momentum_at_liftoff():
    """The foot, at rest on the ground, is yanked to the body's speed when the leg latches: the
    apex speed is the SLIP's times ``1 / (1 + leg_mass)`` (momentum conservation), to 0.1 % of
    the speed at 1, 5 and 10 % (the 0.01 % hopper's own miss taken out)."""
    base = _miss(MujocoHopper(leg_mass=1e-4), A, U)[APEX.vx]
    vx = step(A, U, P).apex.vx
    for lm in (0.01, 0.05, 0.1):
        got = _miss(MujocoHopper(leg_mass=lm), A, U)[APEX.vx] - base
        assert math.isclose(got, vx * (1 / (1 + lm) - 1), abs_tol=1e-3 * vx), (lm, got)


def test_a_terrain_becomes_boxes_with_its_steps_holes_and_walls():
    """Each segment is a box whose top is the segment's height less the foot's radius (the foot's
    centre is the toe) and whose bottom is DEPTH below the lowest; a hole is named so."""
    t = Terrain.load("steps")
    s = HopperSettings()
    xml = hopper_xml(P, s, t)
    boxes = re.findall(r'<geom name="(ground|hole)(\d+)" type="box" pos="(\S+) 0 (\S+)" size="(\S+) 1 (\S+)"', xml)
    assert len(boxes) == len(t.segments)
    bottom = min(g.height for g in t.segments) - DEPTH
    for kind, i, cx, cz, hx, hz in boxes:
        seg = t.segments[int(i)]
        assert (kind == "ground") == seg.foothold
        top, low = float(cz) + float(hz), float(cz) - float(hz)
        assert math.isclose(top, seg.height - s.foot_radius, abs_tol=1e-12)
        assert math.isclose(low, bottom, abs_tol=1e-12)
        x0, x1 = float(cx) - float(hx), float(cx) + float(hx)
        assert math.isclose(x0, max(seg.x0, -1000.0), abs_tol=1e-9)
        assert math.isclose(x1, min(seg.x1, 1000.0), abs_tol=1e-9)


@pytest.mark.parametrize("apex,u", [
    (Apex(2.2, 1.3, 2.5), Control(0.3, 1.0, 1.0, 600.0, 600.0)),   # onto the step up at x = 3
    (Apex(5.4, 1.45, 2.5), Control(0.3, 1.0, 1.0, 600.0, 600.0)),  # into the hole at 6.2-6.7
    (Apex(6.0, 1.45, 3.5), Control(0.05, 1.0, 1.0, 600.0, 600.0)),  # against the wall at 6.7
])
def test_strides_on_the_steps_terrain_end_as_the_exact_simulators(apex, u):
    """The same status as ``slipopt.step`` on ``steps`` (a step up, a hole, a wall); an ok
    stride lands within 3 mm and 5 mm/s of it at 0.01 % leg mass."""
    ref = step(apex, u, P, "steps")
    plant = MujocoHopper(leg_mass=1e-4, terrain="steps")
    plant.reset(apex)
    s = plant.stride(u)
    assert s.status == ref.status.value, (s.message, ref.message)
    if ref.ok:
        d = np.abs(np.array(s.apex.as_list()) - np.array(ref.apex.as_list()))
        assert np.all(d <= [3e-3, 3e-3, 5e-3]) and abs(s.x_toe - ref.x_toe) <= 1e-3


def test_settings_are_checked():
    for bad, match in ((dict(leg_mass=0.0), "leg_mass"), (dict(leg_mass=0.6), "leg_mass"),
                       (dict(foot_share=1.5), "foot_share"), (dict(timestep=1e-4, solref=(1e-4, 1.0)), "twice"),
                       (dict(hip_omega=-1.0), "hip_omega"), (dict(foot_radius=float("nan")), "finite")):
        with pytest.raises(ValueError, match=match):
            MujocoHopper(**bad)
    with pytest.raises(ValueError, match="unknown MuJoCo hopper settings"):
        MujocoHopper(stiffness=3)
    with pytest.raises(ValueError, match="no wind"):
        MujocoHopper(params=Params(f_wind=1.0))
    with pytest.raises(ValueError, match="reset"):
        MujocoHopper().stride(U)


def test_a_correction_removes_most_of_the_leg_mass_mismatch_in_closed_loop():
    """LSC on ``momentum_vs`` tracking a speed profile on the 5 % hopper: without a correction
    every stride misses by the leg's share of momentum (several cm/s); with the ratio
    correction, from the fourth stride on, the median miss is at least ten times smaller."""
    ctrl = Deadbeat("LSC", "momentum_vs").prepare()
    speeds = np.r_[np.linspace(2.5, 3.5, 6), np.linspace(3.3, 2.0, 6)]
    targets, x = [], 0.0
    for v in speeds:
        x += 0.6 * v  # about a stride's length at that speed
        targets.append(Apex(x, 1.2, float(v)))
    plant = MujocoHopper(leg_mass=0.05)
    raw = track(plant, ctrl, Apex(0.0, 1.2, 2.5), targets, correct=False)
    fixed = track(plant, ctrl, Apex(0.0, 1.2, 2.5), targets, correct=True)
    assert fixed.completed, fixed.statuses
    med_raw = np.median(np.abs(raw.errors[3:]), axis=0)
    med_fix = np.median(np.abs(fixed.errors[3:]), axis=0)
    assert med_raw[APEX.vx] > 0.05
    assert np.all(med_fix <= med_raw / 10), (med_raw, med_fix)


def test_the_leg_mass_model_predicts_the_hoppers_first_stride():
    """The exact step with the leg-mass model (the leg latched at liftoff) lands within 1 mm,
    2 mm and 3 mm/s of the 5 % MuJoCo hopper's first stride over random controls, where the
    massless SLIP misses by centimetres (the rest is the model's 0.1 ms step and the stance's
    small leg-mass effects)."""
    rng = np.random.default_rng(8)
    plant = MujocoHopper(leg_mass=0.05)
    model, slip = [], []
    while len(model) < 5:
        a = Apex(0.0, float(rng.uniform(1.1, 1.4)), float(rng.uniform(1.5, 4.0)))
        k = float(rng.uniform(300, 2000))
        u = Control(float(rng.uniform(0.1, 0.4)), float(rng.uniform(0.9, 1.0)), float(rng.uniform(0.9, 1.0)),
                    k, k * float(rng.uniform(0.8, 1.2)))
        ref = step(a, u, P, leg_mass=0.05)
        if not ref.ok:
            continue
        plant.reset(a)
        s = plant.stride(u)
        model.append(np.abs(np.array(s.apex.as_list()) - np.array(ref.apex.as_list())))
        slip.append(np.abs(np.array(s.apex.as_list()) - np.array(step(a, u, P).apex.as_list())))
    assert np.all(np.max(model, axis=0) <= [1e-3, 2e-3, 3e-3]), model
    assert np.min(np.max(slip, axis=1)) > 0.02


def test_the_shipped_model_is_the_default_hoppers():
    """``problems/plants/hopper.xml`` is what the default settings write (so it cannot drift from
    the code), and MuJoCo loads it: the body has the SLIP's mass, the foot the default leg's."""
    import mujoco

    from slipopt.plants.mjcf import REFERENCE, reference_xml
    from slipopt.resources import folder

    path = folder("plants") / REFERENCE
    assert path.read_text() == reference_xml()
    m = mujoco.MjModel.from_xml_path(str(path))
    assert math.isclose(m.body("body").mass[0], P.m) and math.isclose(m.body("foot").mass[0], 0.01 * P.m)


def test_the_leg_mass_model_with_the_swing_tracks_the_hopper_without_a_correction():
    """LSC on ``split_vs`` through ``LegMassAware`` (the leg latched at liftoff, and with
    ``swing`` its swing in flight) tracking a speed profile on the 5 % hopper with no correction:
    with the swing, from the fourth stride on, within 2 mm, 2 mm and 3 mm/s; the latch alone
    leaves the swing's centimetres in x."""
    from slipopt.plants import LegMassAware

    ctrl = Deadbeat("LSC", "split_vs").prepare()
    speeds = np.r_[np.linspace(2.5, 3.5, 4), np.linspace(3.2, 2.4, 3)]
    targets, x = [], 0.0
    for v in speeds:
        x += 0.6 * v
        targets.append(Apex(x, 1.2, float(v)))
    plant = MujocoHopper(leg_mass=0.05)
    latch = track(plant, LegMassAware(ctrl, 0.05), Apex(0.0, 1.2, 2.5), targets, correct=False)
    both = track(plant, LegMassAware(ctrl, 0.05, swing=True), Apex(0.0, 1.2, 2.5), targets, correct=False)
    assert latch.completed and both.completed
    assert np.median(np.abs(latch.errors[3:, APEX.x])) > 0.01
    assert np.all(np.abs(both.errors[3:]).max(axis=0) <= [2e-3, 2e-3, 3e-3]), both.errors


def test_the_default_compensation_makes_the_hopper_fly_as_the_slip():
    """``compensated_for_leg`` around the 5 % hopper: each control given lands within 1 mm and
    1 mm/s of where the massless SLIP's step of it lands (the hopper alone: centimetres), its
    own solve ``ok``, through a swing (the second stride's leg comes from the first's liftoff)."""
    from slipopt.plants import compensated_for_leg

    plant = compensated_for_leg(MujocoHopper(leg_mass=0.05), 0.05, Deadbeat("free", "exact").prepare())
    a = Apex(0.0, 1.2, 3.0)
    plant.reset(a)
    for u in (U, Control(0.25, 0.97, 0.98, 700.0, 650.0)):
        want = step(a, u, P).apex
        s = plant.stride(u)
        assert s.ok and plant.last.status == "ok"
        assert np.all(np.abs(np.array(s.apex.as_list()) - np.array(want.as_list())) <= 1e-3), (s.apex, want)
        a = s.apex
