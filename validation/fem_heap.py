"""Does the free surface let the band renew? Its heap, with the time step refined with the mesh, and its strength.

The issue names a moving free surface first among what renewal might need. The fixed top (the default) lets
the lifted material leave the plane at once; the moving top (``fem.top = "moving"``, ALE) lets it pile up
into a heap, capped at ``bed.spill_height``, above which it leaves (docs/fem.md "Free surface"). The
moving top had been run with the local law only at the default Δt ≈ 0.1 d/v, which damps the local law's
events on its own (docs/localisation.md "Time-step convergence"), so its steady heap said nothing about
renewal. Here both tops are run at Δt = h/4, where the fixed-top events converge: the local law on
fem_xi_limit.py's 16-grain plate (φ0 = 0.63, h = 0.1 d, 6 d) with the heap capped at d/16, d/8 and d/4,
the local law on paper-bulk (the 8 cm plate, cap d/4) on three levels against its fixed top on the same
4.5 d domain, and the nonlocal law (A = 0.48, ξ resolved) under the d/4 heap; the 16-grain plate's d/4
heap also on h = 0.07 d. Whether a surface with
some strength would hold the band's surface end in place: the fixed top with the tension cut-off raised
to a floor (``fem.pressure_floor``; the yield stress uses max(p, floor ρ_s g d)) of one grain layer's
weight, φ d_g/d ≈ 0.0375, and of 0.1 (the largest allowed), for the nonlocal law, and of one layer for
the local law. Measured per run as in fem_xi_limit.py. See
docs/localisation.md "The free surface, with the time step refined".

    nice python validation/fem_heap.py [--quick] [--variants ...] [--jobs 2] [--reuse] [--replot]

--reuse takes each run from the fem_mesh_convergence study json that holds it (the tags below). Writes
docs/figures/fem_heap.{json,md,png} (--quick: fem_heap_quick.*, the local law with the fixed top and
under the d/4 heap at h = 0.14 d, 16 steps).
"""

from __future__ import annotations

import fem_xi_limit as xl
from fem_xi_limit import A_PUBLISHED, PLATE, Variant

LONG = {"fem.domain_length": 4.5}  # d: room for the heap ahead of the plate (dem-plow's domain)


def heap_cap(fraction):
    """The moving top's values for a heap capped at ``fraction`` of the 16-grain plate's depth."""
    return {**LONG, "bed.spill_height": fraction * PLATE["plate.depth"]}


VARIANTS = {
    "fixed": xl.VARIANTS["local"],
    **{f"cap-d/{k}": Variant(f"local law, heap to d/{k}", "local", heap_cap(1.0 / k), f"heap-local-cap{k}", top="moving")
       for k in (16, 8, 4)},
    "cap-d/4-h0.07": Variant("local law, heap to d/4", "local", heap_cap(0.25), "heap-local-cap4-h0.07", h=0.07,
                             top="moving"),
    "floor-layer": Variant("local law, surface strength of one grain layer", "local", {"fem.pressure_floor": 0.0375},
                           "floor-local-0.0375"),
    "nonlocal-fixed": xl.VARIANTS["p1-A"],
    "nonlocal-cap-d/4": Variant("nonlocal, A = 0.48, heap to d/4", "nonlocal",
                                {"material.nonlocal_A": A_PUBLISHED, **heap_cap(0.25)}, "heap-nonlocal-cap4", top="moving"),
    **{f"nonlocal-floor{F:g}": Variant(f"nonlocal, A = 0.48, surface strength {F:g} ρ_s g d", "nonlocal",
                                       {"material.nonlocal_A": A_PUBLISHED, "fem.pressure_floor": F},
                                       f"floor-nonlocal-{F:g}") for F in (0.0375, 0.1)},
    "bulk-fixed": Variant("paper-bulk, local law, fixed top", "local", LONG, "heap-bulk-fixed", plate=()),
    # paper-bulk's own spill height is d/4
    **{f"bulk-cap-d/4-h{h:g}": Variant("paper-bulk, local law, heap to d/4", "local", LONG,
                                       "moving-local" if h == 0.1 else "moving-local-levels", h=h, top="moving",
                                       plate=()) for h in (0.14, 0.1, 0.07)},
}


def main(argv=None):
    xl.study_main(__file__, __doc__, "the local law with the fixed top and under the d/4 heap, h = 0.14 d, 16 steps",
                  VARIANTS, ["fixed", "cap-d/4"], "the plow's free surface: its heap and its strength", argv)


if __name__ == "__main__":
    main()
