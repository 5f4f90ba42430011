"""A csplow module as it was at an earlier git revision, for benchmarks that run it beside today's.

The module's source is read with ``git show`` and executed as a module of the package it belongs to, so
that its relative imports resolve to this csplow: nothing of the old code is copied into the repository.
"""

from __future__ import annotations

import importlib.util
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def module_at(rev: str, path: str, package: str):
    """The module ``path`` (e.g. "csplow/fem/alg2.py") at git revision ``rev``, run inside ``package``
    (e.g. "csplow.fem"). Raises SystemExit with one line where ``rev`` is not a revision that has it."""
    src = subprocess.run(["git", "show", f"{rev}:{path}"], cwd=ROOT, capture_output=True, text=True)
    if src.returncode != 0:
        raise SystemExit(f"error: --against {rev}: {src.stderr.strip() or 'not a revision'}")
    spec = importlib.util.spec_from_loader(f"{package}._at_{rev}", loader=None)
    mod = importlib.util.module_from_spec(spec)
    mod.__package__ = package
    # compiled from a file of its own (a temporary folder, never the repository): numba's njit(cache=True) needs a
    # source file to key its cache on, and tracebacks then show the old lines
    where = Path(tempfile.mkdtemp(prefix=f"csplow-{rev}-")) / Path(path).name
    where.write_text(src.stdout, encoding="utf-8")
    mod.__file__ = str(where)
    exec(compile(src.stdout, str(where), "exec"), mod.__dict__)
    return mod
