"""Running a study: neutral angles, exact ground truth (cached, resumable), maps, errors.

Ground truth is computed in chunks of ``study.chunk`` samples by ``slipopt.step_batch``; each
chunk is written to ``OUT/truth/NNNNN.npz`` atomically (temporary file, then rename), so an
interrupted run resumes at the first missing chunk and a finished run is never recomputed. The
neutral angles are cached the same way (``OUT/neutral/``). Chunks run in this process, in
``workers`` local processes, or on a Dask cluster (``scheduler``, needs ``dask.distributed``);
every path computes the same numbers, chunk by chunk (``slipopt.runner``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic_write import atomic_path, remove_stale
from ..cache_files import load_arrays, save_arrays
from ..exact.batch import step_batch
from ..exact.neutral import neutral_angle_batch
from ..layouts import APEX, BODY, CONTROL, EVENT, VELOCITY
from ..maps.batch import apex_map_batch
from ..quantities import Params
from ..results import STATUS_CODE, Status
from ..runner import Runner, progress_bar
from ..terminal import on_terminal
from .metrics import pe_ap, pe_lov
from .study import LEG_AXES, NO_NEUTRAL, STATE_AXES, Study

__all__ = ["StudyResult", "run_study", "study_inputs", "truth_chunk", "neutral_chunk", "check_size", "MAX_SAMPLES",
           "BYTES_PER_SAMPLE"]

_OK = STATUS_CODE[Status.OK]
#: combos per neutral-angle chunk
NEUTRAL_CHUNK = 4000
#: the largest study run without ``force`` (20 times Table 3.2)
MAX_SAMPLES = 5_000_000
#: peak memory of a run per sample [bytes]: 314 MB for table3_2 (258,570 samples), measured
BYTES_PER_SAMPLE = 1300


def _available_memory() -> int | None:
    """Memory the machine can still give [bytes] (Linux's MemAvailable), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_size(study: Study, force: bool = False) -> None:
    """``ValueError`` if ``study`` has more than ``MAX_SAMPLES`` samples or would need more
    memory than the machine has free, unless ``force``."""
    if force:
        return
    need = study.size * BYTES_PER_SAMPLE
    free = _available_memory()
    if study.size > MAX_SAMPLES:
        raise ValueError(f"study {study.name!r} has {study.size:,} samples, more than the limit of "
                         f"{MAX_SAMPLES:,} (about {need / 2**30:.1f} GiB); --force runs it anyway")
    if free is not None and need > free:
        raise ValueError(f"study {study.name!r} needs about {need / 2**30:.1f} GiB and the machine "
                         f"has {free / 2**30:.1f} GiB free; --force runs it anyway")
#: the liftoff velocity inside an event row, and inside a body state
_V_EVENT, _V_BODY = EVENT.offset(VELOCITY, "vx"), BODY.offset(VELOCITY, "vx")


@dataclass
class StudyResult:
    """Everything a study produced; arrays have one entry (row) per sample.

    ``samples``: the axes plus ``theta_neutral`` and ``theta_td``; ``valid``: the thesis's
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
    # legs at l0 are the studies written before the leg axes, whose caches stay good
    axes = {k: v.tolist() for k, v in study.axes.items()
            if not (k in LEG_AXES and v.tolist() == [study.params.l0])}
    d = {"axes": axes, "neutral": study.neutral, "params": study.params.as_dict(),
         "chunk": study.chunk}
    if study.random:
        d.update(sampling=study.sampling, count=study.count, seed=study.seed)
        if study.log:
            d.update(log=list(study.log))
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def _open_cache(out, study: Study) -> Path | None:
    """The cache folder ``out`` made ready for ``study``; ``ValueError`` if it holds another
    study's run."""
    if out is None:
        return None
    out = Path(out)
    for sub in ("truth", "neutral"):
        (out / sub).mkdir(parents=True, exist_ok=True)
        remove_stale(out / sub)
    meta = out / "study.json"
    fp = _fingerprint(study)
    if meta.exists():
        try:
            old = json.loads(meta.read_text()).get("fingerprint")
        except (ValueError, AttributeError):
            raise ValueError(f"{str(meta)!r} is not a study cache's record; use another --out") from None
        if old != fp:
            raise ValueError(f"{str(out)!r} holds a run of a different study grid "
                             f"(fingerprint {old}, now {fp}); use another --out")
    else:
        with atomic_path(meta) as tmp:
            tmp.write_text(json.dumps({"name": study.name, "fingerprint": fp}))
    return out


def neutral_chunk(params: dict, definition: str, y, vx, k_c, k_ratio) -> dict:
    """Neutral angles of one chunk of ``(apex_height, speed, k_c, k_ratio)`` combos."""
    th = neutral_angle_batch(y, vx, k_c, k_c * k_ratio, Params(**params), definition=definition)
    return {"theta": th}


def truth_chunk(params: dict, apex, control) -> dict:
    """Exact steps of one chunk: status, next apex, liftoff velocity, toe, bottom length."""
    br = step_batch(apex, control, Params(**params))
    return {"status": br.status, "apex": br.apex, "v_lo": br.liftoff[:, _V_EVENT],
            "x_toe": br.x_toe, "r_b": br.bottom[:, EVENT.r]}


def _run_chunks(runner, fn, n_chunks, args_of, store, folder, desc, progress, stop_after=None):
    """Compute chunk ``i`` as ``fn(*args_of(i))`` unless ``folder`` holds it already, and hand
    every chunk's result to ``store(i, result)``; fresh results are written to ``folder``
    (atomically) before ``store`` sees them. ``args_of(i)`` is ``None`` for a chunk with nothing
    to compute (an empty result). After ``stop_after`` fresh chunks, ``KeyboardInterrupt``."""
    jobs = []
    for i in range(n_chunks):
        f = folder / f"{i:05d}.npz" if folder is not None else None
        cached = load_arrays(f, "study chunk") if f is not None else None
        if cached is not None:
            store(i, cached)
            continue
        args = args_of(i)
        if args is None:
            store(i, {})
            continue
        jobs.append((i, args))
    fresh = 0

    def keep(i, res):
        nonlocal fresh
        if folder is not None:
            save_arrays(folder / f"{i:05d}.npz", res)
        store(i, res)
        fresh += 1
        if stop_after is not None and fresh >= stop_after:
            raise KeyboardInterrupt(f"stopped after {stop_after} chunks")

    bar = progress_bar(len(jobs), desc, progress and bool(jobs))
    try:
        runner.run(fn, jobs, keep, bar.update if bar else (lambda k: None))
    finally:
        if bar:
            bar.close()


def _neutral_angles(study: Study, runner, cache, progress) -> np.ndarray:
    """The neutral angle of every combo of ``study.combos()`` (NaN where none was found)."""
    combos = study.combos()
    n_c = len(combos["apex_height"])
    theta = np.full(n_c, np.nan)

    def store(i, res):
        theta[i * NEUTRAL_CHUNK:(i + 1) * NEUTRAL_CHUNK] = res["theta"]

    def args_of(i):
        sl = slice(i * NEUTRAL_CHUNK, (i + 1) * NEUTRAL_CHUNK)
        return (study.params.as_dict(), study.neutral, *(combos[a][sl] for a in STATE_AXES))

    _run_chunks(runner, neutral_chunk, -(-n_c // NEUTRAL_CHUNK), args_of, store,
                cache / "neutral" if cache is not None else None,
                f"{study.name}: neutral angles", progress)
    return theta


def _inputs(study: Study, s: dict):
    """Apex and control rows of every sample, and the mask of those that can be simulated:
    a neutral angle was found, the touchdown angle lies in (-pi/2, pi/2) and the leg reaches
    the ground from the apex."""
    n = study.size
    apex = APEX.stack(x=np.zeros(n), y=s["apex_height"], vx=s["speed"])
    ctrl = CONTROL.stack(theta_td=s["theta_td"], r_td=s["r_td"] + np.zeros(n),
                         r_lo=s["r_lo"] + np.zeros(n), k_c=s["k_c"], k_d=s["k_c"] * s["k_ratio"])
    runnable = np.isfinite(s["theta_td"]) & (np.abs(s["theta_td"]) < np.pi / 2)
    runnable &= s["apex_height"] >= s["r_td"] * np.cos(np.where(runnable, s["theta_td"], 0.0))
    return apex, ctrl, runnable


def study_inputs(study: Study) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The apex rows (``APEX``), control rows (``CONTROL``) and the runnable mask of every
    sample of a study that draws its touchdown angles itself (``neutral = "none"``, as
    ``table_u``): its steps without running it, for benchmarks and tests."""
    if study.neutral != NO_NEUTRAL:
        raise ValueError(f"study {study.name!r} measures angles from a neutral angle "
                         f"({study.neutral!r}); its inputs come from run_study")
    s = study.samples()
    s["theta_td"] = s["rel_angle"]
    return _inputs(study, s)


def _ground_truth(study: Study, apex, ctrl, runnable, runner, cache, progress, stop_after):
    """The exact steps of every runnable sample (``truth_chunk``'s fields, NaN elsewhere)."""
    n, c = study.size, study.chunk
    truth = {"status": np.full(n, -1, dtype=int), "apex": np.full((n, APEX.size), np.nan),
             "v_lo": np.full((n, VELOCITY.size), np.nan), "x_toe": np.full(n, np.nan),
             "r_b": np.full(n, np.nan)}

    def store(i, res):
        idx = np.flatnonzero(runnable[i * c:(i + 1) * c]) + i * c
        for k, v in res.items():
            truth[k][idx] = v

    def args_of(i):
        sl = slice(i * c, (i + 1) * c)
        r = runnable[sl]
        return (study.params.as_dict(), apex[sl][r], ctrl[sl][r]) if r.any() else None

    _run_chunks(runner, truth_chunk, -(-n // c), args_of, store,
                cache / "truth" if cache is not None else None,
                f"{study.name}: exact steps", progress, stop_after)
    return truth


def _predictions(study: Study, apex, ctrl, runnable, exact, valid):
    """Every model's predictions and errors (NaN where invalid or not a valid sample)."""
    preds, e_ap, e_lov = {}, {}, {}
    safe_ctrl = ctrl.copy()
    safe_ctrl[~runnable, CONTROL.theta_td] = 0.0  # placeholder angle for samples never simulated
    for name in study.methods:
        mb = apex_map_batch(study.method_of(name), apex, safe_ctrl, study.params,
                            **study.method_options(name))
        ok = mb.valid & runnable
        preds[name] = {"apex": np.where(ok[:, None], mb.apex, np.nan),
                       "v_lo": np.where(ok[:, None], mb.liftoff[:, _V_BODY], np.nan), "valid": ok}
        e_ap[name] = np.where(valid, pe_ap(exact["apex"], preds[name]["apex"], exact["x_toe"]), np.nan)
        e_lov[name] = np.where(valid, pe_lov(exact["v_lo"], preds[name]["v_lo"]), np.nan)
    return preds, e_ap, e_lov


def run_study(study: Study, out: Path | str | None = None, workers: int = 1,
              scheduler: str | None = None, progress: bool | None = None,
              stop_after: int | None = None, runner: Runner | None = None) -> StudyResult:
    """Run ``study``; ground truth and neutral angles are cached under ``out`` when given.

    ``progress=None`` shows bars only on a terminal. ``stop_after`` stops (with
    ``KeyboardInterrupt``) after that many new truth chunks: for testing resumption.
    ``runner``: one already connected (``Runner(workers, scheduler)``), closed here.
    """
    if progress is None:
        progress = on_terminal()
    # the workers or the scheduler first: a scheduler that cannot be reached leaves no cache
    runner = runner or Runner(workers, scheduler)
    try:
        cache = _open_cache(out, study)
        s = study.samples()
        s["theta_neutral"] = (np.zeros(study.size) if study.neutral == NO_NEUTRAL else
                              _neutral_angles(study, runner, cache, progress)[study.combo_of_sample()])
        s["theta_td"] = s["theta_neutral"] + s["rel_angle"]
        apex, ctrl, runnable = _inputs(study, s)
        truth = _ground_truth(study, apex, ctrl, runnable, runner, cache, progress, stop_after)
    finally:
        runner.close()
    l0 = study.params.l0
    compression = (l0 - truth["r_b"]) / l0
    valid = ((truth["status"] == _OK) & (truth["apex"][:, APEX.y] >= study.min_apex_height)
             & (compression <= study.max_compression))
    exact = {"status": truth["status"], "apex": truth["apex"], "v_lo": truth["v_lo"],
             "x_toe": truth["x_toe"], "compression": compression}
    preds, e_ap, e_lov = _predictions(study, apex, ctrl, runnable, exact, valid)
    return StudyResult(study, s, valid, exact, preds, e_ap, e_lov)
