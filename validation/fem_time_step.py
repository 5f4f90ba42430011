"""Time-step convergence of the FEM plow: is what the march finds (events or a steady band) the time
step's?

The quasi-static march advances φ by Δt of plate travel per step, with the dilatancy linearly implicit
in φ (docs/fem.md): div u = K (φ − φ_eq) γ̇ / (1 + K φ γ̇ Δt). In a band where K φ γ̇ Δt is not small this
rate is below the law's K (φ − φ_eq) γ̇, so the band dilates more slowly at a larger Δt. This study
halves Δt three times at a fixed mesh and reports, per case, the same measures as
fem_mesh_convergence.py (mean force, σ_F, ΔL over the second half of the drag, band width, the dense
share of the shear work) and the band's implicit factor K φ0 γ̇₉₉ Δt (γ̇₉₉: the 99th percentile of the
shear rate over the quadrature points, mean over the second half), with observed orders in Δt
(Richardson, ratio 2). See docs/localisation.md "Time-step convergence".

    nice python validation/fem_time_step.py [--quick] [--cases local nonlocal-16] [--time-steps 0.2 0.1 0.05 0.025]
           [--phi0 0.63] [--distance 8] [--h 0.1] [--jobs 2] [--replot]

Cases: ``local`` — the local law on paper-bulk (the one-element band whose force events are the only
renewals this continuum has made); ``nonlocal-16`` — the nonlocal law on the 16-grain plate (paper-bulk's
material, plate.depth = 4.096 mm, v = 9 mm/s: ξ resolved at h = 0.1 d), whose band is steady.
Writes docs/figures/fem_time_step.{json,md,png} (--quick: fem_time_step_quick.*, two time steps, a few
steps of drag).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import time
from pathlib import Path

import numpy as np

from csplow import load_scene

import parallel  # validation/parallel.py, beside this script
from fem_mesh_convergence import OSCILLATING, convergence, half_window_sigma, one, stored_study, write_study

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"

CASES = {
    "local": {"law": "local", "overrides": {}, "label": "local law, paper-bulk"},
    "nonlocal-16": {"law": "nonlocal", "overrides": {"plate.depth": 0.004096, "plate.speed": 0.009},
                    "label": "nonlocal law, 16-grain plate"},
}
QUANTITIES = ("F_mean", "sigma_F", "delta_L_d", "band_width")


def implicit_factor(K, phi0, gd, dt):
    """The dilatancy's implicit factor K φ0 γ̇ Δt: the march dilates at the law's rate / (1 + this); None
    without a shear rate.

    >>> implicit_factor(4.0, 0.5, 10.0, 0.01), implicit_factor(4.0, 0.5, None, 0.01)
    (0.2, None)
    """
    return K * phi0 * gd * dt if gd else None


def run_one(case, phi0, h, dt, distance, max_steps, initial_outer):
    c = CASES[case]
    row = one("paper-bulk", phi0, h, c["law"], 0.0, distance, dt, max_steps, initial_outer, "fixed", c["overrides"])
    row["case"] = case  # row["dt"] is set by one()
    sc = load_scene("paper-bulk").with_values(c["overrides"])
    K = sc.material.dilatancy_K
    row["implicit_factor"] = implicit_factor(K, phi0, row.get("gd99"), dt)
    row["implicit_factor_band"] = implicit_factor(K, phi0, row.get("gd_band"), dt)
    return row


def _f(v, fmt):
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)


def markdown(rows, conv, meta):
    L = [f"FEM time-step convergence ({meta['mode']} mode, `{meta['command']}`): φ0 = {meta['phi0']:g}, "
         f"h = {meta['h']:g} d, fixed top, drag {meta['distance_d']:g} d; forces in ρgWd², lengths in d, over the "
         "second half of the drag; K φ0 γ̇ Δt: the implicit dilatancy's factor (the rate is the law's divided by "
         "1 + this) at γ̇₉₉, the 99th percentile of γ̇ (the tip), and at the band's median γ̇ (points with "
         "γ̇ > 0.3 γ̇₉₉).", "",
         "| case | Δt [d/v] | steps | ⟨F⟩ | σ_F (each half of the window) | σ_F/⟨F⟩ | ΔL/d (crossings) | w/d | θ range (°) | dense share mean [min, max] "
         "| K φ0 γ̇ Δt at γ̇₉₉, band median | ALG2 its | CPU s |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("F_mean") is None:
            L.append(f"| {r['case']} | {r['dt']:g} | {r.get('steps', '—')} | failed: {r.get('error')} |")
            continue
        sF = r.get("sigma_F")
        osc = sF is not None and sF >= OSCILLATING * r["F_mean"]
        dl = f"{r['delta_L_d']:.2f} ({r['n_crossings']})" if osc and r.get("delta_L_d") else "(steady)"
        x, th = np.asarray(r["x_d"]), np.asarray(r["theta_deg"], dtype=float)
        th = th[(x >= 0.5 * x[-1]) & np.isfinite(th)] if len(x) else th
        ds = r["dense_share"]
        L.append(f"| {r['case']} | {r['dt']:g} | {r['steps']} | {r['F_mean']:.4f} | {_f(r['sigma_F'], '.4f')} "
                 f"({', '.join(f'{v:.4f}' for v in half_window_sigma(r)) or '—'}) | "
                 f"{_f(None if sF is None else 100 * sF / r['F_mean'], '.2f')} % | {dl} | {_f(r.get('band_width'), '.3f')} | "
                 f"{th.min():.1f}–{th.max():.1f} | {ds[0]:.3f} [{ds[1]:.3f}, {ds[2]:.3f}] | "
                 f"{_f(r.get('implicit_factor'), '.2f')}, {_f(r.get('implicit_factor_band'), '.2f')} | {r.get('iterations', '—')} | {_f(r.get('cpu_s'), '.0f')} |")
    L += ["", "Observed orders in Δt (Richardson on successive triples, coarse → fine; ΔL only where the force "
          "oscillates, σ_F ≥ 0.5 % of ⟨F⟩) and the extrapolated Δt → 0 value:", "",
          "| case | quantity | Δt | successive changes | orders | extrapolated |", "|---|---|---|---|---|---|"]
    for c in conv:
        for k in QUANTITIES:
            v = c[k]
            if len(v["q"]) < 2:
                continue
            L.append(f"| {c['case']} | {k} | {', '.join(f'{t:g}' for t in v['h'])} | "
                     f"{', '.join(f'{d:+.4f}' for d in v['changes'])} | "
                     f"{', '.join(_f(o, '.2f') for o in v['orders']) or '—'} | {_f(v.get('extrapolated'), '.4f')} |")
    return "\n".join(L) + "\n"


def figure(rows, meta, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = [c for c in meta["cases"] if any(r["case"] == c for r in rows)]
    fig, ax = plt.subplots(1, 1 + len(cases), figsize=(5.2 * (1 + len(cases)), 4.2))
    a = ax[0]
    for k, case in enumerate(cases):
        rr = sorted([r for r in rows if r["case"] == case and r.get("F_mean") is not None], key=lambda r: r["dt"])
        dts = [r["dt"] for r in rr]
        # a steady record's sigma_F is round-off of the drift removal: drawn at the floor 10^-4 %
        a.plot(dts, [max(100 * (r["sigma_F"] or 0.0) / r["F_mean"], 1e-4) for r in rr], "o-", color=f"C{k}",
               label=CASES[case]["label"])
    a.axhline(100 * OSCILLATING, color="grey", lw=0.8, ls=":", label="0.5 %: steady below")
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xlabel("time step Δt (plate travel per step, d)")
    a.set_ylabel("σ_F / ⟨F⟩ (%), second half")
    a.set_title("(a) force fluctuation against Δt")
    a.legend(fontsize=8)
    for k, case in enumerate(cases):
        a = ax[1 + k]
        rr = sorted([r for r in rows if r["case"] == case and r.get("x_d")], key=lambda r: -r["dt"])
        cmap = plt.get_cmap("viridis")
        for j, r in enumerate(rr):
            a.plot(r["x_d"], r["F"], color=cmap(j / max(len(rr) - 1, 1)), lw=1.2, label=f"Δt = {r['dt']:g} d/v")
        a.set_xlabel("plate travel / d")
        a.set_ylabel("F_x / ρgWd²")
        a.set_title(f"({chr(98 + k)}) {CASES[case]['label']}, φ0 = {meta['phi0']:g}")
        a.legend(fontsize=8)
    fig.suptitle(f"FEM plow: time-step convergence at h = {meta['h']:g} d ({meta['mode']} mode)")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def write(stem, meta, rows, with_figure=True):
    conv = [{"case": c, **{k: convergence([r for r in rows if r["case"] == c], k, size="dt") for k in QUANTITIES}}
            for c in meta["cases"]]
    write_study(stem, meta, rows, conv, markdown, figure, with_figure)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="the nonlocal case, h = 0.14 d, Δt = 0.2 and 0.1, 16 steps each")
    ap.add_argument("--cases", nargs="+", choices=tuple(CASES), default=None)
    ap.add_argument("--time-steps", type=float, nargs="+", default=None, help="Δt in d/v (default 0.2 0.1 0.05 0.025)")
    ap.add_argument("--phi0", type=float, default=0.63)
    ap.add_argument("--h", type=float, default=0.1, help="fem.mesh_h in d (default 0.1)")
    ap.add_argument("--distance", type=float, default=8.0, help="drag distance in plate depths (default 8)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, one thread each (default 1)")
    ap.add_argument("--replot", action="store_true", help="table and figure again from the stored json")
    a = ap.parse_args(argv)
    if a.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {a.jobs}")
    if a.time_steps is not None and (len(a.time_steps) < 2 or min(a.time_steps) <= 0):
        ap.error(f"--time-steps needs at least two positive values, got {a.time_steps}")
    quick = a.quick
    stem = "fem_time_step" + ("_quick" if quick else "")
    if a.replot:
        old = stored_study(ap, stem)
        write(stem, old["meta"], old["runs"])
        return
    cases = a.cases or (["nonlocal-16"] if quick else list(CASES))
    dts = sorted(a.time_steps or ([0.2, 0.1] if quick else [0.2, 0.1, 0.05, 0.025]), reverse=True)
    # quick: 16 steps of each Δt (the fewest the run takes; 8 samples in the half-record the analysis needs)
    h = 0.14 if quick else a.h
    distance = 16 * max(dts) if quick else a.distance
    max_steps, initial_outer = (16, 4) if quick else (0, None)
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip()
    except OSError:  # pragma: no cover
        commit = "?"
    cmd = "python validation/fem_time_step.py" + (" --quick" if quick else "") + (
        f" --cases {' '.join(cases)}" if a.cases else "") + (
        f" --time-steps {' '.join(f'{t:g}' for t in dts)}" if a.time_steps else "") + (
        f" --phi0 {a.phi0:g}" if a.phi0 != 0.63 else "") + (f" --h {a.h:g}" if a.h != 0.1 else "") + (
        f" --distance {a.distance:g}" if a.distance != 8.0 and not quick else "")
    meta = {"mode": "quick" if quick else "default", "command": cmd, "cases": cases, "time_steps": dts,
            "phi0": a.phi0, "h": h, "distance_d": distance, "max_steps": max_steps, "commit": commit,
            "started_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())}
    t_all = time.perf_counter()
    args = [(case, a.phi0, h, dt, distance, max_steps, initial_outer) for dt in sorted(dts) for case in cases]
    rows = []
    for _, r in parallel.completed(run_one, args, a.jobs):  # the smallest steps (the longest runs) first
        rows.append(r)
        print(json.dumps({k: v for k, v in r.items() if k not in ("profile", "x_d", "F", "theta_deg", "w_steps")}),
              flush=True)
        rows.sort(key=lambda r_: (cases.index(r_["case"]), -r_["dt"]))
        meta["wall_s"] = time.perf_counter() - t_all
        meta["partial"] = len(rows) < len(args)
        write(stem, meta, rows, with_figure=not meta["partial"])  # a stopped study keeps its runs
    print(f"total wall {meta['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
