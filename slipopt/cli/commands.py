"""The commands of ``slipopt``: each parses nothing itself (``slipopt.cli`` does), checks what it
writes before the work (``checks``), calls the library and formats its answer."""

from __future__ import annotations

import os
import sys

from .checks import (
    CommandError,
    _count_lines,
    _figure_path,
    _folder_can_be_made,
    _json_object,
    _os_error,
    _out_folder,
    _say,
    _shipped_example,
    _study_path,
    _writable,
    parse_state,
)


def _cmd_step(args) -> int:
    from ..jsonl import DEADBEAT, STEP, serve

    service = DEADBEAT if args.command == "deadbeat" else STEP
    if args.input and args.input != "-":
        args.input = _shipped_example(args.input)
        if os.path.isdir(args.input):
            raise CommandError(f"cannot read {args.input!r}: it is a folder")
        try:
            stream = open(args.input, "rb")
        except OSError as e:
            raise _os_error(e, "read") from None
        with stream:
            serve(stream, sys.stdout, service, total=_count_lines(args.input))
    else:
        if sys.stdin is None:
            raise CommandError("cannot read standard input: it is closed")
        serve(sys.stdin.buffer, sys.stdout, service)
    return 0


def _cmd_models(args) -> int:
    from ..models import MODELS

    width = max(len(n) for n in MODELS)
    sys.stdout.write("".join(f"{name:<{width}}  {m.description}\n" for name, m in MODELS.items()))
    sys.stdout.flush()
    return 0


def _cmd_demo(args) -> int:
    import importlib

    from ..terrain import Terrain

    # examples/ installs as slipopt.examples (a package-dir mapping the type checker cannot see)
    run_demo = importlib.import_module("slipopt.examples.demo").run_demo

    out = _figure_path(args.out)
    terrain = Terrain.load(args.terrain)
    try:
        summary = run_demo(out, terrain)
    except OSError as e:
        raise _os_error(e, "write the figure") from None
    st = summary["statuses"]
    counts = ", ".join(f"{st.count(s)} {s}" for s in dict.fromkeys(st))
    print(f"{summary['steps']} deadbeat steps on momentum_vs flown by the exact SLIP ({counts}); "
          f"worst miss of an ok step {summary['worst_ok_miss']:.1e} (the map's error); "
          f"figure written to {summary['figure']}")
    return 0


def _cmd_accuracy(args) -> int:
    import time

    from ..accuracy.figures import write_figures
    from ..accuracy.run import check_size, run_study
    from ..accuracy.study import load_study
    from ..accuracy.summary import write_summary, write_table
    from ..runner import Runner

    t0 = time.perf_counter()
    study = load_study(_study_path(args.study, args.quick))
    check_size(study, force=args.force)
    runner = Runner(args.workers, args.scheduler)  # a scheduler out of reach: nothing written
    try:
        out = _out_folder(args.out or f"out/accuracy/{study.name}")
    except CommandError:
        runner.close()
        raise
    try:
        result = run_study(study, out / "cache", runner=runner)
        summary = write_summary(result, out / "summary.json")
        write_table(result, out / "samples.csv.gz")
        figs = write_figures(result, out)
    except OSError as e:
        raise _os_error(e, "write") from None
    dt = time.perf_counter() - t0
    lines = [f"{study.name}: {summary['samples']} samples, {summary['valid']} valid "
             f"({dt:.1f} s); results in {out}/"]
    width = max(len(m) for m in summary["methods"])

    def pct(x, digits):  # a method valid on no sample has no statistics
        return "-" if x is None else f"{x:.{digits}f}"

    for m, errors in summary["methods"].items():
        a, lo = errors["pe_ap"], errors["pe_lov"]
        lines.append(f"  {m:<{width}}  PE_ap mean {pct(a['mean'], 3)} %  max {pct(a['max'], 2)} %"
                     f"   PE_lov mean {pct(lo['mean'], 3)} %  max {pct(lo['max'], 2)} %")
    lines.append(f"  {len(figs)} figures, summary.json, samples.csv.gz")
    print("\n".join(lines))
    return 0


