"""A length in the strength, not in the flow rule: does the local law's band get a width and keep renewing?

The local law renews its band (force events) but draws it one element wide; the nonlocal flow rule gives it a
width and never renews. A third way gives the length to the strength alone and keeps the local, sharp-yield
flow rule: the strength μ_eff sees a filtered packing. The plain Helmholtz filter (``fem.filter_weight`` m = 1)
regularises softening only partly, since the softening zone can still shrink to the elements (Jirásek &
Rolshoven 2003); Vermeer & Brinkgreve's (1994) over-nonlocal variable, μ_eff(m φ̄ + (1 − m) φ) with m > 1,
spreads it over ~ ℓ √(m − 1) (csplow.fem.plow.HelmholtzFilter). Each variant is fem_xi_limit.py's
plow (the paper's law on the 16-grain plate, φ0 = 0.63, fixed top, Δt = h/4, 6 d) with converged solves
(tolerance 5·10⁻⁴, Anderson acceleration m = 5: on this band plain ALG2 cycles above 10⁻³): the local law, the
plain filter over ℓ = 0.1 d, and the over-nonlocal one at m = 2 with tan ψ seeing φ̄ or the transported φ
itself (``fem.filter_dilatancy = "local"``, the softening variable evolving locally, as in Vermeer & Brinkgreve),
the latter on five levels (h = 0.1 … 0.025 d; the finest over 4 d), at ℓ = 0.02 d, at ℓ = 0.05 d on four levels, and at m = 3. Measured per run as in
fem_xi_limit.py. See docs/localisation.md "A length in the strength only: the over-nonlocal packing".

    nice python validation/fem_overnonlocal.py [--quick] [--variants ...] [--jobs 2] [--reuse] [--replot]

--reuse takes each run from the fem_mesh_convergence study json that holds it (the tags below). Writes
docs/figures/fem_overnonlocal.{json,md,png} (--quick: fem_overnonlocal_quick.*, the local law and the
over-nonlocal one at h = 0.14 d, 16 steps).
"""

from __future__ import annotations

from functools import partial

import numpy as np

import fem_xi_limit as xl
import variant_runs  # validation/variant_runs.py, beside this script
from fem_xi_limit import Variant

ELL = 0.1  # d: the filter's length, one element of the coarsest level run here
CONVERGED = {"fem.tolerance": 5e-4, "fem.anderson": 5, "fem.max_iterations": 20000}


def _weight(m, dilatancy="filtered"):
    return {**CONVERGED, "fem.filter_weight": m, **({"fem.filter_dilatancy": dilatancy} if dilatancy != "filtered" else {})}


def _onl(ell, m, h=0.1, tag=None, distance=xl.DISTANCE):
    """The over-nonlocal strength with the local dilatancy (the softening variable evolving locally)."""
    return Variant(f"over-nonlocal, ℓ = {ell:g} d, m = {m:g}, local dilatancy" + (
        f", {distance:g} d" if distance != xl.DISTANCE else ""), "filtered", _weight(m, "local"),
        tag or f"onl-m{m:g}-local-l{ell:g}", h=h, filter_length=ell, distance=distance)


VARIANTS = {
    "local": Variant("local law", "local", CONVERGED, "onl-local"),
    "m1": Variant(f"φ filtered over ℓ = {ELL:g} d (m = 1)", "filtered", CONVERGED, "onl-m1", filter_length=ELL),
    "m2": Variant(f"over-nonlocal, ℓ = {ELL:g} d, m = 2, filtered dilatancy", "filtered", _weight(2.0), "onl-m2",
                  filter_length=ELL),
    "m2-local": _onl(ELL, 2.0, tag="onl-m2-local"),
    **{f"m2-local-h{h:g}": _onl(ELL, 2.0, h, "onl-m2-local-levels") for h in (0.07, 0.05, 0.035)},
    # the fifth level, shortened to 4 d from its checkpoint at 1.5 d so that it ran within a session
    "m2-local-h0.025": _onl(ELL, 2.0, 0.025, "onl-m2-local-h0.025", distance=4.0),
    **{f"m2-local-l{ell:g}": _onl(ell, 2.0) for ell in (0.02, 0.05)},
    "m2-local-l0.05-h0.07": _onl(0.05, 2.0, 0.07, "onl-m2-local-l0.05-h0.07"),
    "m2-local-l0.05-h0.05": _onl(0.05, 2.0, 0.05, "onl-m2-local-l0.05-levels"),
    "m2-local-l0.05-h0.035": _onl(0.05, 2.0, 0.035, "onl-m2-local-l0.05-h0.035"),
    "m3-local": _onl(ELL, 3.0),
}


def figure(rows, meta, path):
    """(a) the force records; (b) the band width against h, per law and ℓ, open where the force fluctuates."""
    plt, fig, a = variant_runs.records_figure(rows, lambda r: VARIANTS[r["variant"]].label + f", h = {r['h']:g} d",
                                              xl.DROP, 1.2, (13, 7), 1.6)
    groups = {}  # one line per law (its settings, whatever the level and the drag), in the colour of its first record in (a)
    for k, r in enumerate(rows):
        v = VARIANTS[r["variant"]]
        key = (v.law, v.filter_length, tuple(sorted(v.overrides.items())))
        label = "local law" if v.law == "local" else v.label.replace(f", {v.distance:g} d", "")
        groups.setdefault(key, (k, label, []))[2].append(r)
    for k, label, rs in groups.values():
        rs = sorted(rs, key=lambda r: r["h"])
        a.plot([r["h"] for r in rs], [r["band_width"] for r in rs], "-", color=f"C{k % 10}", lw=1.0,
               label=label.replace("over-nonlocal, ", "").replace(", local dilatancy", ""))
        for r in rs:  # open: the force fluctuates (σ_F ≥ 0.01 ρgWd²), filled: steady
            a.plot(r["h"], r["band_width"], "o", color=f"C{k % 10}", mfc="white" if r["sigma_F"] >= 0.01 else f"C{k % 10}")
    hs = np.array([0.03, 0.11])
    a.plot(hs, 2.0 * hs, ":", color="grey", lw=0.8, label="w = 2 h")
    a.set_xlabel("h / d")
    a.set_ylabel("band width w / d (z = −d/2, second half)")
    a.set_xlim(0.0, 0.105)
    a.set_ylim(bottom=0.0)
    a.legend(fontsize=6.5, loc="lower left")
    a.set_title("(b) band width (open: σ_F ≥ 0.01 ρgWd²)")
    fig.suptitle(f"FEM plow, paper's law on the 16-grain plate, φ0 = {xl.PHI0}, Δt = h/4, converged solves: "
                 "a length in the strength only")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None):
    variant_runs.main(__file__, __doc__, "the local law and the over-nonlocal one (m = 2), h = 0.14 d, 16 steps",
                      VARIANTS, ["local", "m2-local"], partial(xl.run_variant, variants=VARIANTS),
                      partial(xl.reused, variants=VARIANTS),
                      partial(xl.markdown, variants=VARIANTS, subject="A length in the strength only",
                              length=("ℓ/h", lambda v: v.filter_length,
                                      "ℓ: the filter's length (0: the local law).")), figure,
                      xl.DROP, extra_meta=lambda a: {"dt_per_h": xl.DT_PER_H}, argv=argv)


if __name__ == "__main__":
    main()
