"""Where a batch of jobs runs (a study's chunks, the SLIP policies' templates): in this process,
in local worker processes, or on a Dask cluster.

Every path computes the same numbers, chunk by chunk; results are handed back in this process
as they land (``store``), so they can be written to the cache at once.
"""

from __future__ import annotations

import signal
import sys

__all__ = ["Runner", "progress_bar", "cores", "check_workers", "SCHEDULER_TIMEOUT", "MAX_WORKERS"]

#: how long to try to reach a Dask scheduler [s]
SCHEDULER_TIMEOUT = 5
#: the most local worker processes a run starts (each holds its own compiled kernels); more
#: machine than that is a Dask cluster's (``--scheduler``)
MAX_WORKERS = 64


def cores() -> int:
    """The local worker processes a build uses by default: one per core, at most
    ``MAX_WORKERS``."""
    import os

    return max(1, min(os.cpu_count() or 1, MAX_WORKERS))


def check_workers(workers: object) -> int:
    """``workers`` when it is a whole number from 1 to ``MAX_WORKERS``; ``ValueError`` otherwise."""
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers must be a whole number from 1 to {MAX_WORKERS}, got {workers!r}")
    return workers


def _ignore_sigint():
    """Workers leave Ctrl-C to the command, which stops them (no traceback from each)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Runner:
    """Runs chunk jobs here (``workers = 1``), in ``workers`` local processes, or on the Dask
    scheduler at ``scheduler``."""

    def __init__(self, workers: int, scheduler: str | None):
        self.workers, self.scheduler = check_workers(workers), scheduler
        self.client = None
        if scheduler:
            try:
                from dask.distributed import Client
            except ImportError:
                raise ValueError("--scheduler needs dask.distributed: pip install 'slipopt[dask]'") from None
            try:
                self.client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as e:
                raise ValueError(f"cannot reach the Dask scheduler at {scheduler!r} within "
                                 f"{SCHEDULER_TIMEOUT} s: {e}") from None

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
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor, as_completed

            # no more processes than jobs; the pool is shut down (its processes joined) on the
            # way out, whatever ends the run: no worker outlives it. Spawned, not forked: a
            # fork copies the locks the kernels' threads (jit) or a Dask client held, and the
            # worker waits on them forever
            from concurrent.futures.process import BrokenProcessPool

            # a spawned pool's locks are named semaphores that multiprocessing's resource
            # tracker unlinks when a Ctrl-C ends this process at once (cli.checks), and then
            # warns of on standard error, where the interrupt's one line is the contract; the
            # tracker takes its warning filters from these options when it starts
            quiet = "ignore:resource_tracker:UserWarning"
            if quiet not in sys.warnoptions:
                sys.warnoptions.append(quiet)
            with ProcessPoolExecutor(min(self.workers, len(jobs)), initializer=_ignore_sigint,
                                     mp_context=multiprocessing.get_context("spawn")) as ex:
                futs = {ex.submit(fn, *args): key for key, args in jobs}
                try:
                    for fut in as_completed(futs):
                        store(futs[fut], fut.result())
                        progress(1)
                except BrokenProcessPool:
                    raise RuntimeError(
                        "a worker process stopped before its job was done. Each worker imports the "
                        "main script again: in a script, put the code that builds under "
                        "`if __name__ == \"__main__\":`, or use one worker") from None
        else:
            for key, args in jobs:
                store(key, fn(*args))
                progress(1)

    def close(self):
        if self.client is not None:
            self.client.close()


def progress_bar(total, desc, enabled):
    """A tqdm bar on standard error, or ``None`` without tqdm."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc=desc, unit="chunk", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True)
