"""Does the bed's inertia let the band renew? The one candidate ingredient of renewal that the quasi-static plow lacks.

The issue names inertia beside a moving free surface, an internal length and a pinned band. The quasi-static
FEM drops ρ Du/Dt; its size against the weight is Fr² = v²/(g d) = 0.002 on the paper's and the 16-grain
plate, so the estimate in docs/localisation.md ("Inertia") puts it at a few tenths of a percent of the
stress in the band. Here it is run: ``fem.inertia`` = 1 (the physical inertia: Fr² φ Du/Dt in the plow's
units, backward Euler in the plate frame with the convection lagged) and exaggerated 100 and 500 times
(Fr² = 0.2 and 1: a probe of what inertia would have to be, not a faster plate, whose I would change too),
on fem_xi_limit.py's scene (the paper's law on the 16-grain plate, φ0 = 0.63, fixed top, h = 0.1 d,
Δt = h/4, 6 d), with the local law (which renews) and the nonlocal law at the published A = 0.48 (whose
band is resolved there and steady). Measured per run as in fem_xi_limit.py. See docs/localisation.md
"Inertia, run".

    nice python validation/fem_inertia.py [--quick] [--variants ...] [--jobs 2] [--reuse] [--replot]

--reuse takes each run from the fem_mesh_convergence study json that holds it (the tags below). Writes
docs/figures/fem_inertia.{json,md,png} (--quick: fem_inertia_quick.*, the local law without and with the
physical inertia at h = 0.14 d, 16 steps).
"""

from __future__ import annotations

import fem_xi_limit as xl
from fem_xi_limit import A_PUBLISHED, Variant


def _inertia(factor, A=None):
    return {"fem.inertia": factor, **({"material.nonlocal_A": A} if A is not None else {})}


VARIANTS = {
    "local": xl.VARIANTS["local"],
    **{f"local-inertia{k:g}": Variant(f"local law, inertia × {k:g}", "local", _inertia(k), f"inertia-local-{k:g}")
       for k in (1, 100)},
    "nonlocal": xl.VARIANTS["p1-A"],
    **{f"nonlocal-inertia{k:g}": Variant(f"nonlocal, vertex fluidity, A = 0.48, inertia × {k:g}", "nonlocal",
                                         _inertia(k, A_PUBLISHED), f"inertia-nonlocal-{k:g}") for k in (1, 100, 500)},
}


def main(argv=None):
    xl.study_main(__file__, __doc__, "the local law without and with the physical inertia, h = 0.14 d, 16 steps",
                  VARIANTS, ["local", "local-inertia1"], "the plow with the bed's inertia", argv)


if __name__ == "__main__":
    main()
