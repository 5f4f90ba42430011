"""The nonlocal law as its length vanishes: which discretisation of the fluidity gives back the local law.

As ξ = A d_g/√|μ − μ_qs| → 0 the granular-fluidity flow rule is the local law, g = g_loc. The local law's
plow renews its band (force events); the nonlocal plow, at every A and mesh run so far, does not. Is that
the length, or the way the fluidity is discretised? Each variant is the same plow (the paper's law on the
16-grain plate, φ0 = 0.63, fixed top, h = 0.1 d unless given, Δt = h/4, 6 d of drag), run with
fem_mesh_convergence.py's one(): the local law; the local law with its φ filtered over ℓ ≪ h and ℓ = h/2
(the softening seen through a vertex projection, no flow-rule length); the nonlocal law at A/100 with the
vertex fluidity (``fem.fluidity_element = "P1"``, the default) and with the discontinuous one ("P1DG"),
and the P1DG law as A grows back to the published 0.48. Measured per run, as in fem_rate_terms.py: the
force drops of at least ``DROP`` ρgWd² over the whole record, σ_F (each half) and ΔL over the second half,
the band width w/h and the dense share (fem_mesh_convergence.py's definitions). See docs/localisation.md
"The vertex fluidity's own width".

    nice python validation/fem_xi_limit.py [--quick] [--variants local p1-A/100 ...] [--jobs 2]
           [--reuse] [--replot]

--reuse takes each variant's run from the fem_mesh_convergence study json that holds it (the tag in
VARIANTS; its settings are checked against this study's). Writes docs/figures/fem_xi_limit.{json,md,png}
(--quick: fem_xi_limit_quick.*, three variants at h = 0.14 d, 16 steps).
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import numpy as np

import variant_runs  # validation/variant_runs.py, beside this script
from fem_mesh_convergence import event_spacings, half_window_sigma, one, oscillates

DROP = 0.1  # ρgWd², as in fem_rate_terms.py
START = 0.5  # d: the drop from the initial state's force is the start-up, not a renewal
PHI0, DISTANCE, DT_PER_H = 0.63, 6.0, 0.25
PLATE = {"plate.depth": 0.004096, "plate.speed": 0.009}  # 16 grains deep, the paper's Froude number
A_PUBLISHED = 0.48
XI_BAND_PUBLISHED = 0.11  # d: ξ in the band at A = 0.48 on this plate (docs/localisation.md); ξ ∝ A


class Variant(NamedTuple):
    label: str
    law: str              # fem_mesh_convergence's law: local | filtered | nonlocal
    overrides: dict       # scene values beyond the plate's
    tag: str              # the fem_mesh_convergence study that holds the run (--reuse)
    h: float = 0.1
    filter_length: float = 0.0
    distance: float = DISTANCE  # drag in d
    top: str = "fixed"    # fem.top
    plate: tuple = tuple(PLATE.items())  # the plate's scene values (() : paper-bulk's own 8 cm plate)


def _dg(A):
    return {"material.nonlocal_A": A, "fem.fluidity_element": "P1DG"}


VARIANTS = {
    "local-h0.14": Variant("local law", "local", {}, "A-local-levels", h=0.14),
    "local": Variant("local law", "local", {}, "A-local"),
    "local-h0.07": Variant("local law", "local", {}, "A-local-levels", h=0.07),
    "local-h0.05": Variant("local law", "local", {}, "A-local-h0.05", h=0.05),
    "filtered-0.001": Variant("local law, φ filtered over ℓ = 0.001 d", "filtered", {}, "A-filtered-0.001",
                              filter_length=0.001),
    "filtered-0.05": Variant("local law, φ filtered over ℓ = 0.05 d", "filtered", {}, "A-filtered-0.05",
                             filter_length=0.05),
    "p1-A/100": Variant("nonlocal, vertex fluidity, A/100", "nonlocal", {"material.nonlocal_A": 0.0048}, "A-0.0048"),
    **{f"p1-A/100-h{h:g}": Variant("nonlocal, vertex fluidity, A/100", "nonlocal",
                                   {"material.nonlocal_A": 0.0048}, "A-0.0048-fine", h=h) for h in (0.07, 0.05)},
    "p1-A": Variant("nonlocal, vertex fluidity, A = 0.48", "nonlocal", {"material.nonlocal_A": A_PUBLISHED}, "A-0.48"),
    "dg-A/100": Variant("nonlocal, P1-DG fluidity, A/100", "nonlocal", _dg(0.0048), "DG-A-0.0048"),
    "dg-A/100-h0.07": Variant("nonlocal, P1-DG fluidity, A/100", "nonlocal", _dg(0.0048), "DG-A-0.0048-h0.07", h=0.07),
    "dg-A/100-12d": Variant("nonlocal, P1-DG fluidity, A/100, 12 d", "nonlocal", _dg(0.0048), "DG-A-0.0048-12d",
                            distance=12.0),
    "dg-A/30-12d": Variant("nonlocal, P1-DG fluidity, A/30, 12 d", "nonlocal", _dg(0.016), "DG-A-0.016-12d",
                           distance=12.0),
    "dg-A/10": Variant("nonlocal, P1-DG fluidity, A/10", "nonlocal", _dg(0.048), "DG-A-0.048"),
    "dg-A/10-12d": Variant("nonlocal, P1-DG fluidity, A/10, 12 d", "nonlocal", _dg(0.048), "DG-A-0.048-12d",
                           distance=12.0),
    # refined at a fixed A (the h = 0.05 d level of DG-A-0.048-fine was stopped: not run to the end)
    "dg-A/10-h0.07": Variant("nonlocal, P1-DG fluidity, A/10", "nonlocal", _dg(0.048), "DG-A-0.048-fine", h=0.07),
    "dg-A/3": Variant("nonlocal, P1-DG fluidity, A/3", "nonlocal", _dg(0.16), "DG-A-0.16"),
    "dg-A": Variant("nonlocal, P1-DG fluidity, A = 0.48", "nonlocal", _dg(A_PUBLISHED), "DG-A-0.48"),
}


# the first 6 d of the 12 d runs (the same run, stopped earlier: the quick mode's P1-DG variant)
SIX_D_PREFIXES = ("dg-A/100", "dg-A/10")


def xi_band(v):
    """ξ in the band (d), scaled from the published A's measured value; 0 for the local law."""
    return XI_BAND_PUBLISHED * v.overrides.get("material.nonlocal_A", A_PUBLISHED) / A_PUBLISHED if v.law == "nonlocal" else 0.0


