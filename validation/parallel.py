"""Run a validation study's independent runs side by side: worker processes of one thread each.

The machines these studies run on have two cores; one FEM run keeps one busy (its BLAS and PARDISO
threads add little at these sizes), so two one-thread workers halve a study's wall time. Used by
fem_mesh_convergence.py, fem_power_budget.py, fem_transition.py and the variant studies (``--jobs N``).
On Linux a worker ends with the study that started it, so a study stopped with ``kill`` leaves no run behind.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


def _die_with_parent(parent):
    """Worker initializer: on Linux the kernel sends the worker SIGTERM when the study's process dies, so that
    a study stopped with ``kill`` (which the pool cannot catch) does not leave its runs computing for an hour."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            return
    if os.getppid() != parent:  # the study died before the line above took effect
        os._exit(1)


def completed(func, args, jobs):
    """Yield ``(index, func(*args[index]))`` as each run finishes: in order with ``jobs`` <= 1 (in this
    process), else from ``jobs`` spawned one-thread workers, started in the order given."""
    if jobs <= 1:
        for k, arg in enumerate(args):
            yield k, func(*arg)
        return
    for var in THREAD_VARS:
        os.environ[var] = "1"  # read by the spawned workers' BLAS and PARDISO when they load
    with ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn"), initializer=_die_with_parent,
                             initargs=(os.getpid(),)) as pool:
        futs = {pool.submit(func, *arg): k for k, arg in enumerate(args)}
        for fut in as_completed(futs):
            yield futs[fut], fut.result()
