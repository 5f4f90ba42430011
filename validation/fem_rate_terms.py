"""What the local law's force events need: the plow with the law's rate terms changed one at a time.

The local law is μ_eff = μ(I) + K (φ − φ_eq(I)) with φ_eq(I) = φc − a I, and tan ψ = K (φ − φ_eq(I)).
Its rate terms are μ(I) − μ_s (slope (μ_2 − μ_s)/I_0 at small I), the rate strengthening K a I in μ_eff
and the over-dilation a I in tan ψ (a band sheared at I is driven to φc − a I, looser than critical).
``fem.rate_terms`` keeps one of the last two without the other. Each variant is the φ0 = 0.62 run of the
joint refinement (paper-bulk, local law, fixed top, h = 0.07 d, Δt = h/4, 8 d); a = 0 also over 16 d, at
h = 0.05 d and at φ0 = 0.63. Measured per run, over the whole record (the events are timed, not only sized): the force drops of at least ``DROP`` ρgWd²
(csplow.analysis.force_drops), the longest interval without one (the quiet phase; "≥" where it runs to
the end of the record), where the events resume after it, and their size and spacing from there on; and
σ_F, ΔL over the second half as in fem_mesh_convergence.py. See docs/localisation.md "What the local law's
events need".

    nice python validation/fem_rate_terms.py [--quick] [--variants scene a0 ...] [--jobs 2]
           [--reuse] [--replot]

--reuse takes each variant's run from the fem_mesh_convergence study json that holds it (the tag in
VARIANTS; its settings are checked against this study's), so that the table and figure need no new run.
Writes docs/figures/fem_rate_terms.{json,md,png} (--quick: fem_rate_terms_quick.*, two variants at
h = 0.14 d, 16 steps).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

from csplow import load_scene
from csplow.fem.law import RATE_TERMS

import variant_runs  # validation/variant_runs.py, beside this script
from fem_mesh_convergence import event_spacings, half_window_sigma, one, oscillates

FIG = Path(__file__).resolve().parents[1] / "docs" / "figures"
DROP = 0.1  # ρgWd²: the resumed events fall by 0.23-0.39, the quiet phase's wander by < 0.05

class Variant(NamedTuple):
    label: str
    overrides: dict       # scene values
    tag: str              # the fem_mesh_convergence study that holds the run (--reuse)
    distance: float = 8.0  # drag in d
    phi0: float = 0.62
    h: float = 0.07


A0 = {"material.phi_eq_slope": 0.0}
RATE_FREE = {**A0, "material.I0": 279.0}  # μ(I) − μ_s a thousandth: no rate term left
VARIANTS = {
    "scene": Variant("the scene's law (a = 0.2)", {}, "events-dt"),
    "a0.4": Variant("a doubled (0.4)", {"material.phi_eq_slope": 0.4}, "events-dt-a0.4"),
    "a0.1": Variant("a halved (0.1)", {"material.phi_eq_slope": 0.1}, "events-dt-a0.1"),
    "friction": Variant("K a I in μ_eff only (no over-dilation)", {"fem.rate_terms": "friction"},
                        "events-dt-rate-friction"),
    "dilatancy": Variant("over-dilation a I only (no K a I)", {"fem.rate_terms": "dilatancy"},
                         "events-dt-rate-dilatancy"),
    "dilatancy-a0.02": Variant("over-dilation only, a = 0.02",
                               {"fem.rate_terms": "dilatancy", "material.phi_eq_slope": 0.02},
                               "events-dt-rate-dilatancy-a0.02"),
    "a0-I0half": Variant("a = 0, μ(I)'s slope doubled (I_0/2)", {**A0, "material.I0": 0.1395}, "events-dt-a0-I0half"),
    "a0": Variant("a = 0 (μ(I) only)", A0, "events-dt-a0"),
    "a0-16d": Variant("a = 0, 16 d", {**A0, "bed.length": 1.5}, "events-dt-a0-16d", distance=16.0),
    "a0-h0.05": Variant("a = 0, h = 0.05 d", A0, "events-dt-a0-h0.05", h=0.05),
    **{f"rate-free-h{h:g}": Variant(f"no rate term, h = {h:g} d", RATE_FREE, "events-dt-rate-free-coarse", h=h)
       for h in (0.14, 0.1)},
    "rate-free": Variant("a = 0, I_0 × 1000 (no rate term)", RATE_FREE, "events-dt-rate-free"),
    "rate-free-h0.05": Variant("no rate term, h = 0.05 d", RATE_FREE, "events-dt-rate-free-h0.05", h=0.05),
    "scene-0.63": Variant("the scene's law, φ0 = 0.63", {}, "events-dt", phi0=0.63),
    "a0-0.63": Variant("a = 0, φ0 = 0.63", A0, "events-dt-a0-0.63", phi0=0.63),
    # the law with no rate term at φ0 = 0.63 on the four levels of the joint refinement: do its events converge?
    **{f"rate-free-0.63-h{h:g}": Variant(f"no rate term, φ0 = 0.63, h = {h:g} d", RATE_FREE,
                                         "events-dt-rate-free-0.63-levels", phi0=0.63, h=h) for h in (0.14, 0.1)},
    "rate-free-0.63": Variant("no rate term, φ0 = 0.63", RATE_FREE, "events-dt-rate-free-0.63", phi0=0.63),
    "rate-free-0.63-h0.05": Variant("no rate term, φ0 = 0.63, h = 0.05 d", RATE_FREE,
                                    "events-dt-rate-free-0.63-levels", phi0=0.63, h=0.05),
}
DT_PER_H = 0.25
DENSE = (0.62, 0.63)  # the φ0 of the joint refinement whose events the variants are read against


def rate_sensitivity(overrides):
    """(dμ_eff/dI at I → 0 for fixed φ, the slope a of φ_eq(I) in tan ψ) of a variant's law."""
    sc = load_scene("paper-bulk").with_values({"model": "fem", **overrides})
    m = sc.material
    in_mu, in_psi = RATE_TERMS[sc.fem.rate_terms]
    return ((m.mu_2 - m.mu_s) / m.I0 + (m.dilatancy_K * m.phi_eq_slope if in_mu else 0.0),
            m.phi_eq_slope if in_psi else 0.0)