def run_variant(name, quick, variants=VARIANTS):
    v = variants[name]
    h = 0.14 if quick else v.h
    max_steps, initial_outer = (16, 4) if quick else (0, None)
    row = one("paper-bulk", PHI0, h, v.law, v.filter_length, v.distance, DT_PER_H * h, max_steps, initial_outer,
              v.top, {**dict(v.plate), **v.overrides})
    row["variant"] = name
    return row


def reused(name, variants=VARIANTS):
    """The variant's run from its fem_mesh_convergence study, after checking that it was run as this study runs."""
    v = variants[name]
    want = {"scene": "paper-bulk", "top": v.top, "distance_d": v.distance, "dt_per_h": DT_PER_H,
            "overrides": variant_runs.as_floats({**dict(v.plate), **v.overrides})}
    return variant_runs.reused(name, v.tag, want, lambda r: (r["phi0"] == PHI0 and r["h"] == v.h and r["law"] == v.law
                                                           and abs(r["filter_length"] - v.filter_length) < 1e-12),
                               f"{v.law} run at φ0 = {PHI0}, h = {v.h}")


def markdown(rows, meta, variants=VARIANTS, subject="The plow as the flow rule's length vanishes",
             length=("ξ_band/h", xi_band, f"ξ_band: ξ in the band, scaled from its value at A = {A_PUBLISHED} "
                                         f"({XI_BAND_PUBLISHED} d).")):
    """The study's table; ``length``: the heading, the length (d) per variant and the note that defines it, for
    the column beside h."""
    L = [f"{subject} ({meta['mode']} mode, `{meta['command']}`): the paper's law on "
         f"the 16-grain plate, φ0 = {PHI0}, fixed top, Δt = {DT_PER_H:g} h, {DISTANCE:g} d unless the variant says "
         f"otherwise. {length[2]} Drops: falls of the force by ≥ {DROP:g} "
         f"ρgWd² after the start-up (x > {START:g} d); ⟨F⟩, σ_F (each half), ΔL, w and the dense share over the second half. Forces in "
         "ρgWd², lengths in d.", "",
         f"| variant | h/d | {length[0]} | w/h | renewals: drops at x/d (mean size) | ⟨F⟩ | σ_F (halves) | ΔL | dense share [min, max] | CPU s |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v, e = variants[r["variant"]], r["events"]
        dl = (f"{r['delta_L_d']:.2f} ({', '.join(f'{g:.2f}' for g in event_spacings(r))})" if oscillates(r)
              else f"steady ({r['n_crossings']} crossings)")
        ds = r.get("dense_share")
        share = f"{ds[0]:.3f} [{ds[1]:.3f}, {ds[2]:.3f}]" if ds else "—"
        later = [(x, z) for x, z in zip(e["drops_x"], e["drops_size"]) if x > START]
        renewals = (", ".join(f"{x:.2f}" for x, _ in later) + f" ({np.mean([z for _, z in later]):.2f})") if later else "none"
        L.append(f"| {v.label} | {r['h']:g} | {length[1](v) / r['h']:.3g} | {r['band_width'] / r['h']:.2f} | "
                 f"{renewals} | {r['F_mean']:.3f} | {r['sigma_F']:.4f} "
                 f"({', '.join(f'{s:.4f}' for s in half_window_sigma(r)) or '—'}) | {dl} | {share} | {r['cpu_s']:.0f} |")
    return "\n".join(L + variant_runs.reuse_footer(rows)) + "\n"


def figure(rows, meta, path, variants=VARIANTS, subject="the flow rule as its length vanishes"):
    plt, fig, a = variant_runs.records_figure(rows, lambda r: variants[r["variant"]].label + f", h = {r['h']:g} d",
                                              DROP, 1.2, (13, 7), 1.6)
    for k, r in enumerate(rows):
        a.plot(r["band_width"] / r["h"], max(r["sigma_F"], 1e-5), "o", color=f"C{k % 10}", ms=7)
        a.annotate(r["variant"], (r["band_width"] / r["h"], max(r["sigma_F"], 1e-5)), textcoords="offset points",
                   xytext=(6, 3 - 9 * (k % 2)), fontsize=7)
    a.set_yscale("log")
    a.set_xlabel("band width in elements, w/h")
    a.set_ylabel("σ_F (second half) / ρgWd²")
    a.set_title("(b) the events and the band's width in elements")
    fig.suptitle(f"FEM plow, paper's law, φ0 = {PHI0}, Δt = h/4 (the 16-grain plate unless labelled): {subject}")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def study_main(script, doc, quick_help, variants, quick_names, subject, argv=None):
    """The command line of a study of this plow over other ``variants`` (fem_inertia.py, fem_heap.py): this
    study's run, reuse check, table and figure, over those variants, titled by ``subject``."""
    variant_runs.main(script, doc, quick_help, variants, quick_names, partial(run_variant, variants=variants),
                      partial(reused, variants=variants),
                      partial(markdown, variants=variants, subject=subject[0].upper() + subject[1:]),
                      partial(figure, variants=variants, subject=subject), DROP,
                      extra_meta=lambda a: {"dt_per_h": DT_PER_H}, argv=argv)


def main(argv=None):
    variant_runs.main(__file__, __doc__, "the local law and the nonlocal law at A/100 (vertex and P1-DG fluidity), "
                      "h = 0.14 d, 16 steps", VARIANTS, ["local", "p1-A/100", "dg-A/100"], run_variant, reused,
                      markdown, figure, DROP, extra_meta=lambda a: {"dt_per_h": DT_PER_H}, argv=argv,
                      default_names=[n for n in VARIANTS if n not in SIX_D_PREFIXES])


if __name__ == "__main__":
    main()
