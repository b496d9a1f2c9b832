"""Running a study: neutral angles, exact ground truth (cached, resumable), maps, errors.

Ground truth is computed in chunks of ``study.chunk`` samples by ``slipopt.step_batch``; each
chunk is written to ``OUT/truth/NNNNN.npz`` atomically (temporary file, then rename), so an
interrupted run resumes at the first missing chunk and a finished run is never recomputed. The
neutral angles are cached the same way (``OUT/neutral/``). Chunks run in this process, in
``workers`` local processes, or on a Dask cluster (``scheduler``, needs ``dask.distributed``);
every path computes the same numbers, chunk by chunk.
"""

from __future__ import annotations

import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exact.batch import STATUSES, step_batch
from ..exact.neutral import neutral_angle_batch
from ..exact.results import Status
from ..maps import apex_map_batch
from ..model import Params
from .atomic import atomic_path
from .metrics import pe_ap, pe_lov
from .study import AXES, Study

__all__ = ["StudyResult", "run_study", "truth_chunk", "neutral_chunk"]

_OK = STATUSES.index(Status.OK)
#: combos per neutral-angle chunk
NEUTRAL_CHUNK = 4000


@dataclass
class StudyResult:
    """Everything a study produced; arrays have one entry (row) per sample.

    ``samples``: the grid axes plus ``theta_neutral`` and ``theta_td``; ``valid``: the thesis's
    filter on the exact step; ``exact``: ``status``, ``apex (n, 3)``, ``v_lo (n, 2)``,
    ``x_toe``, ``compression``; ``predictions[m]``: ``apex``, ``v_lo``, ``valid``;
    ``pe_ap[m]``, ``pe_lov[m]`` [%] (NaN where the map is invalid).
    """

    study: Study
    samples: dict
    valid: np.ndarray
    exact: dict
    predictions: dict
    pe_ap: dict
    pe_lov: dict


def _fingerprint(study: Study) -> str:
    d = {"axes": {k: v.tolist() for k, v in study.axes.items()}, "neutral": study.neutral,
         "params": study.params.as_dict(), "chunk": study.chunk}
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def _save_npz(path: Path, **arrays):
    """Write ``arrays`` to ``path`` atomically."""
    with atomic_path(path, ".npz") as tmp:
        np.savez(tmp, **arrays)


def neutral_chunk(params: dict, definition: str, y, vx, k_c, k_ratio) -> dict:
    """Neutral angles of one chunk of ``(apex_height, speed, k_c, k_ratio)`` combos."""
    th = neutral_angle_batch(y, vx, k_c, k_c * k_ratio, Params(**params), definition=definition)
    return {"theta": th}


def truth_chunk(params: dict, apex, control) -> dict:
    """Exact steps of one chunk: status, next apex, liftoff velocity, toe, bottom length."""
    br = step_batch(apex, control, Params(**params))
    return {"status": br.status, "apex": br.apex, "v_lo": br.liftoff[:, 3:5], "x_toe": br.x_toe,
            "r_b": br.bottom[:, 7]}


class _Runner:
    """Runs chunk jobs here, in local processes or on Dask, writing each result as it lands."""

    def __init__(self, workers: int, scheduler: str | None):
        self.workers, self.scheduler = workers, scheduler
        self.client = None
        if scheduler:
            try:
                from dask.distributed import Client
            except ImportError:
                raise ValueError("--scheduler needs dask.distributed: pip install 'slipopt[dask]'") from None
            self.client = Client(scheduler)

    def run(self, fn, jobs, store, progress):
        """``jobs``: list of ``(key, args)``; ``store(key, result)`` is called in this process."""
        if not jobs:
            return
        if self.client is not None:
            from dask.distributed import as_completed

            futs = {self.client.submit(fn, *args, pure=False): key for key, args in jobs}
            for fut in as_completed(futs):
                store(futs[fut], fut.result())
                progress(1)
        elif self.workers > 1:
            with ProcessPoolExecutor(self.workers) as ex:
                futs = {ex.submit(fn, *args): key for key, args in jobs}
                from concurrent.futures import as_completed

                for fut in as_completed(futs):
                    store(futs[fut], fut.result())
                    progress(1)
        else:
            for key, args in jobs:
                store(key, fn(*args))
                progress(1)

    def close(self):
        if self.client is not None:
            self.client.close()


def _bar(total, desc, enabled):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc=desc, unit="chunk", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True)


def _run_chunks(runner, fn, n_chunks, args_of, store, folder, desc, progress):
    """Compute chunk ``i`` as ``fn(*args_of(i))`` unless ``folder`` holds it already, and hand
    every chunk's result to ``store(i, result, fresh)``; fresh results are written to ``folder``
    (atomically) before ``store`` sees them. ``args_of(i)`` is ``None`` for a chunk with nothing
    to compute (an empty result)."""
    jobs = []
    for i in range(n_chunks):
        f = folder / f"{i:05d}.npz" if folder is not None else None
        if f is not None and f.exists():
            store(i, dict(np.load(f)))
            continue
        args = args_of(i)
        if args is None:
            store(i, {})
            continue
        jobs.append((i, args))

    def keep(i, res):
        if folder is not None:
            _save_npz(folder / f"{i:05d}.npz", **res)
        store(i, res, True)

    bar = _bar(len(jobs), desc, progress and bool(jobs))
    runner.run(fn, jobs, keep, bar.update if bar else (lambda k: None))
    if bar:
        bar.close()


