"""A length in the softening, not in the flow rule: does the local law's band get a width and keep renewing?

The local law renews its band (force events) but draws it one element wide; the nonlocal flow rule gives it a
width and never renews. A third way gives the length to the softening alone and keeps the local, sharp-yield
flow rule: the strength μ_eff sees a filtered packing. The plain Helmholtz filter (``fem.filter_weight`` m = 1)
regularises softening only partly, since the softening zone can still shrink to the elements (Jirásek &
Rolshoven 2003); Vermeer & Brinkgreve's (1994) over-nonlocal variable, μ_eff(m φ̄ + (1 − m) φ) with m > 1,
spreads it over ~ ℓ √(m − 1) (csplow.fem.plow.HelmholtzFilter). Each variant is fem_xi_limit.py's
plow (the paper's law on the 16-grain plate, φ0 = 0.63, fixed top, Δt = h/4, 6 d) with converged solves
(tolerance 5·10⁻⁴, Anderson acceleration m = 5: on this band plain ALG2 cycles above 10⁻³): the local law, the
plain filter over ℓ = 0.1 d, and the over-nonlocal one at m = 2 with tan ψ seeing φ̄ or the transported φ
itself (``fem.filter_dilatancy = "local"``, the softening variable evolving locally, as in Vermeer & Brinkgreve),
the latter on four levels, at ℓ = 0.02 and 0.05 d, and at m = 3. Measured per run as in
fem_xi_limit.py. See docs/localisation.md "A length in the softening only".

    nice python validation/fem_overnonlocal.py [--quick] [--variants ...] [--jobs 2] [--reuse] [--replot]

--reuse takes each run from the fem_mesh_convergence study json that holds it (the tags below). Writes
docs/figures/fem_overnonlocal.{json,md,png} (--quick: fem_overnonlocal_quick.*, the local law and the
over-nonlocal one at h = 0.14 d, 16 steps).
"""

from __future__ import annotations

import fem_xi_limit as xl
from fem_xi_limit import Variant

ELL = 0.1  # d: the filter's length, one element of the coarsest level run here
CONVERGED = {"fem.tolerance": 5e-4, "fem.anderson": 5, "fem.max_iterations": 20000}


def _weight(m, dilatancy="filtered"):
    return {**CONVERGED, "fem.filter_weight": m, **({"fem.filter_dilatancy": dilatancy} if dilatancy != "filtered" else {})}


def _onl(ell, m, h=0.1, tag=None):
    """The over-nonlocal strength with the local dilatancy (the softening variable evolving locally)."""
    return Variant(f"over-nonlocal, ℓ = {ell:g} d, m = {m:g}, local dilatancy", "filtered", _weight(m, "local"),
                   tag or f"onl-m{m:g}-local-l{ell:g}", h=h, filter_length=ell)


VARIANTS = {
    "local": Variant("local law", "local", CONVERGED, "onl-local"),
    "m1": Variant(f"φ filtered over ℓ = {ELL:g} d (m = 1)", "filtered", CONVERGED, "onl-m1", filter_length=ELL),
    "m2": Variant(f"over-nonlocal, ℓ = {ELL:g} d, m = 2, filtered dilatancy", "filtered", _weight(2.0), "onl-m2",
                  filter_length=ELL),
    "m2-local": _onl(ELL, 2.0, tag="onl-m2-local"),
    **{f"m2-local-h{h:g}": _onl(ELL, 2.0, h, "onl-m2-local-levels") for h in (0.07, 0.05, 0.035)},
    **{f"m2-local-l{ell:g}": _onl(ell, 2.0) for ell in (0.02, 0.05)},
    "m3-local": _onl(ELL, 3.0),
}


def main(argv=None):
    xl.study_main(__file__, __doc__, "the local law and the over-nonlocal one (m = 2), h = 0.14 d, 16 steps",
                  VARIANTS, ["local", "m2-local"], "a length in the softening only", argv)


if __name__ == "__main__":
    main()