def _cmd_codegen(args) -> int:
    from ..codegen.standalone import generate
    from ..quantities import Params

    params = Params.from_dict(_json_object("params", args.params))
    bounds = _json_object("bounds", args.bounds)
    try:
        written = generate(args.model, args.mode, args.out, params, bounds)
    except OSError as e:
        raise _os_error(e, "write the generated code into") from None
    what = (f"the exact-dynamics {args.mode} deadbeat controller" if args.model == "exact"
            else f"the {args.model} map and its {args.mode} deadbeat solver")
    print(f"wrote {len(written)} files into {args.out}: {what} in C")
    print(f"build and run:  make -C {args.out} && echo '0 1.2 3 1.7 1.3 2.5"
          f"{' 500' if args.mode == 'LLC' else ''}' | {os.path.join(args.out, 'deadbeat')}")
    return 0


# --- plan ---------------------------------------------------------------------------------

#: the largest apex measurement noise a run takes [m, m, m/s] (its standard deviation)
_NOISE_LIMIT = 1.0


def _cmd_plan(args) -> int:
    import json
    from pathlib import Path

    from ..planning.core.cells import check_plannable
    from ..planning.core.figures import animate_run, run_figure
    from ..planning.hoppers import hopper
    from ..planning.planner import Planner, check_goal
    from ..quantities import Params
    from ..runner import cores
    from ..terminal import on_terminal
    from ..terrain import Terrain

    start = parse_state("--start", args.start)
    goal = parse_state("--goal", args.goal)
    try:
        chosen = hopper(args.hopper)
    except ValueError as e:
        raise CommandError(f"--hopper: {e}") from None

    if args.wind is not None:
        try:
            Params(f_wind=args.wind)
        except ValueError as e:
            raise CommandError(f"--wind: {e}") from None
    if not (0 <= args.noise <= _NOISE_LIMIT):
        raise CommandError(f"--noise must be a number in the documented range [0, {_NOISE_LIMIT:g}], "
                           f"got {args.noise:g}")
    if args.animate is not None:
        if not args.animate.lower().endswith(".gif"):
            raise CommandError(f"--animate writes a GIF: the file must end in .gif, got {args.animate!r}")
        _writable("the animation (--animate)", args.animate)
    if args.plant is not None:
        if not chosen.slip_controls:
            raise CommandError(f"--plant: a plant flies the SLIP's controls, not the {chosen.name} hopper's "
                               f"(use --hopper slip or ball-on-slip)")
        if args.wind:
            raise CommandError("--wind: a plant has no wind of the planner's (the MuJoCo hopper none)")
    plant_of = _plant_maker(args)
    if args.raw and args.plant != "mujoco":
        raise CommandError("--raw is for --plant mujoco (the exact plant is the SLIP itself)")
    actual = Terrain.load(args.terrain)
    sensed = Terrain.load(args.sensed) if args.sensed else actual
    # everything a run needs is checked before the policies are built (minutes for the SLIP's
    # from empty caches): the output folder, the start over the actual ground, the goal over
    # the sensed one, the size of the ground to plan on
    _folder_can_be_made("the figure (--out)", args.out)
    check_plannable(sensed)
    check_goal(sensed, goal, args.hopper, args.families)
    chosen.world(actual, Params(), 0.0).check_start(start)
    report = (lambda what: _say(f"slipopt plan: {what}")) if on_terminal() else None
    try:
        planner = Planner(sensed, args.families, hopper=args.hopper, scheduler=args.scheduler, report=report,
                          workers=cores() if args.workers is None else args.workers)
    except ValueError as e:
        raise CommandError(str(e)) from None
    order = planner.order(goal)
    out = _out_folder(args.out)  # made once the input is known to be good
    if plant_of is not None:
        plant = plant_of(actual)
        if args.plant == "mujoco" and not args.raw:
            from ..plants import compensated_for_leg

            plant = compensated_for_leg(plant, plant.settings.leg_mass)
        run = planner.run(order, start, open_loop=args.open_loop, noise=args.noise, seed=args.seed,
                          plant=plant, hold=args.hold)
    else:
        run = planner.run(order, start, actual, wind=args.wind or 0.0, open_loop=args.open_loop,
                          noise=args.noise, seed=args.seed, hold=args.hold)
    mode = "open-loop" if args.open_loop else "reactive"
    try:
        fig = run_figure(Path(out) / "plan.png", planner.policies, order, run, actual,
                         title=f"{mode}: {run.status} ({run.reason}) after {run.steps} steps")
        if args.animate:
            animate_run(args.animate, planner.policies, run, actual)
    except OSError as e:
        raise _os_error(e, "write the figure") from None
    if args.json:
        obj = run.to_json()
        obj["plan_time_s"] = planner.graph.build_time_s + order.plan_time_s
        print(json.dumps(obj))
    else:
        print(f"{mode}: {run.status} ({run.reason}) after {run.steps} steps; "
              f"{len(planner.policies.names)} policies, {planner.graph.size} edges, "
              f"{len(order)} ordered; figure written to {fig}")
    return 0


