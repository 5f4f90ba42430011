"""Run a validation study's independent runs side by side: worker processes of one thread each.

The machines these studies run on have two cores; one FEM run keeps one busy (its BLAS and PARDISO
threads add little at these sizes), so two one-thread workers halve a study's wall time. Used by
fem_mesh_convergence.py, fem_power_budget.py and fem_transition.py (``--jobs N``).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


def completed(func, args, jobs):
    """Yield ``(index, func(*args[index]))`` as each run finishes: in order with ``jobs`` <= 1 (in this
    process), else from ``jobs`` spawned one-thread workers, started in the order given."""
    if jobs <= 1:
        for k, arg in enumerate(args):
            yield k, func(*arg)
        return
    for var in THREAD_VARS:
        os.environ[var] = "1"  # read by the spawned workers' BLAS and PARDISO when they load
    with ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn")) as pool:
        futs = {pool.submit(func, *arg): k for k, arg in enumerate(args)}
        for fut in as_completed(futs):
            yield futs[fut], fut.result()
