"""Test-session setup shared by tests/ and the doctests in csplow/.

The suite runs on pytest-xdist workers, one per core (``-n auto`` in pyproject.toml). Each worker
keeps its BLAS and PARDISO to one thread, so that two workers on two cores do not each start a
thread per core and slow each other down; the DEM's own ``threads`` option is left as it is. This
has to happen before numpy or pypardiso is first imported, hence here, at the root.
"""

import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")
