"""phi0 sweep of the FEM plow (paper-bulk scene): mean force, net dilation, band angle vs phi0.

    python validation/fem_sweep.py [--quick] [--phi0 0.58 0.59 ...] [--distance 4] [--top moving]

--quick: coarse mesh (h = 0.1 d), 2 plate depths of drag; default: the scene's [fem] defaults and
8 plate depths (the force wanders over ~2 d at fixed phi0, so the second-half mean needs 4 d). Writes docs/figures/fem_sweep.{md,json,png}
(--quick: fem_sweep_quick.*; --top moving: fem_sweep_moving.*, the other top than the default fixed one).
Forces are reported as F / (rho g W d^2) with rho = phi0 rho_s, the mean over the second half.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from csplow import load_scene
from csplow.errors import SimulationError
from csplow.fem import run

ROOT = Path(__file__).resolve().parents[1]


def one(phi0, quick, distance=None, top=None):
    sc = load_scene("paper-bulk")
    d = sc.plate.depth
    ch = {"model": "fem", "material.phi0": phi0, "drag.distance": (distance or (2.0 if quick else 8.0)) * d}
    if top:
        ch["fem.top"] = top
    if top == "moving":
        ch["fem.domain_length"] = 4.5  # the heap and the flatter band need it (docs/fem.md, domain)
    if quick:
        ch.update({"fem.mesh_h": 0.1, "fem.time_step": 0.05})
    sc = sc.with_values(ch)
    t0 = time.perf_counter()
    try:
        r = run(sc)
    except SimulationError as exc:
        return {"phi0": phi0, "error": str(exc)[:300]}
    half = r.x >= 0.5 * r.x[-1]
    Fn = r.F_x / sc.force_scale
    return {"phi0": phi0, "F_mean": float(Fn[half].mean()), "F_std": float(Fn[half].std()),
            "dA_AP": r.delta_A_over_AP, "theta_mean": float(np.nanmean(r.theta_deg[half])),
            "steps": r.cost["steps"], "iterations": r.cost["nonlinear_iterations"],
            "seconds": time.perf_counter() - t0, "mean_phi_final": r.extra["mean_phi_final"]}


def force_N(r):
    """Mean drag force in newtons (the paper's Fig. 2 axis): F/(rho g W d^2) times that scale at phi0."""
    sc = load_scene("paper-bulk").with_values({"material.phi0": r["phi0"]})
    return r["F_mean"] * sc.force_scale, r["F_std"] * sc.force_scale


def write(rows, stem, header):
    lines = ["| phi0 | F_D [N] (mean, 2nd half) | sigma [N] | F/(rho g W d^2) | Delta A / A_P | theta [deg] | steps | ALG2 its | s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['phi0']:.3f} | failed: {r['error'][:80]} | | | | | | | |")
        else:
            FN, sN = force_N(r)
            lines.append(f"| {r['phi0']:.3f} | {FN:.3f} | {sN:.3f} | {r['F_mean']:.3f} | {r['dA_AP']:+.4f} | "
                         f"{r['theta_mean']:.1f} | {r['steps']} | {r['iterations']} | {r['seconds']:.0f} |")
    fig_dir = ROOT / "docs" / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    (fig_dir / f"{stem}.json").write_text(json.dumps(rows, indent=1))
    (fig_dir / f"{stem}.md").write_text(header + "\n\n" + "\n".join(lines) + "\n")
    ok = [r for r in rows if "error" not in r]
    if ok:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        ph = [r["phi0"] for r in ok]
        FN = np.array([force_N(r) for r in ok])
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
        ax[0].errorbar(ph, FN[:, 0], yerr=FN[:, 1], marker="o", capsize=3)
        ax[0].set_xlabel(r"$\phi_0$")
        ax[0].set_ylabel(r"$\langle F_D\rangle$ [N]  (bars: $\sigma_F$)")
        ax[1].plot(ph, [r["dA_AP"] for r in ok], "o-")
        ax[1].axhline(0, color="k", lw=0.5)
        ax[1].axvline(load_scene("paper-bulk").material.phi_c, color="r", lw=0.5, ls="--", label=r"$\phi_c$")
        ax[1].legend()
        ax[1].set_xlabel(r"$\phi_0$")
        ax[1].set_ylabel(r"$\Delta A / A_P$")
        fig.tight_layout()
        fig.savefig(fig_dir / f"{stem}.png", dpi=150)
    print("\n".join(lines))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--phi0", type=float, nargs="+", default=[0.58, 0.59, 0.60, 0.603, 0.61, 0.62])
    ap.add_argument("--distance", type=float, default=None, help="drag distance in d (default 8; quick 2)")
    ap.add_argument("--top", choices=("fixed", "moving"), default=None, help="fem.top (default: the scene's)")
    ap.add_argument("--replot", action="store_true", help="rewrite the table and figure from the stored json")
    a = ap.parse_args(argv)
    mode = "quick" if a.quick else "default"
    stem = "fem_sweep_quick" if a.quick else "fem_sweep"  # --quick never overwrites the full results
    if a.top == "moving":
        stem += "_moving"
    header_file = ROOT / "docs" / "figures" / f"{stem}.md"
    if a.replot:
        rows = json.loads((ROOT / "docs" / "figures" / f"{stem}.json").read_text())
        header = header_file.read_text().split("\n\n", 1)[0]
    else:
        rows = []
        for phi0 in a.phi0:
            r = one(phi0, a.quick, a.distance, a.top)
            rows.append(r)
            print(json.dumps(r), flush=True)
        header = (f"FEM phi0 sweep ({mode} mode, `python validation/fem_sweep.py{' --quick' if a.quick else ''}"
                  f"{f' --distance {a.distance:g}' if a.distance else ''}{f' --top {a.top}' if a.top else ''}`)")
    write(rows, stem, header)


if __name__ == "__main__":
    main()
