"""Does the continuum keep a band pinned in the material once it has one? The paper's band, given to it.

In the paper's cycle (Gravish et al. 2010, Fig. 5) a band is cut at the plate tip, dilates to the critical
state and then stays fixed in the material while the plate advances, so that its angle θ grows and the
force rises along the μ(φc) curve, until a new band through the dense bed is cheaper. Every plow run of
docs/localisation.md starts from a uniform bed and leaves it to the continuum to form its band; none forms
one that stays put. Here the first half of the cycle is given instead: the bed at φ0 with a straight band
of critical-state material (φ = φc, ``fem.seed_band_angle``, ``fem.seed_band_width``) from the tip to the
surface, the state just after a renewal. If the continuum's band stayed in that weak material, its surface
end would stay put while its lower end goes with the tip: θ would climb the dotted curves of the figure,
the flow front at half depth would move at about v/2 in the lab (the wedge's pivoting band) or stand still
(the paper's η), and the force would rise along F(θ; μ(φc)). If the band instead stays with the plate, the
front is carried along with it (u_η = v), θ keeps its value and the seeded material is carried up through
the band and away.

Each variant is fem_xi_limit.py's plow (the paper's law on the 16-grain plate, φ0 = 0.63, fixed top,
h = 0.1 d unless given, Δt = h/4, 6 d) with the band seeded at θ0 = 30°, 43° or 55° (w = 0.3 d, also
0.5 d, the resolved band's own width), for the nonlocal law with ξ resolved (A = 0.48; also on h = 0.07 d
and under the moving top's d/4 heap) and for the local law (also on h = 0.07 d); the uniform bed of each
law beside them.
Measured per run, beside fem_xi_limit.py's columns: θ at the start and over the last d; what the flow front
at half depth, resolved inside the elements (η̃, fem_transition.py), does over the first d and over the
whole record (its stationary fraction, the paper's measure, and the shares of time it is carried with the
plate or moves like the wedge's pivoting band); the dense share of the shear work at x = 0 (how much of it
the seeded band takes); and the relaxation distance x_relax after which the force stays within 1 % of its
mean over the last d (None where it never does: the local law's events). See docs/localisation.md "The paper's band, given".

    nice python validation/fem_seeded_band.py [--quick] [--variants ...] [--jobs 2] [--replot]

Writes docs/figures/fem_seeded_band.{json,md,png} (--quick: fem_seeded_band_quick.*, the nonlocal law's
uniform bed and its 30° seed at h = 0.14 d, 16 steps). The runs are this study's own (no fem_mesh_convergence
study holds them, so --reuse has nothing to take).
"""

from __future__ import annotations

import numpy as np

import fem_xi_limit as xl
import variant_runs  # validation/variant_runs.py, beside this script
from fem_heap import VARIANTS as HEAP
from fem_heap import heap_cap
from fem_mesh_convergence import oscillates
from fem_transition import front_measures
from fem_xi_limit import A_PUBLISHED, DROP, PHI0, START, Variant

SETTLED = 0.01  # the force is settled once it stays within this fraction of its mean over the last d
LAST = 1.0      # d: the end of the record that θ_end and the settled force are taken over
EARLY = 1.0     # d: the start of the record, where a seeded band fixed in the material would show


def _seed(angle, width=0.3):
    return {"fem.seed_band_angle": angle, "fem.seed_band_width": width}


NONLOCAL = {"material.nonlocal_A": A_PUBLISHED}
VARIANTS = {
    "nonlocal-uniform": xl.VARIANTS["p1-A"],
    **{f"nonlocal-seed{a}": Variant(f"nonlocal, A = 0.48, band seeded at {a}°", "nonlocal", {**NONLOCAL, **_seed(a)},
                                    f"seed-nonlocal-{a}") for a in (30, 43, 55)},
    "nonlocal-seed30-w0.5": Variant("nonlocal, A = 0.48, band seeded at 30°, w = 0.5 d", "nonlocal",
                                    {**NONLOCAL, **_seed(30, 0.5)}, "seed-nonlocal-30-w0.5"),
    "nonlocal-uniform-h0.07": xl.VARIANTS["p1-A"]._replace(tag="seed-nonlocal-none-h0.07", h=0.07),
    "nonlocal-seed30-h0.07": Variant("nonlocal, A = 0.48, band seeded at 30°", "nonlocal", {**NONLOCAL, **_seed(30)},
                                     "seed-nonlocal-30-h0.07", h=0.07),
    "nonlocal-seed30-heap": Variant("nonlocal, A = 0.48, band seeded at 30°, heap to d/4", "nonlocal",
                                    {**NONLOCAL, **_seed(30), **heap_cap(0.25)}, "seed-nonlocal-30-heap", top="moving"),
    "nonlocal-heap": HEAP["nonlocal-cap-d/4"],
    "local-uniform": xl.VARIANTS["local"],
    "local-seed30": Variant("local law, band seeded at 30°", "local", _seed(30), "seed-local-30"),
    "local-seed55": Variant("local law, band seeded at 55°", "local", _seed(55), "seed-local-55"),
    "local-uniform-h0.07": xl.VARIANTS["local-h0.07"],
    "local-seed30-h0.07": Variant("local law, band seeded at 30°", "local", _seed(30), "seed-local-30-h0.07", h=0.07),
}


