"""Apex return map of the exact SLIP over a grid of touchdown angles and stiffnesses.

Runs 40 x 30 exact steps in one ``step_batch`` call and writes ``apex_return_map.png``:
next apex height and speed over (theta_td, k), with the neutral angles drawn on top.

    python examples/apex_return_map.py [--out apex_return_map.png]
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from slipopt import neutral_angle_batch, step_batch
from slipopt.layouts import APEX, CONTROL


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="apex_return_map.png")
    args = ap.parse_args()
    y0, vx0 = 1.25, 3.0
    thetas = np.linspace(0.0, 0.5, 40)
    ks = np.linspace(200, 1000, 30)
    T, K = np.meshgrid(thetas, ks)
    n = T.size
    ctrl = CONTROL.stack(theta_td=T.ravel(), r_td=np.ones(n), r_lo=np.ones(n), k_c=K.ravel(),
                         k_d=K.ravel())
    res = step_batch(APEX.stack(x=np.zeros(n), y=np.full(n, y0), vx=np.full(n, vx0)), ctrl,
                     clearance=0.0)
    neutral = neutral_angle_batch(np.full(ks.size, y0), np.full(ks.size, vx0), ks)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, col, label in ((axes[0], APEX.y, "next apex height y [m]"),
                           (axes[1], APEX.vx, "next apex speed vx [m/s]")):
        z = res.apex[:, col].reshape(T.shape)
        cs = ax.contourf(T, K, z, 20)
        fig.colorbar(cs, ax=ax, label=label)
        ax.plot(neutral, ks, "w--", label="neutral angle")
        ax.set_xlabel("theta_td [rad]")
        ax.legend(loc="upper right")
    axes[0].set_ylabel("k [N/m]")
    fig.suptitle(f"exact SLIP, apex y = {y0} m, vx = {vx0} m/s ({n} steps; {int(res.ok.sum())} ok)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
