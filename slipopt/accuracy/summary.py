"""Summaries and the per-sample table of a study's results."""

from __future__ import annotations

import gzip
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic_write import atomic_path
from ..layouts import APEX, VELOCITY
from .run import StudyResult
from .study import AXES, RANDOM_CELLS

__all__ = ["summarize", "write_summary", "write_table", "stats", "bins_of"]


def stats(x) -> dict:
    """``count``, ``mean``, ``std``, ``max`` of the finite entries of ``x``."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"count": 0, "mean": None, "std": None, "max": None}
    return {"count": int(x.size), "mean": float(x.mean()), "std": float(x.std()),
            "max": float(x.max())}


def bins_of(result: StudyResult, axis: str) -> list[tuple[float, float]]:
    """Bins of ``axis``: the study's edges if given, else one bin per grid value (a random
    study: ``RANDOM_CELLS`` equal bins over its box)."""
    st = result.study
    lo, hi = st.box(axis)
    if axis in st.bins or (st.random and lo != hi):
        e = st.bins[axis] if axis in st.bins else np.linspace(lo, hi, RANDOM_CELLS + 1)
        return [(float(a), float(b)) for a, b in zip(e[:-1], e[1:], strict=True)]
    vals = np.unique(st.axes[axis])
    return [(float(v), float(v)) for v in vals]


def _in_bin(x, lo, hi, last):
    if lo == hi:
        return np.isclose(x, lo, rtol=0, atol=1e-12)
    return (x >= lo) & ((x <= hi) if last else (x < hi))


def summarize(result: StudyResult) -> dict:
    """The study's ``summary.json`` content (see docs/accuracy.md)."""
    st = result.study
    v = result.valid
    out: dict[str, Any] = {"study": st.name, "description": st.description, "samples": int(st.size),
           "valid": int(v.sum()), "neutral": st.neutral, "params": st.params.as_dict(),
           "validity": {"min_apex_height": st.min_apex_height,
                        "max_compression": st.max_compression},
           "frame": "PE_ap: apex position measured from the stance toe (x - x_toe, y - y_ground)"}
    if st.random:
        out["sampling"] = {"kind": st.sampling, "count": st.count, "seed": st.seed}
        out["box"] = {a: st.axes[a].tolist() for a in AXES}
    else:
        out["grid"] = {a: st.axes[a].tolist() for a in AXES}
    out["methods"] = {}
    if st.thesis:
        out["thesis"] = dict(st.thesis)
    axes = ["rel_angle", "k_ratio"] + [a for a in st.bins if a not in ("rel_angle", "k_ratio")]
    for m in st.methods:
        a, lo = result.pe_ap[m], result.pe_lov[m]
        entry = {"pe_ap": stats(a[v]), "pe_lov": stats(lo[v]),
                 "invalid_predictions": int((v & ~result.predictions[m]["valid"]).sum()),
                 "method": st.method_of(m), "options": st.method_options(m)}
        for ax in axes:
            x = result.samples[ax]
            rows = []
            bl = bins_of(result, ax)
            for j, (b0, b1) in enumerate(bl):
                sel = v & _in_bin(x, b0, b1, j == len(bl) - 1)
                rows.append({"lo": b0, "hi": b1, "pe_ap": stats(a[sel]), "pe_lov": stats(lo[sel])})
            entry[f"by_{ax}"] = rows
        out["methods"][m] = entry
    return out


def write_summary(result: StudyResult, path) -> dict:
    path = Path(path)
    s = summarize(result)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(s, indent=1) + "\n")
    return s


def _prefixed(prefix: str, apex, v_lo) -> dict:
    """Columns ``PREFIX_x, _y, _vx`` of apex rows and ``PREFIX_vx_lo, _vy_lo`` of liftoff
    velocities."""
    cols = {f"{prefix}_{f}": apex[:, i] for i, f in enumerate(APEX.fields)}
    cols.update({f"{prefix}_{f}_lo": v_lo[:, i] for i, f in enumerate(VELOCITY.fields)})
    return cols


#: gzip level of the per-sample table: level 1 writes it about 5 times faster than level 9
#: for a file about 9 % larger (Table 3.2)
TABLE_COMPRESSION = 1


def write_table(result: StudyResult, path) -> list[str]:
    """One row per sample (inputs, validity, exact and per-method predictions and errors), as
    gzip-compressed CSV (``TABLE_COMPRESSION``); returns the column names."""
    s, ex = result.samples, result.exact
    cols = {a: s[a] for a in AXES}
    cols.update(theta_neutral=s["theta_neutral"], theta_td=s["theta_td"],
                valid=result.valid.astype(float), exact_status=ex["status"].astype(float))
    cols.update(_prefixed("exact", ex["apex"], ex["v_lo"]))
    cols.update(x_toe=ex["x_toe"], compression=ex["compression"])
    for m in result.study.methods:
        p = result.predictions[m]
        cols.update(_prefixed(m, p["apex"], p["v_lo"]))
        cols.update({f"{m}_valid": p["valid"].astype(float), f"{m}_pe_ap": result.pe_ap[m],
                     f"{m}_pe_lov": result.pe_lov[m]})
    names = list(cols)
    table = np.column_stack([np.asarray(c, dtype=float) for c in cols.values()])
    with atomic_path(path) as tmp, gzip.open(tmp, "wt", compresslevel=TABLE_COMPRESSION) as f:
        f.write(",".join(names) + "\n")
        np.savetxt(f, table, delimiter=",", fmt="%.10g")
    return names
