"""What every model returns: the common result of running a scene.

Each model sub-package (``csplow.wedge``, ``csplow.fem``, ``csplow.dem``) exposes
``run(scene, out_dir=None, progress=False) -> RunResult``. The model fills the force record and
whatever else it has (θ, η, ΔA/A_P, fields written into ``out_dir``) and its ``cost``; the common
analysis (:mod:`csplow.analysis`) turns the record into the paper's quantities in ``summary``, and
:mod:`csplow.output` writes ``forces.csv``, ``summary.json`` and the figures.

Conventions (SI throughout):
- ``t`` [s], ``x`` [m]: time and plate displacement from the start of the drag;
- ``F_x`` [N]: drag force on the plate, positive when it resists the motion, for the full plate
  width W (2D models multiply their per-width force by ``scene.plate.width``);
- ``F_z`` [N]: vertical force on the plate, positive upwards;
- ``theta_deg``: mean angle of the shear band (flow boundary) from the horizontal, or None;
- ``eta_m``: lab-frame position of the leading edge of the flowing region at half the plate depth,
  measured from the plate's starting position, or None (each model's own measure: the FEM resolves it inside
  the elements, docs/fem.md "The flow front η"; the DEM by 1 d_g bins, docs/dem.md);
- ``delta_A_over_AP``: the bed's cross-sectional area change after plowing over W d, or None.
A value a model cannot give is None (null in JSON), never 0.

``extra`` holds the model's own details; one key is read by the common analysis:
``extra["phi0_achieved"]``, the packing fraction a model that prepares its own bed (the DEM) actually
reached. The summary then reports it as ``phi0`` (the scene's value as ``phi0_requested``) and scales
forces with ρ = φ0 ρ_s of that packing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .scene import Scene


@dataclass
class RunResult:
    model: str
    scene: Scene
    t: np.ndarray
    x: np.ndarray
    F_x: np.ndarray
    F_z: np.ndarray
    theta_deg: np.ndarray | None = None
    eta_m: np.ndarray | None = None
    delta_A_over_AP: float | None = None
    cost: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        n = len(self.t)
        for name in ("x", "F_x", "F_z", "theta_deg", "eta_m"):
            arr = getattr(self, name)
            if arr is None:
                continue
            arr = np.asarray(arr, dtype=float)
            if arr.shape != (n,):
                raise ValueError(f"RunResult.{name} has shape {arr.shape}, expected ({n},) like t")
            setattr(self, name, arr)
        self.t = np.asarray(self.t, dtype=float)
