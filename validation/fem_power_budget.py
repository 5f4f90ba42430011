r"""Where the plate's work goes, and how much of it shears dense material: the steady band and the renewing one.

Question (issue 5). With its band resolved (the nonlocal law where ξ > h) the continuum plow is steady at
every φ0: the band is carried along with the plate instead of staying put in the material and being
replaced, as in the paper and the wedge model (docs/localisation.md). The wedge model's cycle needs the
new band to be cut through dense material all at once, at the peak friction μ(φ0), after which the band
is dilated (μ(φc)) until the next renewal. A co-moving band instead cuts fresh dense material
continuously at its leading edge. This script measures, step by step, how the plate's work is spent and
what share of the shear work is done in material that is still dense — the share the wedge's cycle takes
from 1 (at the renewal) to 0 (along its path B) — for the local law's renewing band and for the steady,
resolved nonlocal band.

Method. FEM plow runs (fixed top, the scene's defaults, h = 0.1 d, 8 d of drag) at φ0 = 0.63
(φ0 − φc = +0.027) on two scenes: ``paper-bulk`` with the local and the nonlocal law, and the paper's law
on a 16-grain plate (``plate.depth`` = 64 d_g = 4.096 mm, v = 0.9 cm/s: the plate Froude number of the
paper; ξ ≈ 0.11 d in the band, resolved at h = 0.1 d), with both laws. At every step
``csplow.fem.power.power_balance`` (through ``run(..., on_step=...)``) splits the plate's power,

    F_x v = D_shear + W_p + P_lift + D_wall,

into the shear work, the pressure's work on the dilatancy, the lift of the bed's weight and the wall
friction (units ρ_s g d² v per unit width; the residual is the step's convergence error), and reports
the dense share: the part of D_shear done in elements with φ > (φ0 + φc)/2. Window: plate travel x ≥ 2 d.

Result (2026-12-16; docs/localisation.md "Where the plate's work goes"): the budget is the same in every
case (shear work ~78 %, lift ~16-18 %, wall friction 4-9 %, the pressure takes 1.5-2.3 % back; closure
10⁻⁵-7·10⁻³). The local law's dense share swings between 0.003 and 0.67 (paper-bulk) with the force
following it (r = +0.35, +0.81 on the 16-grain plate): the band alternates between sliding in its own
dilated material and cutting dense bed, as the wedge's cycle does. The resolved nonlocal band holds it
at 0.101-0.106: it erodes the dense bed continuously, and the force is steady.

Run alone:  python validation/fem_power_budget.py [--quick] [--jobs 2]     (--replot: from the json)
            (--quick: paper-bulk only, h = 0.14 d, 1 d of drag, about 2 min on one core)
            python validation/fem_power_budget.py --K-scan 2.19 4.38 8.76 --jobs 2
            (the 16-grain plate, nonlocal, at other dilatancy constants K: does the dense share follow
            the half-dilation strain ln 2/(K φ0)?)
Writes:     docs/figures/fem_power_budget{,_quick}.{json,md,png}; --K-scan: fem_power_budget_K.{json,md}
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import time
from pathlib import Path

import numpy as np

from csplow import load_scene
from csplow.errors import InputError, SimulationError

import parallel  # validation/parallel.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
PHI0 = 0.63
SMALL_PLATE = {"plate.depth": 0.004096, "plate.speed": 0.009}  # 64 d_g, the paper's Froude number
CASES = [("paper-bulk", "local", {}), ("paper-bulk", "nonlocal", {}),
         ("16-grain plate", "local", SMALL_PLATE), ("16-grain plate", "nonlocal", SMALL_PLATE)]
FULL = {"mesh_h": 0.1, "distance_d": 8.0, "window_d": 2.0, "cases": CASES}
QUICK = {"mesh_h": 0.14, "distance_d": 1.0, "window_d": 0.5, "cases": CASES[:2]}
TERMS = ("shear", "pressure", "lift", "wall")


def one(label, rheology, change, mode):
    """One plow run with the balance at every step; a run that fails keeps its steps and says why."""
    from csplow.fem import run
    from csplow.fem.power import power_balance

    sc = load_scene("paper-bulk").with_values(change)
    d = sc.plate.depth
    sc = sc.with_values({"model": "fem", "material.phi0": PHI0, "fem.rheology": rheology,
                         "fem.mesh_h": mode["mesh_h"], "drag.distance": mode["distance_d"] * d})
    phi_split = 0.5 * (PHI0 + sc.material.phi_c)
    steps = []

    def on_step(st):
        steps.append({"x_d": st.x, **power_balance(st.solver, st.state, st.phi, phi_split)})

    row = {"case": label, "rheology": rheology, "settings": change, "phi0": PHI0, "phi_c": sc.material.phi_c,
           "phi_split": phi_split, "plate_depth_m": d, "speed_m_s": sc.plate.speed, "error": None}
    t0 = time.perf_counter()
    try:
        r = run(sc, on_step=parallel.reporting(on_step, sc.drag.distance / sc.plate.depth))
        row.update(elements=r.cost["elements"], cpu_s=r.cost["cpu_seconds"])
    except (SimulationError, InputError, FloatingPointError, np.linalg.LinAlgError) as exc:
        row["error"] = f"{type(exc).__name__}: {str(exc)[:300]}"
    row["wall_s"] = time.perf_counter() - t0
    row["steps"] = steps
    row.update(summary(steps, mode["window_d"]))
    return row


def summary(steps, window_d):
    """Window means of the budget (shares of the plate's power), the dense share's mean and range, its
    correlation with the force, and the largest closure residual."""
    w = [s for s in steps if s["x_d"] >= window_d - 1e-9]
    if len(w) < 3:
        return {}
    P = np.array([s["plate"] for s in w])
    out = {f"{k}_share": float(np.mean([s[k] for s in w]) / P.mean()) for k in TERMS}
    ds = np.array([s["dense_share"] for s in w])
    out.update(plate_mean=float(P.mean()), plate_rel_std=float(P.std() / P.mean()), dense_share_mean=float(ds.mean()),
               dense_share_min=float(ds.min()), dense_share_max=float(ds.max()),
               residual_max=float(max(abs(s["residual"]) / s["plate"] for s in w)))
    out["dense_share_F_correlation"] = float(np.corrcoef(ds, P)[0, 1]) if ds.std() > 0 and P.std() > 0 else None
    return out


def run_all(mode, jobs):
    args = [(label, law, change, mode) for label, law, change in mode["cases"]]
    rows = [None] * len(args)
    for k, row in parallel.completed(one, args, jobs):
        rows[k] = row
    return rows


def _f(v, fmt):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def table(doc):
    m = doc["meta"]
    L = [f"FEM power budget (`{m['command']}`; {m['date']}, git {m['commit']}): φ0 = {PHI0}, h = {m['mesh_h']:g} d, "
         f"{m['distance_d']:g} d of drag, window x ≥ {m['window_d']:g} d. Shares of the plate's power F_x v (window "
         "means); dense share: the part of the shear work done in elements with φ > (φ0 + φc)/2, its mean "
         "[min, max] over the window's steps.", "",
         "| scene | law | F_x v [ρ_s g d² v], rel. std | shear | pressure on dilatancy | lift | wall | dense share "
         "mean [min, max] | r(dense share, F) | max closure residual | elements, wall s |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        if "plate_mean" not in r:
            L.append(f"| {r['case']} | {r['rheology']} | failed: {r['error']} |" + " |" * 8)
            continue
        L.append(f"| {r['case']} | {r['rheology']} | {r['plate_mean']:.4f}, {100 * r['plate_rel_std']:.2f} % | "
                 f"{r['shear_share']:.3f} | {r['pressure_share']:+.3f} | {r['lift_share']:.3f} | {r['wall_share']:.3f} | "
                 f"{r['dense_share_mean']:.3f} [{r['dense_share_min']:.3f}, {r['dense_share_max']:.3f}] | "
                 f"{_f(r['dense_share_F_correlation'], '+.2f')} | {r['residual_max']:.1e} | "
                 f"{r.get('elements', '—')}, {r['wall_s']:.0f} |")
    return "\n".join(L) + "\n"


def plot(doc, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in doc["rows"] if r["steps"]]
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.6))
    for k, r in enumerate(rows):
        x = np.array([s["x_d"] for s in r["steps"]])
        P = np.array([s["plate"] for s in r["steps"]])
        ds = np.array([s["dense_share"] for s in r["steps"]])
        w = x >= doc["meta"]["window_d"] - 1e-9
        lab = f"{r['case']}, {r['rheology']}"
        ls = "-" if r["rheology"] == "local" else "--"
        ax[0].plot(x[w], P[w] / P[w].mean(), ls, color=f"C{k}", lw=1, label=lab)
        ax[1].plot(x[w], ds[w], ls, color=f"C{k}", lw=1, label=lab)
    ax[0].set_xlabel("plate travel x / d")
    ax[0].set_ylabel(r"plate power $F_x v$ / its window mean")
    ax[0].set_title("(a) the plate's power")
    ax[0].legend(fontsize=7)
    ax[1].axhline(1.0, color="k", lw=0.6, ls=":")
    ax[1].axhline(0.0, color="k", lw=0.6, ls=":")
    ax[1].text(0.02, 0.93, "wedge: 1 at a renewal, 0 along path B", transform=ax[1].transAxes, fontsize=8)
    ax[1].set_ylim(-0.05, 1.05)
    ax[1].set_xlabel("plate travel x / d")
    ax[1].set_ylabel(r"share of the shear work in material with $\phi > (\phi_0+\phi_c)/2$")
    ax[1].set_title("(b) how much of the shearing is in dense material")
    ax[1].legend(fontsize=7)
    a = ax[2]
    names = [f"{r['case']}\n{r['rheology']}" for r in rows if "plate_mean" in r]
    bottom = np.zeros(len(names))
    for j, (key, lab) in enumerate((("shear", "shear work"), ("lift", "lift of the weight"), ("wall", "wall friction"))):
        vals = np.array([r[f"{key}_share"] for r in rows if "plate_mean" in r])
        a.bar(names, vals, bottom=bottom, color=f"C{j + 4}", label=lab)
        bottom += vals
    vals = np.array([r["pressure_share"] for r in rows if "plate_mean" in r])
    a.bar(names, vals, color="C9", label="pressure on the dilatancy (< 0)")
    a.axhline(1.0, color="k", lw=0.6)
    a.set_ylabel(r"share of $F_x v$ (window mean)")
    a.set_title("(c) the budget")
    a.tick_params(axis="x", labelsize=7)
    a.legend(fontsize=7, loc="center right")
    fig.suptitle(f"FEM plow at $\\phi_0$ = {PHI0} ({doc['meta']['mode']} mode, h = {doc['meta']['mesh_h']:g} d, "
                 f"window x ≥ {doc['meta']['window_d']:g} d)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def k_scan(values, mode, jobs):
    """The 16-grain plate with the nonlocal law at several dilatancy constants K (material.dilatancy_K): the
    dense share against the estimate ln 2 / (K φ0) / γ_cross of docs/localisation.md (the strain to lose half
    the excess density, over the strain of crossing the band)."""
    cases = [(f"16-grain plate, K = {k:g}", "nonlocal", {**SMALL_PLATE, "material.dilatancy_K": k}) for k in values]
    rows = run_all({**mode, "cases": cases}, jobs)
    for r, k in zip(rows, values):
        r["dilatancy_K"] = k
        r["half_dilation_strain"] = math.log(2.0) / (k * PHI0)
    return rows


def k_table(doc):
    m = doc["meta"]
    L = [f"Dense share against the dilatancy constant K (`{m['command']}`; {m['date']}, git {m['commit']}): the "
         f"paper's law on the 16-grain plate, nonlocal, φ0 = {PHI0}, h = {m['mesh_h']:g} d, {m['distance_d']:g} d, "
         f"window x ≥ {m['window_d']:g} d. γ½ = ln 2/(K φ0): the shear strain in which tan ψ = K(φ − φc) halves "
         "the excess density.", "",
         "| K | γ½ | dense share mean [min, max] | dense share / γ½ | F_x v [ρ_s g d² v], rel. std | elements, wall s |",
         "|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        if "plate_mean" not in r:
            L.append(f"| {r['dilatancy_K']:g} | {r['half_dilation_strain']:.3f} | failed: {r['error']} | | | |")
            continue
        L.append(f"| {r['dilatancy_K']:g} | {r['half_dilation_strain']:.3f} | {r['dense_share_mean']:.3f} "
                 f"[{r['dense_share_min']:.3f}, {r['dense_share_max']:.3f}] | "
                 f"{r['dense_share_mean'] / r['half_dilation_strain']:.2f} | {r['plate_mean']:.4f}, "
                 f"{100 * r['plate_rel_std']:.2f} % | {r.get('elements', '—')}, {r['wall_s']:.0f} |")
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="paper-bulk only, h = 0.14 d, 1 d of drag (CI)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, one thread each (default 1)")
    ap.add_argument("--replot", action="store_true", help="table and figure again from the stored json")
    ap.add_argument("--K-scan", dest="k_scan", type=float, nargs="+", metavar="K",
                    help="instead: the 16-grain plate, nonlocal, at these dilatancy constants (fem_power_budget_K.*)")
    a = ap.parse_args(argv)
    if a.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {a.jobs}")
    if a.k_scan is not None and (a.quick or a.replot or min(a.k_scan) <= 0):
        ap.error("--K-scan takes positive K values and goes with neither --quick nor --replot")
    mode = QUICK if a.quick else FULL
    stem = "fem_power_budget" + ("_quick" if a.quick else "")
    if a.k_scan is not None:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip() or "?"
        rows = k_scan(a.k_scan, mode, a.jobs)
        doc = {"meta": {"mode": "K-scan", "command": "python validation/fem_power_budget.py --K-scan "
                        + " ".join(f"{k:g}" for k in a.k_scan), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                        "commit": commit, "mesh_h": mode["mesh_h"], "distance_d": mode["distance_d"],
                        "window_d": mode["window_d"]}, "rows": rows}
        FIG.mkdir(parents=True, exist_ok=True)
        (FIG / "fem_power_budget_K.json").write_text(json.dumps(doc, indent=1))
        md = k_table(doc)
        (FIG / "fem_power_budget_K.md").write_text(md)
        print(md)
        return
    if a.replot:
        if not (FIG / f"{stem}.json").exists():
            ap.error(f"--replot: no {stem}.json in {FIG}; run the script first")
        doc = json.loads((FIG / f"{stem}.json").read_text())
    else:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip() or "?"
        t0 = time.perf_counter()
        rows = run_all(mode, a.jobs)
        doc = {"meta": {"mode": "quick" if a.quick else "full", "command": "python validation/fem_power_budget.py"
                        + (" --quick" if a.quick else ""), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                        "commit": commit, "mesh_h": mode["mesh_h"], "distance_d": mode["distance_d"],
                        "window_d": mode["window_d"], "wall_s": time.perf_counter() - t0},
               "rows": rows}
        FIG.mkdir(parents=True, exist_ok=True)
        (FIG / f"{stem}.json").write_text(json.dumps(doc, indent=1))
    md = table(doc)
    (FIG / f"{stem}.md").write_text(md)
    plot(doc, FIG / f"{stem}.png")
    print(md)


if __name__ == "__main__":
    main()
