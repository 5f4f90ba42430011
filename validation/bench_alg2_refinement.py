r"""ALG2's Stokes solves with and without PARDISO's iterative refinement: what the refinement costs and buys.

Question. Step 1 of every ALG2 iteration is one back-substitution with the run's single PARDISO
factorisation. Each factorisation is checked on one random right-hand side; where its relative residual
exceeds ``csplow.fem.alg2.SOLVE_CHECK`` PARDISO's refinement is switched on (two more back-substitutions
per solve) or, failing that, SuperLU takes over. Without refinement PARDISO leaves 0.5-4·10⁻⁶ on most of the
plow's meshes: with the old threshold of 10⁻⁶ most runs were refined, with 10⁻⁵ (now) most are not.
Does the refinement change the answer by anything the nonlinear tolerance does not already exceed?

Method. The paper-bulk plow with the local law (fixed top, Δt = h/4) is run three times from the same
start: (a) refined (threshold 10⁻⁶), (b) unrefined (threshold 10⁻⁵), (c) refined with half the nonlinear
tolerance — the scale of the march's own path sensitivity (docs/fem.md "What the tolerance buys").
Reported: each run's CPU, ALG2 iterations, the check's residual and which remedy the factorisation got,
and the step-by-step relative force difference of (b) and (c) from (a) (maximum and median), and σ_F
over the second half.

Run alone:  python validation/bench_alg2_refinement.py [--h 0.05] [--phi0 0.62] [--distance 1]
Writes:     docs/figures/bench_alg2_refinement.{json,md}
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from csplow import load_scene
from csplow.fem import alg2, run

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
CASES = (("refined", 1e-6, 1.0), ("unrefined", 1e-5, 1.0), ("refined, tolerance / 2", 1e-6, 0.5))


def one(h, phi0, distance_d, check, tol_factor):
    sc = load_scene("paper-bulk")
    sc = sc.with_values({"model": "fem", "material.phi0": phi0, "fem.mesh_h": h, "fem.time_step": h / 4,
                         "drag.distance": distance_d * sc.plate.depth, "fem.tolerance": tol_factor * sc.fem.tolerance})
    fact = {}

    def first(step):
        if step.n == 0:
            f = step.solver.solver.fact
            fact.update(remedy=f.fallback or "none", residual=f.residual)

    saved, alg2.SOLVE_CHECK = alg2.SOLVE_CHECK, check
    c0 = time.process_time()
    try:
        r = run(sc, on_step=first)
    finally:
        alg2.SOLVE_CHECK = saved
    F = r.F_x / sc.force_scale
    return {"check": check, "tolerance": sc.fem.tolerance, "cpu_s": time.process_time() - c0,
            "iterations": int(r.cost["nonlinear_iterations"]), "steps": int(r.cost["steps"]), **fact,
            "F": [float(f) for f in F], "sigma_F": float(F[len(F) // 2:].std()), "F_mean": float(F.mean())}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--h", type=float, default=0.05, help="mesh size in d (default 0.05)")
    ap.add_argument("--phi0", type=float, default=0.62)
    ap.add_argument("--distance", type=float, default=1.0, help="drag in d (default 1)")
    a = ap.parse_args(argv)
    if a.h <= 0 or a.distance <= 0 or not 0.4 < a.phi0 < 0.7:
        ap.error("--h and --distance are > 0 (in d); --phi0 is a packing fraction in (0.4, 0.7)")
    rows = []
    for name, check, tf in CASES:
        row = {"case": name, **one(a.h, a.phi0, a.distance, check, tf)}
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "F"}), flush=True)
    F0 = np.array(rows[0]["F"])
    for row in rows[1:]:
        rel = np.abs(np.array(row["F"]) - F0) / np.abs(F0)
        row["max_rel_dF"], row["median_rel_dF"] = float(rel.max()), float(np.median(rel))
    cmd = f"python validation/bench_alg2_refinement.py --h {a.h:g} --phi0 {a.phi0:g} --distance {a.distance:g}"
    meta = {"command": cmd, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "scene": "paper-bulk",
            "law": "local", "h": a.h, "phi0": a.phi0, "distance_d": a.distance}
    FIG.mkdir(parents=True, exist_ok=True)
    (FIG / "bench_alg2_refinement.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = [f"ALG2's solves refined or not (`{cmd}`, {meta['date']}; paper-bulk, local law, Δt = h/4, one core)", "",
             "| case | check | tolerance | remedy (residual after it) | CPU s | ALG2 it. | σ_F | force vs refined: max (median) rel. |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        dF = f"{r['max_rel_dF']:.1e} ({r['median_rel_dF']:.1e})" if "max_rel_dF" in r else "—"
        lines.append(f"| {r['case']} | {r['check']:g} | {r['tolerance']:g} | {r['remedy']} ({r['residual']:.1e}) | "
                     f"{r['cpu_s']:.0f} | {r['iterations']} | {r['sigma_F']:.5f} | {dF} |")
    (FIG / "bench_alg2_refinement.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
