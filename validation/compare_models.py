"""FEM vs DEM vs wedge on one scene: the continuum's prediction against the discrete "experiment".

The DEM's shear cell calibrates the continuum law (μ_s, μ_2, I_0, φc, K, a: the `[material]` block
of the shipped `dem-plow` scene), so the FEM and the wedge model run the *same* scene as the DEM with
no parameter fitted to the drag. The DEM sweep (`validation/dem_sweep.py`) prepares beds across the
reachable packings and records the packing each bed actually reached; this script runs the wedge
model and the FEM at those packings and sets the three side by side, through φ0 − φc and forces over
ρ g W d² (ρ = φ0 ρ_s), as DESIGN.md §2.3 asks (2D disks have φc ≈ 0.82, not 0.60).

Run alone:  python validation/compare_models.py [--quick] [--no-fem] [--dem-results FILE]
Writes:     docs/figures/compare_models.png, docs/results/compare_models.csv (and prints the table)
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from csplow import load_scene, run

ROOT = Path(__file__).resolve().parents[1]
QUANTITIES = (("mean_force_over_rho_g_W_d2", r"$\langle F_D\rangle/\rho g W d^2$"),
              ("sigma_F_over_rho_g_W_d2", r"$\sigma_F/\rho g W d^2$"),
              ("delta_L_over_d", r"$\Delta L/d$"),
              ("delta_A_over_AP", r"$\Delta A/A_P$"))


def dem_rows(path: Path):
    data = json.loads(path.read_text())
    rows = []
    for r in data["rows"]:
        rows.append({"model": "dem", "phi0": r["phi0"], "mean_force_over_rho_g_W_d2": r["mean_F_over_rho_g_W_d2"],
                     "sigma_F_over_rho_g_W_d2": r["sigma_F_over_rho_g_W_d2"], "delta_L_over_d": r["delta_L_over_d"],
                     "delta_A_over_AP": r["delta_A_over_AP"], "stationary_fraction": r.get("stationary_fraction"),
                     "cpu_seconds": r.get("cpu_s")})
    return rows, bool(data.get("quick"))


def model_row(scene, model: str, phi0: float, fem_set=()):
    s = scene.with_values({"material.phi0": float(phi0), "model": model})
    if model == "fem" and fem_set:
        s = s.with_overrides(list(fem_set))
    r = run(s)
    out = {"model": model, "phi0": phi0, "cpu_seconds": r.summary["cpu_seconds"]}
    for key, _ in QUANTITIES:
        out[key] = r.summary.get(key)
    out["stationary_fraction"] = r.summary["stationary_fraction"]
    return out


def figure(rows, phi_c, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    style = {"dem": ("ko", "DEM (experiment)"), "fem": ("bs-", "FEM (prediction)"), "wedge": ("r^-", "wedge model")}
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.2), constrained_layout=True)
    for model, (fmt, label) in style.items():
        rs = sorted((r for r in rows if r["model"] == model), key=lambda r: r["phi0"])
        if not rs:
            continue
        dphi = np.array([r["phi0"] for r in rs]) - phi_c
        for ax, (key, ylabel) in zip(axes, QUANTITIES):
            y = [np.nan if r[key] is None else r[key] for r in rs]
            ax.plot(dphi, y, fmt, ms=4, lw=1, label=label)
            ax.set_ylabel(ylabel)
    for ax in axes:
        ax.axvline(0, color="0.6", ls="--", lw=0.8)
        ax.set_xlabel(r"$\phi_0-\phi_c$")
    axes[3].axhline(0, color="0.6", lw=0.6)
    axes[0].legend(fontsize=8, frameon=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=200)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="use the DEM's quick sweep and a coarse FEM")
    p.add_argument("--no-fem", action="store_true", help="wedge and DEM only")
    p.add_argument("--dem-results", type=Path, help="the DEM sweep's JSON (default: docs/figures/dem_sweep[_quick].json)")
    p.add_argument("--fem-set", action="append", default=[], help="scene overrides for the FEM runs, key=value")
    args = p.parse_args(argv)
    dem_file = args.dem_results or ROOT / "docs" / "figures" / ("dem_sweep_quick.json" if args.quick else "dem_sweep.json")
    if not dem_file.exists():
        p.error(f"{dem_file} not found: run validation/dem_sweep.py{' --quick' if args.quick else ''} first")
    rows, dem_quick = dem_rows(dem_file)
    scene = load_scene("dem-plow")
    if dem_quick:   # the DEM quick sweep's smaller plate, so that all three models see the same scene
        from dem_sweep import scene_for  # noqa: E402  (validation/ is on sys.path when run as a script)

        scene = scene_for(0.0, True)
    phis = [r["phi0"] for r in rows]
    models = ["wedge"] + ([] if args.no_fem else ["fem"])
    for m in models:
        for phi in phis:
            rows.append(model_row(scene, m, phi, args.fem_set if m == "fem" else ()))
    phi_c = scene.material.phi_c
    tag = "_quick" if args.quick else ""
    out_csv = ROOT / "docs" / "results" / f"compare_models{tag}.csv"
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    keys = ["model", "phi0", *[k for k, _ in QUANTITIES], "stationary_fraction", "cpu_seconds"]
    with out_csv.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    figure(rows, phi_c, ROOT / "docs" / "figures" / f"compare_models{tag}.png")
    fmt = lambda v: "—" if v is None else f"{v:+.3f}" if abs(v) < 10 else f"{v:.3g}"
    print("| model | φ0 − φc | ⟨F⟩/ρgWd² | σ_F/ρgWd² | ΔL/d | ΔA/A_P | cpu (s) |")
    print("|---|---|---|---|---|---|---|")
    for r in sorted(rows, key=lambda r: (r["phi0"], r["model"])):
        print(f"| {r['model']} | {r['phi0'] - phi_c:+.4f} | {fmt(r['mean_force_over_rho_g_W_d2'])} | "
              f"{fmt(r['sigma_F_over_rho_g_W_d2'])} | {fmt(r['delta_L_over_d'])} | {fmt(r['delta_A_over_AP'])} | "
              f"{'—' if r['cpu_seconds'] is None else format(r['cpu_seconds'], '.3g')} |")


if __name__ == "__main__":
    main()