def run_study(study: Study, out: Path | str | None = None, workers: int = 1,
              scheduler: str | None = None, progress: bool | None = None,
              stop_after: int | None = None) -> StudyResult:
    """Run ``study``; ground truth and neutral angles are cached under ``out`` when given.

    ``progress=None`` shows bars only on a terminal. ``stop_after`` stops (with
    ``KeyboardInterrupt``) after that many new truth chunks: for testing resumption.
    """
    if progress is None:
        progress = sys.stderr.isatty()
    out = Path(out) if out is not None else None
    if out is not None:
        for sub in ("truth", "neutral"):
            (out / sub).mkdir(parents=True, exist_ok=True)
        meta = out / "study.json"
        fp = _fingerprint(study)
        if meta.exists():
            old = json.loads(meta.read_text()).get("fingerprint")
            if old != fp:
                raise ValueError(f"{str(out)!r} holds a run of a different study grid "
                                 f"(fingerprint {old}, now {fp}); use another --out")
        else:
            meta.write_text(json.dumps({"name": study.name, "fingerprint": fp}))
    pdict = study.params.as_dict()
    runner = _Runner(workers, scheduler)
    try:
        combos = study.combos()
        n_c = len(combos["apex_height"])
        theta_n = np.full(n_c, np.nan)

        def store_neutral(i, res, fresh=False):
            theta_n[i * NEUTRAL_CHUNK:(i + 1) * NEUTRAL_CHUNK] = res["theta"]

        def neutral_args(i):
            sl = slice(i * NEUTRAL_CHUNK, (i + 1) * NEUTRAL_CHUNK)
            return (pdict, study.neutral, *(combos[a][sl] for a in AXES[:4]))

        _run_chunks(runner, neutral_chunk, -(-n_c // NEUTRAL_CHUNK), neutral_args, store_neutral,
                    out / "neutral" if out is not None else None,
                    f"{study.name}: neutral angles", progress)

        s = study.samples()
        n = study.size
        n_rel = len(study.axes["rel_angle"])
        s["theta_neutral"] = np.repeat(theta_n, n_rel)
        s["theta_td"] = s["theta_neutral"] + s["rel_angle"]
        l0 = study.params.l0
        apex = np.column_stack([np.zeros(n), s["apex_height"], s["speed"]])
        ctrl = np.column_stack([s["theta_td"], np.full(n, l0), np.full(n, l0), s["k_c"],
                                s["k_c"] * s["k_ratio"]])
        # samples whose neutral angle was not found, or whose touchdown angle leaves
        # (-pi/2, pi/2), are invalid and not simulated
        runnable = np.isfinite(s["theta_td"]) & (np.abs(s["theta_td"]) < np.pi / 2)
        runnable &= s["apex_height"] >= l0 * np.cos(np.where(runnable, s["theta_td"], 0.0))

        truth = {"status": np.full(n, -1, dtype=int), "apex": np.full((n, 3), np.nan),
                 "v_lo": np.full((n, 2), np.nan), "x_toe": np.full(n, np.nan),
                 "r_b": np.full(n, np.nan)}
        computed = [0]

        def store_truth(i, res, fresh=False):
            idx = np.flatnonzero(runnable[i * study.chunk:(i + 1) * study.chunk]) + i * study.chunk
            for k, v in res.items():
                truth[k][idx] = v
            computed[0] += fresh
            if stop_after is not None and computed[0] >= stop_after:
                raise KeyboardInterrupt(f"stopped after {stop_after} chunks")

        def truth_args(i):
            sl = slice(i * study.chunk, (i + 1) * study.chunk)
            r = runnable[sl]
            return (pdict, apex[sl][r], ctrl[sl][r]) if r.any() else None

        _run_chunks(runner, truth_chunk, -(-n // study.chunk), truth_args, store_truth,
                    out / "truth" if out is not None else None,
                    f"{study.name}: exact steps", progress)
    finally:
        runner.close()

    compression = (l0 - truth["r_b"]) / l0
    valid = ((truth["status"] == _OK) & (truth["apex"][:, 1] >= study.min_apex_height)
             & (compression <= study.max_compression))
    exact = {"status": truth["status"], "apex": truth["apex"], "v_lo": truth["v_lo"],
             "x_toe": truth["x_toe"], "compression": compression}
    preds, e_ap, e_lov = {}, {}, {}
    safe_ctrl = ctrl.copy()
    safe_ctrl[~runnable, 0] = 0.0  # placeholder angle for samples never simulated
    for name in study.methods:
        mb = apex_map_batch(study.method_of(name), apex, safe_ctrl, study.params,
                            **study.method_options(name))
        ok = mb.valid & runnable
        preds[name] = {"apex": np.where(ok[:, None], mb.apex, np.nan),
                       "v_lo": np.where(ok[:, None], mb.liftoff[:, 2:4], np.nan), "valid": ok}
        e_ap[name] = np.where(valid, pe_ap(exact["apex"], preds[name]["apex"], exact["x_toe"]), np.nan)
        e_lov[name] = np.where(valid, pe_lov(exact["v_lo"], preds[name]["v_lo"]), np.nan)
    return StudyResult(study, s, valid, exact, preds, e_ap, e_lov)
