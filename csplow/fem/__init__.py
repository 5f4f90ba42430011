"""Continuum FEM of the plowed granular bed (plane strain, quasi-static, critical-state mu(I)).

``run(scene, out_dir=None, progress=False, on_step=None) -> RunResult``; the heavy parts (scikit-fem, PARDISO)
are imported on first use. See ``docs/fem.md``.
"""


def run(scene, out_dir=None, progress=False, on_step=None):
    """Run ``scene`` with the FEM; see :func:`csplow.fem.plow.run` (``on_step``: a per-step measurement)."""
    from .plow import run as _run

    return _run(scene, out_dir=out_dir, progress=progress, on_step=on_step)


__all__ = ["run"]