def events(row):
    """The drops of the whole record and what the quiet phase and the resumed events are (see the module doc)."""
    return variant_runs.events(row, DROP)


def run_variant(name, quick):
    v = VARIANTS[name]
    h = 0.14 if quick else v.h
    max_steps, initial_outer = (16, 4) if quick else (0, None)
    row = one("paper-bulk", v.phi0, h, "local", 0.0, v.distance, DT_PER_H * h, max_steps, initial_outer, "fixed",
              v.overrides)
    row["variant"] = name
    return row


def reused(name):
    """The variant's run from its fem_mesh_convergence study, after checking that it was run as this study runs."""
    v = VARIANTS[name]
    want = {"scene": "paper-bulk", "top": "fixed", "distance_d": v.distance, "dt_per_h": DT_PER_H,
            "overrides": variant_runs.as_floats(v.overrides)}
    return variant_runs.reused(name, v.tag, want, lambda r: r["phi0"] == v.phi0 and r["h"] == v.h and r["law"] == "local",
                               f"local run at φ0 = {v.phi0}, h = {v.h}")


def intermittency():
    """The scene's law on every level of the joint-refinement study at the two dense φ0 (its json, when
    present): the drops and the longest interval without one per run, i.e. how long its own quiet phases
    are, against which a variant's single quiet phase is read."""
    out = []
    for tag in ("events-dt", "events-dt-16d", "events-dt-16d-0.63"):
        path = FIG / f"fem_mesh_convergence_{tag}.json"
        if path.exists():
            doc = json.loads(path.read_text())
            out += [{"phi0": r["phi0"], "h": r["h"], "distance_d": doc["meta"]["distance_d"], **events(r)}
                    for r in doc["runs"] if r["complete"] and r["phi0"] in DENSE]
    return out


def _f(v, fmt):
    return "—" if v is None else format(v, fmt)