def settled_from(x, F, last=LAST, tol=SETTLED):
    """The plate travel after which F stays within ``tol`` of its mean over the record's last ``last`` d
    (None if it is outside that band somewhere in the last d itself, i.e. never settles).

    >>> x = np.linspace(0.0, 6.0, 61)
    >>> settled_from(x, np.where(x < 2.0, 1.5, 1.0))
    2.0
    >>> settled_from(x, 1.0 + 0.1 * np.sin(3 * x)) is None
    True
    """
    x, F = np.asarray(x), np.asarray(F)
    end = x >= x[-1] - last
    ref = F[end].mean()
    off = np.abs(F - ref) > tol * abs(ref)
    if off[end].any():
        return None
    return float(x[np.nonzero(off)[0][-1] + 1]) if off.any() else float(x[0])


def seed_measures(row):
    """θ at the start and over the last d, the relaxation distance, and what the resolved flow front η̃
    does over the first ``EARLY`` d and over the whole record (fem_transition.front_measures: its
    stationary fraction, the shares of time it is carried with the plate or moves like the wedge's band
    pivoting about a fixed surface end), from the per-step record (which variant_runs.finish drops)."""
    x, th = np.asarray(row["x_d"]), np.asarray(row["theta_deg"], float)
    end = x >= x[-1] - LAST
    eta = row["eta_resolved_d"]
    for key, keep in (("front_early", x <= EARLY + 1e-9), ("front_all", np.ones(x.size, bool))):
        m = front_measures({"x_d": x[keep].tolist(), "window_d": 0.0,
                            "eta_resolved_d": [e for e, k in zip(eta, keep) if k]})
        row[key] = {k: m[k] for k in ("stationary_fraction_resolved", "co_moving_share", "pivot_like_share",
                                      "eta_resolved_valid_fraction")}
    row["theta_start"] = float(th[0])
    row["theta_end"] = [float(np.nanmin(th[end])), float(np.nanmax(th[end]))]
    row["x_relax"] = settled_from(x, row["F"])
    keep = slice(None, None, max(1, x.size // 120))
    row["theta_record"] = {"x_d": x[keep].tolist(), "theta_deg": th[keep].tolist()}
    return row


def run_variant(name, quick):
    return seed_measures(xl.run_variant(name, quick, variants=VARIANTS))


def markdown(rows, meta):
    L = [f"The paper's band, given to the continuum ({meta['mode']} mode, `{meta['command']}`): the paper's law on the "
         f"16-grain plate, φ0 = {PHI0}, Δt = {xl.DT_PER_H:g} h, {xl.DISTANCE:g} d, fixed top unless the variant "
         "says otherwise; the band seeded as φ = φc, from the tip to the surface at θ0. θ: the band angle (fit of the flow "
         f"front); θ_end over the last {LAST:g} d. η̃: the flow front at half depth resolved inside the elements "
         "(fem_transition.py); stationary: the fraction of the time it stays fixed in the material (the paper's measure, "
         f"|dη̃/dt| ≤ 0.05 v); over the first {EARLY:g} d also the shares of time it is carried with the plate "
         "(|u_η/v − 1| ≤ 0.1) and moves like the wedge's band pivoting about its fixed surface end (0.3 ≤ u_η/v ≤ 0.7). "
         "Dense share: the part of the shear work done in material denser than (φ0 + φc)/2 (1 − it: in the seeded band). Settled from: the plate travel after which the force stays "
         f"within {100 * SETTLED:g} % of its mean over the last {LAST:g} d. Drops: falls of ≥ {DROP:g} ρgWd² after "
         f"x = {START:g} d. Forces in ρgWd², lengths in d.", "",
         "| variant | h/d | θ(0) | θ_end | stationary η̃ (first d / all) | first d: co-moving / pivot-like | dense share "
         "at x = 0 | F(0) | settled from x/d | renewals: drops at x/d | ⟨F⟩ (2nd half) | σ_F | ΔL | CPU s |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v, e = VARIANTS[r["variant"]], r["events"]
        later = [x for x in e["drops_x"] if x > START]
        xr, fe, fa = r["x_relax"], r["front_early"], r["front_all"]
        stationary = f"{_share(fe['stationary_fraction_resolved'])} / {_share(fa['stationary_fraction_resolved'])}"
        moving = f"{_share(fe['co_moving_share'])} / {_share(fe['pivot_like_share'])}"
        settled = "never" if xr is None else f"{xr:.2f}"
        dl = f"{r['delta_L_d']:.2f}" if oscillates(r) else "steady"
        th0, th1 = r["theta_end"]
        L.append(f"| {v.label} | {r['h']:g} | {r['theta_start']:.1f}° | {th0:.1f}–{th1:.1f}° | {stationary} | "
                 f"{moving} | {_share(r['dense_share_start'])} | {r['F'][0]:.3f} | {settled} | {', '.join(f'{x:.2f}' for x in later) or 'none'} | "
                 f"{r['F_mean']:.3f} | {r['sigma_F']:.4f} | {dl} | {r['cpu_s']:.0f} |")
    return "\n".join(L) + "\n"


def _share(v):
    return "—" if v is None else f"{v:.2f}"


def figure(rows, meta, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(13, 6.5))
    pinned = sorted({VARIANTS[r["variant"]].overrides.get("fem.seed_band_angle", 0.0) for r in rows} - {0.0})
    x_end = max(r["x_d"][-1] for r in rows)
    for th0 in pinned:  # a band fixed in the material: its surface end comes 1 d nearer per d, the tip end stays
        cot = 1.0 / np.tan(np.radians(th0))
        x = np.linspace(0.0, min(cot, x_end), 60)
        ax[1].plot(x, np.degrees(np.arctan2(1.0, cot - x)), ":", color="0.4", lw=1.5)
        ax[1].annotate(f"{th0:g}°, fixed", (x[12], np.degrees(np.arctan2(1.0, cot - x[12]))), fontsize=7,
                       color="0.3", textcoords="offset points", xytext=(4, -8))
    for k, r in enumerate(rows):
        c, ls = f"C{k % 10}", "-" if VARIANTS[r["variant"]].law == "nonlocal" else "--"
        label = VARIANTS[r["variant"]].label + (f", h = {r['h']:g} d" if r["h"] != 0.1 else "")
        ax[0].plot(r["x_d"], r["F"], ls, color=c, lw=1.0, label=label)
        th = r["theta_record"]
        ax[1].plot(th["x_d"], th["theta_deg"], ls, color=c, lw=1.0)
    ax[0].set_xlabel("plate travel x / d")
    ax[0].set_ylabel("F_x / ρgWd²")
    ax[0].set_title("(a) the plate force")
    fig.legend(*ax[0].get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=8, frameon=False)
    ax[1].set_xlabel("plate travel x / d")
    ax[1].set_ylabel("band angle θ (°)")
    ax[1].set_ylim(20, 90)
    ax[1].set_title("(b) θ of the flow front; dotted: a seeded band fixed in the material")
    fig.suptitle(f"FEM plow, paper's law, φ0 = {PHI0}, 16-grain plate: a critical-state band seeded at the tip (solid: "
                 "nonlocal, dashed: local)")
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    fig.savefig(path, dpi=150)
    plt.close(fig)


def reused(name):
    raise variant_runs.Refused(f"--reuse: {name} is this study's own run (no fem_mesh_convergence study holds it); "
                               "run it without --reuse")


def main(argv=None):
    variant_runs.main(__file__, __doc__, "the nonlocal law's uniform bed and its 30° seed, h = 0.14 d, 16 steps",
                      VARIANTS, ["nonlocal-uniform", "nonlocal-seed30"], run_variant, reused, markdown, figure, DROP,
                      extra_meta=lambda a: {"dt_per_h": xl.DT_PER_H}, argv=argv)


if __name__ == "__main__":
    main()