def _plant_maker(args, default: str | None = None):
    """``terrain -> plant`` for ``--plant`` (``default`` without it) and ``--leg-mass`` (checked
    now, made later), or None for the hopper's own world."""
    kind = args.plant or default
    if args.leg_mass is not None and kind != "mujoco":
        raise CommandError("--leg-mass is the MuJoCo hopper's: give it with --plant mujoco")
    if kind is None:
        return None
    if kind == "exact":
        from ..plants import ExactSLIP

        return lambda terrain: ExactSLIP(terrain, record=True)
    from ..plants import HopperSettings, MujocoHopper

    leg = HopperSettings.leg_mass if args.leg_mass is None else args.leg_mass
    try:
        HopperSettings(leg_mass=leg)
        import mujoco  # noqa: F401 - the extra, checked before any work
    except ValueError as e:
        raise CommandError(f"--leg-mass: {e}") from None
    except ImportError:
        raise CommandError("--plant mujoco needs the mujoco package: pip install 'slipopt[mujoco]'") from None
    return lambda terrain: MujocoHopper(leg_mass=leg, terrain=terrain, record=True)


def _cmd_track(args) -> int:
    import json
    from pathlib import Path

    from ..control.deadbeat import Deadbeat
    from ..control.modes import get_mode
    from ..plants import get_correction, track
    from ..plants.figures import track_figure
    from ..studies.tracking import Scenario

    try:
        scenario = Scenario.load(args.scenario)
        mode = get_mode(args.mode)
        correct = get_correction(args.correct)
    except ValueError as e:
        raise CommandError(str(e)) from None
    plant_of = _plant_maker(args, default="exact")
    assert plant_of is not None  # the exact SLIP without --plant
    _folder_can_be_made("the figure (--out)", args.out)
    try:
        ctrl = Deadbeat(mode.name, args.model, scenario.params).prepare()
    except ValueError as e:
        raise CommandError(f"--model: {e}") from None
    plant = plant_of(scenario.terrain)
    run = track(plant, ctrl, scenario.start, scenario.targets, correct=correct,
                k=scenario.k if mode.takes_k else None, terrain=scenario.terrain)
    out = _out_folder(args.out)
    settings = getattr(plant, "settings", None)
    what = "the exact SLIP" if settings is None else f"the MuJoCo hopper ({settings.leg_mass:g} leg mass)"
    title = f"{scenario.name}: {mode.name} on {args.model}, flown by {what}, correction {args.correct}"
    try:
        fig = track_figure(Path(out) / "track.png", run, scenario.terrain, title)
    except OSError as e:
        raise _os_error(e, "write the figure") from None
    if args.json:
        print(json.dumps(dict(run.to_json(), scenario=scenario.name, mode=mode.name, model=args.model,
                              plant=args.plant or "exact", correction=args.correct)))
    else:
        st = run.error_stats(first=3)
        med = {f: st[f]["median"] for f in ("x", "y", "vx")}
        print(f"{scenario.name}: {len(run.strides)} of {len(scenario.targets)} strides, "
              f"{'completed' if run.completed else 'stopped: ' + run.statuses[-1]}; median miss from the "
              f"fourth step: x {med['x']:.2e} m, y {med['y']:.2e} m, vx {med['vx']:.2e} m/s; figure written to {fig}")
    return 0