def markdown(rows, meta):
    L = [f"FEM plow with the law's rate terms changed one at a time ({meta['mode']} mode, `{meta['command']}`): "
         f"paper-bulk, local law, φ0 = 0.62 and h = {meta['h']} d where not given, Δt = {DT_PER_H:g} h, fixed top. Drops: falls of "
         f"the force by ≥ {DROP:g} ρgWd² over the whole record; quiet phase: the longest interval without one "
         "(≥: it runs to the end of the record); σ_F (each half) and ΔL over the second half of the drag. Forces in "
         "ρgWd², lengths in d; dμ/dI: the law's rate strengthening at I → 0, a_ψ: the slope of φ_eq(I) in tan ψ.", "",
         "| variant | dμ/dI | a_ψ | drops at x/d (size) | quiet phase from, length | events resume at | after it: n, "
         "mean drop, mean spacing | ⟨F⟩ | σ_F (halves) | ΔL | CPU s |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        e, (dmu, a_psi) = r["events"], r["rate_sensitivity"]
        drops = ", ".join(f"{x:.2f} ({s:.2f})" for x, s in zip(e["drops_x"], e["drops_size"])) or "none"
        quiet = f"{e['quiet_from_d']:.2f}, {'≥ ' if e['quiet_open'] else ''}{e['quiet_d']:.2f}"
        dl = (f"{r['delta_L_d']:.2f} ({', '.join(f'{g:.2f}' for g in event_spacings(r))})" if oscillates(r)
              else f"steady ({r['n_crossings']} crossings)")
        L.append(f"| {VARIANTS[r['variant']].label} | {dmu:.2f} | {a_psi:g} | {drops} | {quiet} | "
                 f"{_f(e['resume_d'], '.2f')} | {e['after_n']}, {_f(e['after_size'], '.2f')}, "
                 f"{_f(e['after_spacing_d'], '.2f')} | {r['F_mean']:.3f} | {r['sigma_F']:.3f} "
                 f"({', '.join(f'{v:.3f}' for v in half_window_sigma(r)) or '—'}) | {dl} | {r['cpu_s']:.0f} |")
    if meta.get("intermittency"):
        L += ["", "The scene's law on the four levels of the joint refinement and its 16 d drags "
              "(fem_mesh_convergence_events-dt.json, _events-dt-16d.json, _events-dt-16d-0.63.json): "
              "its own quiet phases, the spread against which one variant's quiet phase is read:", "",
              "| φ0 | h/d | drag/d | drops at x/d | longest interval without a drop: from, length |", "|---|---|---|---|---|"]
        for e in meta["intermittency"]:
            L.append(f"| {e['phi0']:g} | {e['h']:g} | {e['distance_d']:g} | {', '.join(f'{x:.2f}' for x in e['drops_x']) or 'none'} | "
                     f"{e['quiet_from_d']:.2f}, {'≥ ' if e['quiet_open'] else ''}{e['quiet_d']:.2f} |")
    return "\n".join(L + variant_runs.reuse_footer(rows)) + "\n"


def figure(rows, meta, path):
    plt, fig, a = variant_runs.records_figure(rows, lambda r: VARIANTS[r["variant"]].label, DROP, 0.75, (13, 10), 1.55)
    for k, r in enumerate(rows):
        e, (dmu, a_psi) = r["events"], r["rate_sensitivity"]
        q = e["quiet_d"]
        a.plot(dmu, q, "^" if e["quiet_open"] else "o", color=f"C{k % 10}", ms=8 if a_psi > 0 else 7,
               mfc="none" if a_psi == 0 else f"C{k % 10}")
        a.annotate(r["variant"], (dmu, q), textcoords="offset points", xytext=(6, 3 - 9 * (k % 2)), fontsize=7)
    a.set_xlabel("rate strengthening dμ_eff/dI at I → 0")
    a.set_ylabel("quiet phase: longest interval without a drop (d)")
    a.set_title("(b) how long the band erodes steadily\n(filled: over-dilation a_ψ > 0; ▲: no event after it)")
    fig.suptitle(f"FEM plow, local law, φ0 = 0.62 and h = {meta['h']} d where not labelled, Δt = h/4: the rate terms decide "
                 "whether and when the events come at 0.62 on h = 0.07 d, not what they are")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def annotate(rows, meta, args):
    if args.reuse:
        meta["intermittency"] = intermittency()
    for r in rows:
        r["rate_sensitivity"] = rate_sensitivity(VARIANTS[r["variant"]].overrides)


def main(argv=None):
    variant_runs.main(__file__, __doc__, "the scene's law and a = 0 at h = 0.14 d, 16 steps each", VARIANTS,
                      ["scene", "a0"], run_variant, reused, markdown, figure, DROP,
                      extra_meta=lambda a: {"h": 0.14 if a.quick else VARIANTS["scene"].h, "dt_per_h": DT_PER_H},
                      annotate=annotate, argv=argv)


if __name__ == "__main__":
    main()
