"""How the FEM plow's results depend on the nonlinear tolerance (docs/fem.md "Nonlinear solver").

    python validation/fem_tolerance.py [--quick] [--phi0 0.58 0.62] [--tol 1e-2 3e-3 1e-3 3e-4]
                                       [--distance 4]

Two measurements on the paper-bulk scene with the FEM (its [fem] defaults otherwise):

1. the march at each tolerance: the plate force F/(rho g W d^2) per step, its mean and standard
   deviation over the second half of the drag, Delta A / A_P and the ALG2 iterations;
2. the per-step solver error at each tolerance >= 1e-3: at every 20th solve (the initial-state
   updates included) the same warm-started solve is repeated at 1e-5 (from the same state, so the march itself is not changed) and the relative force
   difference (F_tol - F_1e-5)/F_1e-5 is recorded.

The two answer different questions: (2) is the error of one quasi-static solve; (1) adds how that
error, step after step, moves the trajectory of the march (the held yield pressure of each step comes
from the step before).

--quick: h = 0.14 d, 1 d of drag, tolerances 1e-2 and 1e-3, phi0 = 0.62 only, the per-step check
against 1e-4 at every 10th solve (about 1 min).
Writes docs/figures/fem_tolerance{,_quick}.{json,md,png}.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import numpy as np

from csplow import load_scene
from csplow.fem import alg2, run

ROOT = Path(__file__).resolve().parents[1]
FINE = 1e-5


def march(phi0, tol, distance, quick, every=20, fine_tol=FINE):
    """One run at ``tol``; every ``every``-th solve is repeated at FINE from the same state (the march
    goes on from the tol solution); every = 0: no repetition."""
    orig = alg2.ALG2.solve
    calls, checks = [0], []

    def solve(self, phi, state, *a, **k):
        calls[0] += 1
        st0 = copy.deepcopy(state) if every and calls[0] % every == every // 2 else None
        out = orig(self, phi, state, *a, **k)
        if st0 is not None:
            t, m = self.tol, self.max_iter
            self.tol, self.max_iter = fine_tol, 50000
            try:
                _, fine = orig(self, phi, st0, *a, **k)
            finally:
                self.tol, self.max_iter = t, m
            checks.append({"solve": calls[0], "F_tol": out[1]["F_x"], "F_fine": fine["F_x"],
                           "fine_converged": bool(fine["converged"]), "fine_iterations": fine["iterations"],
                           "rel": (out[1]["F_x"] - fine["F_x"]) / fine["F_x"]})
        return out

    sc = load_scene("paper-bulk")
    d = sc.plate.depth
    ch = {"model": "fem", "material.phi0": phi0, "drag.distance": distance * d, "fem.tolerance": tol}
    if quick:
        ch["fem.mesh_h"] = 0.14
    sc = sc.with_values(ch)
    alg2.ALG2.solve = solve
    t0 = time.perf_counter()
    try:
        r = run(sc)
    finally:
        alg2.ALG2.solve = orig
    Fn = r.F_x / sc.force_scale
    half = r.x >= 0.5 * r.x[-1]
    rel = [c["rel"] for c in checks]
    return {"phi0": phi0, "tol": tol, "F_mean": float(Fn[half].mean()), "F_std": float(Fn[half].std()),
            "dA_AP": r.delta_A_over_AP, "iterations": r.cost["nonlinear_iterations"], "steps": r.cost["steps"],
            "seconds": time.perf_counter() - t0, "x_d": [float(x) for x in r.x / d],
            "F": [float(f) for f in Fn], "per_step_checks": checks,
            "per_step_max_abs_rel": float(np.max(np.abs(rel))) if rel else None,
            "per_step_mean_rel": float(np.mean(rel)) if rel else None}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--phi0", type=float, nargs="+", default=None)
    ap.add_argument("--tol", type=float, nargs="+", default=None)
    ap.add_argument("--distance", type=float, default=None, help="drag in d (default 4; quick 1)")
    a = ap.parse_args(argv)
    phis = a.phi0 or ([0.62] if a.quick else [0.58, 0.62])
    tols = a.tol or ([1e-2, 1e-3] if a.quick else [1e-2, 3e-3, 1e-3, 3e-4])
    dist = a.distance or (1.0 if a.quick else 4.0)
    rows = []
    for phi0 in phis:
        for tol in tols:
            r = march(phi0, tol, dist, a.quick, every=(10 if a.quick else 20) if tol >= 1e-3 else 0,
                      fine_tol=1e-4 if a.quick else FINE)
            rows.append(r)
            print(json.dumps({k: v for k, v in r.items() if k not in ("x_d", "F", "per_step_checks")}), flush=True)
    stem = "fem_tolerance" + ("_quick" if a.quick else "")
    fig = ROOT / "docs" / "figures"
    fig.mkdir(parents=True, exist_ok=True)
    (fig / f"{stem}.json").write_text(json.dumps(rows, indent=1))
    cmd = "python validation/fem_tolerance.py" + (" --quick" if a.quick else "")
    L = [f"Tolerance study (`{cmd}`; paper-bulk, FEM defaults{', h = 0.14 d' if a.quick else ''}, "
         f"{dist:g} d of drag; per-step error: every {10 if a.quick else 20}th solve repeated at {1e-4 if a.quick else FINE:g}, for tolerances ≥ 1e-3)", "",
         "| φ0 | tolerance | F/ρgWd² mean (2nd half) | std | ΔA/A_P | ALG2 it. (per step) | s | per-step force error: max \\|rel\\| (mean) |",
         "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pe = (f"{r['per_step_max_abs_rel']:.1e} ({r['per_step_mean_rel']:+.1e})"
              if r["per_step_max_abs_rel"] is not None else "—")
        L.append(f"| {r['phi0']:.3f} | {r['tol']:g} | {r['F_mean']:.3f} | {r['F_std']:.3f} | {r['dA_AP']:+.4f} | "
                 f"{r['iterations']} ({r['iterations'] / r['steps']:.0f}) | {r['seconds']:.0f} | {pe} |")
    (fig / f"{stem}.md").write_text("\n".join(L) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f, ax = plt.subplots(1, len(phis), figsize=(4.8 * len(phis), 3.6), squeeze=False)
    for k, phi0 in enumerate(phis):
        for r in (r for r in rows if r["phi0"] == phi0):
            ax[0, k].plot(r["x_d"], r["F"], label=f"tol {r['tol']:g}")
        ax[0, k].set_title(rf"$\phi_0 = {phi0:g}$")
        ax[0, k].set_xlabel("plate travel / d")
        ax[0, k].set_ylabel(r"$F / \rho g W d^2$")
        ax[0, k].legend(fontsize=8)
    f.tight_layout()
    f.savefig(fig / f"{stem}.png", dpi=150)
    print(f"wrote {fig / stem}.{{json,md,png}}")


if __name__ == "__main__":
    main()
