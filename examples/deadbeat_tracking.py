"""Reproduce the apex-sequence tracking of section 5.3 (Figs. 5.1 to 5.9) into docs/deadbeat/.

Every scenario of ``problems/deadbeat/`` is run with every mode (LLC, LSC, TPSC, free) on the
thesis's approximate map (``gravity_vs``), slipopt's best map (``momentum_vs``) and the exact
controller, the controls applied on the exact simulator (``slipopt.studies.tracking``). It
writes a figure per scenario, ``errors.png``, ``tracking.md`` and ``tracking.json``
(``slipopt.studies.figures``). About a minute on a 2-core machine::

    python examples/deadbeat_tracking.py [--out docs/deadbeat] [--scenarios stairs ...]
"""

from __future__ import annotations

import argparse
import time

from tqdm import tqdm

from slipopt.control.deadbeat import Deadbeat
from slipopt.control.modes import MODES
from slipopt.resources import names
from slipopt.studies.figures import write_tracking
from slipopt.studies.tracking import TRACKING_MODELS, Scenario, track

#: the order of the thesis's figures; any other shipped scenario follows
ORDER = ("symmetric", "speed_up", "slow_down", "height", "stairs")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/deadbeat", help="folder of the figures and tables")
    shipped = names("deadbeat")
    ap.add_argument("--scenarios", nargs="*",
                    default=[n for n in ORDER if n in shipped] + [n for n in shipped if n not in ORDER],
                    help="scenario names or files (default: every shipped scenario)")
    ap.add_argument("--modes", nargs="*", default=list(MODES), choices=list(MODES))
    ap.add_argument("--models", nargs="*", default=list(TRACKING_MODELS))
    args = ap.parse_args(argv)
    scenarios = [Scenario.load(s) for s in args.scenarios]
    t0 = time.perf_counter()
    controllers = {}
    runs = []
    jobs = [(sc, mode, model) for sc in scenarios for mode in args.modes for model in args.models]
    for sc, mode, model in tqdm(jobs, desc="tracking", unit="run"):
        key = (mode, model, sc.params)
        if key not in controllers:  # one controller per mode and model serves every scenario
            controllers[key] = Deadbeat(mode, model, sc.params)
        runs.append(track(sc, mode, model, controller=controllers[key]))
    for p in write_tracking(scenarios, runs, args.out):
        print(p)
    print(f"{len(runs)} runs, {sum(len(r.steps) for r in runs)} steps in "
          f"{time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
