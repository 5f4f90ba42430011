"""Run a validation study's independent runs side by side: worker processes of one thread each.

The machines these studies run on have two cores; one FEM run keeps one busy (its BLAS and PARDISO
threads add little at these sizes), so two one-thread workers halve a study's wall time. Used by
fem_mesh_convergence.py, fem_power_budget.py, fem_transition.py and the variant studies (``--jobs N``).
On Linux a worker ends with the study that started it, so a study stopped with ``kill`` leaves no run behind.
On a terminal a study shows a progress bar over its runs, which the runs advance step by step (:func:`reporting`):
a study of two 90-minute runs is otherwise silent until the first ends.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import queue
import signal
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from csplow.progress import progress_bar

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


_sink = None  # where report() sends a run's progress: the study's bar (its own process) or a queue to it (a worker)


def report(fraction):
    """From inside a run: ``fraction`` more of the run is done; advances the study's progress bar (nothing where
    the study shows none)."""
    if _sink is not None:
        _sink(fraction)


class reporting:
    """``on_step`` for csplow.fem.run that also reports each step's share of the run's plate travel
    ``distance_d`` (in d, as ``Step.x``) to the study's progress bar; the wrapped ``on_step``'s checkpoint
    state (``checkpoint_state``/``restore``, csplow.fem.run) is handed through."""

    def __init__(self, on_step, distance_d):
        self.on_step, self.distance_d, self.last = on_step, distance_d, 0.0
        if hasattr(on_step, "checkpoint_state"):
            self.checkpoint_state, self.restore = self._checkpoint_state, self._restore

    def __call__(self, step):
        self.on_step(step)
        report(max(step.x - self.last, 0.0) / self.distance_d)
        self.last = step.x

    def _checkpoint_state(self):
        return {"last": self.last, "on_step": self.on_step.checkpoint_state()}

    def _restore(self, value):
        self.last = value["last"]
        report(self.last / self.distance_d)
        self.on_step.restore(value["on_step"])


def _worker(parent, progress_queue):
    """Worker initializer: dies with the study (:func:`_die_with_parent`), reports progress into its queue."""
    global _sink
    _die_with_parent(parent)
    if progress_queue is not None:
        _sink = progress_queue.put


def _die_with_parent(parent):
    """In each worker: on Linux the kernel sends the worker SIGTERM when the study's process dies, so that
    a study stopped with ``kill`` (which the pool cannot catch) does not leave its runs computing for an hour."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            return
    if os.getppid() != parent:  # the study died before the line above took effect
        os._exit(1)


def completed(func, args, jobs, desc="runs", progress=None):
    """Yield ``(index, func(*args[index]))`` as each run finishes: in order with ``jobs`` <= 1 (in this
    process), else from ``jobs`` spawned one-thread workers, started in the order given. ``progress``: a bar
    over the runs (None: only on a terminal), advanced within each run by its :func:`report` calls."""
    global _sink
    bar = progress_bar(len(args), desc, enabled=progress, unit="run")
    shown = not bar.disable

    def show(n):  # a run's reports add up to about 1; the count of finished runs is exact
        bar.n = min(n, len(args))
        bar.refresh()

    def advance(amount):
        show(bar.n + amount)

    try:
        if jobs <= 1:
            _sink = advance if shown else None
            for k, arg in enumerate(args):
                result = func(*arg)
                show(max(bar.n, k + 1))
                yield k, result
            return
        for var in THREAD_VARS:
            os.environ[var] = "1"  # read by the spawned workers' BLAS and PARDISO when they load
        ctx = mp.get_context("spawn")
        progress_queue = ctx.Queue() if shown else None
        with ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_worker,
                                 initargs=(os.getpid(), progress_queue)) as pool:
            futs = {pool.submit(func, *arg): k for k, arg in enumerate(args)}
            pending, done = set(futs), 0
            while pending:
                ready, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                if progress_queue is not None:
                    advance(_drained(progress_queue))
                for fut in ready:
                    done += 1
                    show(max(bar.n, done))
                    yield futs[fut], fut.result()
    finally:
        _sink = None
        bar.close()


def _drained(progress_queue):
    """The sum of the workers' reports waiting in the queue."""
    moved = 0.0
    while True:
        try:
            moved += progress_queue.get_nowait()
        except queue.Empty:
            return moved
