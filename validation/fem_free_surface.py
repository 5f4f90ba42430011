"""Fixed top vs moving (ALE) top of the FEM plow on one small dense case (docs/fem.md "Free surface").

    python validation/fem_free_surface.py [--quick] [--phi0 0.619] [--h 0.125] [--travel 3]
                                          [--scene NAME] [--set key=value ...] [--tag NAME]

The paper-bulk scene (wall friction 0.3, spill height d/4) with the FEM, dense inflow phi0 = 0.619 > phi_c,
a coarse mesh (h = 0.125 d) and a few plate depths of drag; the same scene twice, fem.top = "fixed" and
"moving". For each: mean force and sigma_F (paper definition, csplow.analysis, and mean/std over the
second half), Delta A / A_P, theta range, stationary fraction of the flow front (csplow.analysis:
share of the time with |d eta/dt| <= 0.05 v, i.e. the front fixed in the material), the surface
profile (moving top), spilled solid, wall time per step, failures.
--quick: h = 0.25 d, 8 steps (0.64 d), at most 5 initial pressure updates (a smoke run, < 60 s).
--scene: another shipped scene (e.g. dem-plow, whose DEM runs are in docs/comparison.md);
--set: extra scene overrides for both runs (e.g. bed.spill_height=0.01); --tag: suffix of the outputs.
Writes docs/figures/fem_free_surface{,_quick}{,_TAG}.png/.json/.md.
"""

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

from csplow import load_scene
from csplow.analysis import summarize
from csplow.errors import SimulationError
from csplow.fem import run

ROOT = Path(__file__).resolve().parents[1]


def scene_for(top, phi0, h, travel, quick, sets=(), scene="paper-bulk"):
    sc = load_scene(scene).with_overrides(list(sets))
    d = sc.plate.depth
    ch = {"model": "fem", "material.phi0": phi0, "fem.mesh_h": h, "fem.top": top, "drag.distance": travel * d}
    if quick:
        ch.update({"fem.max_steps": 8, "fem.initial_outer": 5})
    return sc.with_values(ch)


