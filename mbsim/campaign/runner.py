"""Running a campaign's runs on an executor, into its folder; resuming one.

Any :class:`concurrent.futures.Executor` runs the runs: the default is a local
process pool (:func:`local_pool`) whose workers are forked from this process (so
they start with mbsim imported; from a fork server when this process runs other
threads), warm the compiled kernels once with a short run of the campaign, and stay
alive for every later run and campaign of this process;
:class:`SerialExecutor` runs them here, one after the other; :func:`dask_executor`
runs them on a Dask cluster (``pip install "mbsim[cluster]"``). Each run's result
comes back to this process, which alone writes the folder, so the workers need no
shared file system. At most ``in_flight`` runs are submitted at a time: the
memory of this process does not grow with the number of runs.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from mbsim.campaign.campaign import Campaign
from mbsim.campaign.folder import CampaignFolder
from mbsim.campaign.one_run import run_one, simulation_of
from mbsim.errors import CampaignError

__all__ = ["SerialExecutor", "dask_executor", "local_pool", "run_campaign"]

_POOLS: dict[int, ProcessPoolExecutor] = {}


class SerialExecutor(Executor):
    """Runs each submitted call at once, in this process (for debugging, and as the
    reference the other executors are compared to)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed over to the caller of result()
            future.set_exception(exc)
        return future


def _warm_up(campaign: Campaign) -> None:
    """Worker initializer: load the compiled kernels the runs use, by building run 0
    and running it for one tick. A failure is left for run 0 itself to record."""
    try:
        _, setup = campaign.setup(0)
        sim = simulation_of(setup, campaign.name)
        sim.run(min(t.period for t in sim.tasks))
    except Exception:  # noqa: S110  run 0 records this failure with its traceback
        pass


def local_pool(workers: int | None = None, campaign: Campaign | None = None) -> Executor:
    """The process pool of ``workers`` processes (default: the cores), created once per
    process and kept: later campaigns reuse its warm workers. ``campaign`` warms new
    workers (see the module docstring)."""
    workers = workers or os.cpu_count() or 1
    if type(workers) is not int or workers < 1:
        raise CampaignError(f"workers must be an integer >= 1, got {workers!r}")
    pool = _POOLS.get(workers)
    if pool is not None and getattr(pool, "_broken", False):  # a worker died: start anew
        pool.shutdown(wait=False, cancel_futures=True)
        pool = None
    if pool is None:
        # Forking copies this process's threads' locks in whatever state they are: fork
        # only while this process runs one thread (then the workers start at once, with
        # mbsim imported); else a fork server, whose workers import the build function's
        # module by name.
        methods = multiprocessing.get_all_start_methods()
        method = ("fork" if "fork" in methods and threading.active_count() == 1 else
                  "forkserver" if "forkserver" in methods else "spawn")
        context = multiprocessing.get_context(method)
        if method == "forkserver":
            context.set_forkserver_preload(["mbsim.campaign"])
        warm = None if campaign is None else functools.partial(_warm_up, campaign)
        pool = ProcessPoolExecutor(workers, mp_context=context, initializer=warm)
        pool.submit(int).result()  # start the workers now, before any thread of ours
        _POOLS[workers] = pool
    return pool


def dask_executor(address: str | None = None, **cluster: Any) -> Executor:
    """An executor on a Dask cluster: the scheduler at ``address`` (``"tcp://host:8786"``),
    or a new ``LocalCluster(**cluster)`` when None. The campaign runs the same on both;
    its workers need mbsim installed. Needs ``pip install "mbsim[cluster]"``."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ImportError('the Dask executor needs Dask: pip install "mbsim[cluster]"') from None
    client = Client(address) if address is not None else Client(LocalCluster(**cluster))
    return client.get_executor()


def run_campaign(campaign: Campaign, out: str | Path, *, executor: Executor | None = None,
                 workers: int | None = None, resume: bool = False,
                 progress: bool | None = None, in_flight: int | None = None,
                 figures: bool = True, manifest_extra: dict[str, Any] | None = None
                 ) -> CampaignFolder:
    """Run ``campaign`` into the folder ``out``; returns the folder.

    Args:
        executor: Where the runs run; None: :func:`local_pool` of ``workers``.
        workers: Processes of the default pool (default: the cores).
        resume: Continue the campaign in ``out`` (its definition must be this one):
            only the runs not done are run. Without it ``out`` must hold no campaign.
        progress: Show a progress bar; None: when standard error is a terminal.
        in_flight: Runs submitted at a time (default: twice the workers of the default
            pool, 256 on another executor, 1 on a SerialExecutor).
        figures: Write the summary figures (:mod:`mbsim.campaign.figures`).
        manifest_extra: More plain data for the manifest (the command line stores the
            scenario it ran, to resume it).
    """
    folder = CampaignFolder(out)
    if resume:
        folder.check(campaign)
    else:
        folder.create(campaign, manifest_extra)
    done = folder.done()
    todo = iter([i for i in range(campaign.runs) if i not in done])
    if executor is None:
        executor = local_pool(workers, campaign)
        in_flight = in_flight or 2 * (workers or os.cpu_count() or 1)
    elif in_flight is None:
        in_flight = 1 if isinstance(executor, SerialExecutor) else 256
    bar = _progress_bar(progress, campaign.runs, len(done))
    pending: dict[Future, int] = {}
    try:
        while True:
            for i in todo:
                pending[executor.submit(run_one, campaign, i)] = i
                if len(pending) >= in_flight:
                    break
            if not pending:
                break
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                pending.pop(future)
                folder.write_run(future.result())
                if bar is not None:
                    bar.update(1)
    finally:
        for future in pending:
            future.cancel()
        if bar is not None:
            bar.close()
    folder.write_summary(campaign.runs)
    if figures:
        from mbsim.campaign.figures import write_figures

        write_figures(folder, campaign)
    return folder


def _progress_bar(progress: bool | None, total: int, initial: int) -> Any:
    if not (progress if progress is not None else sys.stderr.isatty()):
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", desc="campaign")
