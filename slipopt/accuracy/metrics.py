"""The thesis's two error measures (section 3.2.2), in percent.

``PE_ap = 100 |(x_a, y_a) - (x_a^, y_a^)| / |(x_a, y_a)|`` with the apex position in the stance
toe's frame (eq. 2.7 puts the toe at the origin): ``x - x_toe`` and ``y - y_ground``.
``PE_lov = 100 |(vx_lo, vy_lo) - (vx_lo^, vy_lo^)| / |(vx_lo, vy_lo)|``.
"""

from __future__ import annotations

import numpy as np

from ..layouts import APEX

__all__ = ["pe_ap", "pe_lov"]


def pe_ap(apex_exact, apex_pred, x_toe, y_ground=0.0) -> np.ndarray:
    """PE_ap [%] for rows of apex states (``APEX`` layout); NaN where a prediction is NaN."""
    apex_exact, apex_pred = np.atleast_2d(apex_exact), np.atleast_2d(apex_pred)
    x_toe = np.asarray(x_toe, dtype=float)

    def toe_frame(a):
        return np.column_stack([a[:, APEX.x] - x_toe, a[:, APEX.y] - y_ground])

    t, p = toe_frame(apex_exact), toe_frame(apex_pred)
    return 100 * np.linalg.norm(t - p, axis=1) / np.linalg.norm(t, axis=1)


def pe_lov(v_exact, v_pred) -> np.ndarray:
    """PE_lov [%] for rows of liftoff velocities (``VELOCITY`` layout: ``vx, vy``)."""
    v_exact, v_pred = np.atleast_2d(v_exact), np.atleast_2d(v_pred)
    return 100 * np.linalg.norm(v_exact - v_pred, axis=1) / np.linalg.norm(v_exact, axis=1)