def one(top, phi0, h, travel, quick, sets=(), scene="paper-bulk"):
    sc = scene_for(top, phi0, h, travel, quick, sets, scene)
    d = sc.plate.depth
    t0 = time.perf_counter()
    try:
        r = run(sc)
    except SimulationError as exc:
        return {"top": top, "failed": str(exc)[:400], "seconds": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    s = summarize(r)
    Fn = r.F_x / sc.force_scale
    travel_d = r.x / d
    half = travel_d >= 0.5 * travel_d[-1]
    th = np.asarray(r.theta_deg, float)
    ex = r.extra
    out = {
        "top": top, "scene": scene, "phi0": phi0, "mesh_h_d": h, "spill_height_m": sc.bed.spill_height,
        "travel_d": float(travel_d[-1]), "steps": r.cost["steps"],
        "elements": r.cost["elements"],
        "F_mean_N": s["mean_force_N"], "sigma_F_N": s["sigma_F_N"],
        "F_mean_rho_g_W_d2": s.get("mean_force_over_rho_g_W_d2"),
        "sigma_F_rho_g_W_d2": s.get("sigma_F_over_rho_g_W_d2"),
        "F_half_mean_rho_g_W_d2": float(Fn[half].mean()), "F_half_std_rho_g_W_d2": float(Fn[half].std()),
        "delta_A_over_AP": r.delta_A_over_AP,
        "theta_min_deg": float(np.nanmin(th)), "theta_max_deg": float(np.nanmax(th)),
        "theta_half_min_deg": float(np.nanmin(th[half])), "theta_half_max_deg": float(np.nanmax(th[half])),
        "stationary_fraction": s["stationary_fraction"],
        "delta_L_over_d": s["delta_L_over_d"], "n_positive_crossings": s["n_positive_crossings"],
        "mean_phi_final": ex["mean_phi_final"], "phi_final_range": ex["phi_final_range"],
        "solid_mass_balance_defect": ex["solid_mass_balance_defect"],
        "wall_seconds": wall, "wall_per_step_s": wall / r.cost["steps"],
        "solve_seconds": r.cost["solve_seconds"], "pointwise_seconds": r.cost["pointwise_seconds"],
        "remesh_seconds": r.cost.get("remesh_seconds", 0.0), "alg2_iterations": r.cost["nonlinear_iterations"],
        "iterations_per_step": ex["iterations_per_step"],
        "series": {"travel_d": travel_d.tolist(), "F": Fn.tolist(), "theta_deg": th.tolist(),
                   "front_ahead_d": ((r.eta_m - r.x) / d).tolist(), "eta_lab_d": (r.eta_m / d).tolist()},
    }
    if top == "moving":
        out.update({k: ex[k] for k in ("surface_x_d", "surface_h_d", "surface_h_history_d", "surface_h_max_d",
                                       "spill_height_d", "spilled_solid_d2", "top_solid_out_d2",
                                       "top_solid_in_d2", "domain_area_change_d2", "solid_in_d2")})
        # Delta A / A_P with the DEM's convention for what left through the top (its solid at phi0, not
        # its dilated volume): the two differ by the dilation of the spilled material
        top_dil = ((ex["top_volume_out_d2"] - ex["top_volume_in_d2"])
                   - (ex["top_solid_out_d2"] - ex["top_solid_in_d2"]) / phi0)
        out["delta_A_over_AP_spill_at_phi0"] = r.delta_A_over_AP - top_dil / float(travel_d[-1])
        # kinematic residual: solid that crossed the discrete surface away from the capped columns
        out["top_residual_solid_d2"] = ex["top_solid_out_d2"] - ex["spilled_solid_d2"] + ex["top_solid_in_d2"]
    return out


def table(rows, cmd):
    lines = [f"Fixed vs moving top (`{cmd}`)", "",
             "| top | F/(ρgWd²) mean (σ_F) | 2nd half mean ± std | ΔA/A_P | θ range [°] (2nd half) | stationary "
             "fraction | surface max / spill [d] | spilled solid [d²] | wall s/step (remesh) | ALG2 it. | outcome |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "failed" in r:
            lines.append(f"| {r['top']} | | | | | | | | | | failed: {r['failed'][:120]} |")
            continue
        surf = (f"{r['surface_h_max_d']:.3f} / {r['spill_height_d']:.3f}" if r["top"] == "moving" else "0 (flat)")
        spill = f"{r['spilled_solid_d2']:.3f}" if r["top"] == "moving" else "all lifted"
        rem = r["remesh_seconds"] / r["steps"]
        lines.append(
            f"| {r['top']} | {r['F_mean_rho_g_W_d2']:.3f} ({r['sigma_F_rho_g_W_d2']:.3f}) | "
            f"{r['F_half_mean_rho_g_W_d2']:.3f} ± {r['F_half_std_rho_g_W_d2']:.3f} | {r['delta_A_over_AP']:+.4f} | "
            f"{r['theta_min_deg']:.1f}–{r['theta_max_deg']:.1f} ({r['theta_half_min_deg']:.1f}–"
            f"{r['theta_half_max_deg']:.1f}) | {r['stationary_fraction']:.2f} | {surf} | {spill} | "
            f"{r['wall_per_step_s']:.1f} ({rem:.1f}) | {r['alg2_iterations']} | ran {r['travel_d']:.2f} d |")
    return "\n".join(lines) + "\n"


def figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    for r in rows:
        if "failed" in r:
            continue
        s = r["series"]
        ax[0, 0].plot(s["travel_d"], s["F"], "o-", ms=3, label=f"{r['top']} top")
        ax[0, 1].plot(s["travel_d"], s["theta_deg"], "o-", ms=3, label=r["top"])
        ax[1, 0].plot(s["travel_d"], s["eta_lab_d"], "o-", ms=3, label=f"{r['top']}: front (lab)")
        if r["top"] == "moving":
            x = np.array(r["surface_x_d"])
            hist = r["surface_h_history_d"]
            k = np.unique(np.linspace(0, len(hist) - 1, 6).round().astype(int))
            for i in k:
                ax[1, 1].plot(x, hist[i], label=f"travel {s['travel_d'][min(i, len(s['travel_d']) - 1)]:.2f} d")
            ax[1, 1].axhline(r["spill_height_d"], color="k", ls="--", lw=0.8, label="spill height")
    if ax[1, 0].lines:
        tt = np.array(ax[1, 0].lines[0].get_xdata())
        ax[1, 0].plot(tt, tt, "k:", lw=0.8, label="plate")
    ax[0, 0].set(xlabel="plate travel / d", ylabel="F / (ρ g W d²)", title="drag force")
    ax[0, 1].set(xlabel="plate travel / d", ylabel="θ [deg]", title="band angle")
    ax[1, 0].set(xlabel="plate travel / d", ylabel="η / d (lab frame)",
                 title="flow front at half depth (flat = fixed in the material)")
    ax[1, 1].set(xlabel="x / d (ahead of the plate)", ylabel="h / d", title="moving top: surface profile",
                 xlim=(0, 3))
    for a in ax.ravel():
        if a.lines:
            a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--phi0", type=float, default=0.619)
    ap.add_argument("--h", type=float, default=None, help="mesh_h in d (default 0.125; quick 0.25)")
    ap.add_argument("--travel", type=float, default=3.0, help="plate travel in d")
    ap.add_argument("--tops", nargs="+", default=["fixed", "moving"])
    ap.add_argument("--scene", default="paper-bulk", help="shipped scene (default paper-bulk)")
    ap.add_argument("--set", dest="sets", action="append", default=[], help="extra scene override key=value")
    ap.add_argument("--tag", default="", help="suffix of the output names")
    a = ap.parse_args(argv)
    h = a.h if a.h is not None else (0.25 if a.quick else 0.125)
    rows = []
    t0 = time.perf_counter()
    for top in a.tops:
        r = one(top, a.phi0, h, a.travel, a.quick, a.sets, a.scene)
        rows.append(r)
        skip = ("series", "surface_h_history_d", "iterations_per_step", "surface_x_d", "surface_h_d")
        print(json.dumps({k: v for k, v in r.items() if k not in skip}), flush=True)
    cmd = "python validation/fem_free_surface.py" + (" --quick" if a.quick else "")
    if a.phi0 != 0.619 or a.h is not None or a.travel != 3.0:
        cmd += f" --phi0 {a.phi0} --h {h} --travel {a.travel}"
    cmd += f" --scene {a.scene}" if a.scene != "paper-bulk" else ""
    cmd += "".join(f" --set {s}" for s in a.sets) + (f" --tag {a.tag}" if a.tag else "")
    stem = "fem_free_surface" + ("_quick" if a.quick else "") + (f"_{a.tag}" if a.tag else "")
    fig_dir = ROOT / "docs" / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    # which solver produced the numbers (alg2.py is being changed by others: its content hash)
    alg2 = ROOT / "csplow" / "fem" / "alg2.py"
    sha = hashlib.sha1(alg2.read_bytes()).hexdigest()[:12] if alg2.exists() else None
    (fig_dir / f"{stem}.json").write_text(json.dumps({"command": cmd, "alg2_sha1": sha, "runs": rows,
                                                      "total_seconds": time.perf_counter() - t0}, indent=1))
    (fig_dir / f"{stem}.md").write_text(table(rows, cmd))
    figure(rows, fig_dir / f"{stem}.png")
    print(table(rows, cmd))
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
