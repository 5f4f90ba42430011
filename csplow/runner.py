"""Run a scene with any model, behind one contract.

A model is a sub-package with ``run(scene, out_dir=None, progress=False) -> RunResult``. This
module picks it, runs it, measures what it cost, applies the common analysis and (when an output
folder is given) writes the common outputs. Models never import one another.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

from .errors import InputError
from .results import RunResult
from .scene import MODELS, Scene


def model_module(name: str):
    """The sub-package implementing model ``name`` (imported on first use: the FEM and DEM are heavy)."""
    if name not in MODELS:
        raise InputError(f"unknown model {name!r}; allowed: {', '.join(MODELS)}")
    try:
        module = importlib.import_module(f"csplow.{name}")
    except ImportError as exc:
        raise InputError(f"model {name!r} cannot be loaded in this installation: {exc}") from None
    if not hasattr(module, "run"):
        raise InputError(f"model {name!r} is not available yet in this version of csplow")
    return module


def run(scene: Scene, model: str | None = None, out_dir: str | Path | None = None,
        progress: bool | None = None) -> RunResult:
    """Run ``scene`` with ``model`` (default: the scene's own), analyse it, and write outputs.

    ``progress=None`` shows a progress bar only when stderr is a terminal.

    >>> from csplow import load_scene, run
    >>> r = run(load_scene("paper-bulk").with_values({"material.phi0": 0.59}))
    >>> r.summary["sigma_F_N"], r.summary["delta_L_m"] is None
    (0.0, True)
    """
    from . import analysis, output

    if model is not None and model != scene.model:
        scene = scene.with_values({"model": model})
    if progress is None:
        progress = sys.stderr.isatty()
    module = model_module(scene.model)
    out = Path(out_dir) if out_dir is not None else None
    made = out is not None and not out.exists()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    try:
        result = module.run(scene, out_dir=out, progress=progress)
    except InputError:
        # a model refuses a scene before writing anything: leave no empty folder behind either
        if made and not any(out.iterdir()):
            out.rmdir()
        raise
    result.cost.setdefault("cpu_seconds", time.process_time() - cpu0)
    result.cost.setdefault("wall_seconds", time.perf_counter() - wall0)
    result.summary = analysis.summarize(result)
    if out is not None:
        output.write_run(result, out)
    return result
