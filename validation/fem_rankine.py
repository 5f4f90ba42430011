"""Rankine passive benchmark: the FEM's force per mesh level, error and observed order.

    python validation/fem_rankine.py [--levels 0.1 0.05 0.025] [--incompressible-levels 0.1 0.05]

Exact: F/W = 1/2 rho g d^2 (1 + sin phi')/(1 - sin phi') = 3 x 1/2 rho g d^2 (mu = sin phi' = 0.5).
Two materials on the same meshes, spaces, boundary conditions and consistent reaction:
- associated flow (tr D = mu gamma_dot, csplow.fem.limit): the limit theorems hold, the bounds meet,
  Rankine's force is the exact collapse load -> error and observed order;
- the retaining-wall scene as it is (incompressible, psi = 0, the plow's ALG2): Rankine's force is
  only an upper bound (Radenkovic); Davis's tan phi* = sin phi' gives the lower bound
  K* = (1 + sin phi*)/(1 - sin phi*) = 2.618 (0.873 of Rankine).
Writes docs/figures/fem_rankine.json.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np

from csplow import load_scene
from csplow.fem.alg2 import ALG2
from csplow.fem.law import Law
from csplow.fem.limit import solve_associated
from csplow.fem.problem import PlowProblem


def rankine_level(h, iters, r0=1.0, relax=0.1, tol=1e-4, length=3.0, grading=4.0, tip_ratio=8.0, delta=1e-3, outer=0, outer_tol=1e-3):
    sc = load_scene("retaining-wall")
    m = sc.material
    phi0 = m.phi0
    pb = PlowProblem(h=h, grading=grading, length=length, depth=sc.bed.depth / sc.plate.depth,
                     tip_ratio=tip_ratio)
    law = Law.from_scene(sc)
    t0 = time.perf_counter()
    s = ALG2(pb, law, r0=r0, relax=relax, tol=tol, max_iter=iters, phi_ref=phi0, delta=delta)
    st = s.initial_state()
    phi = np.full(pb.disc.nel, phi0)
    if outer:
        # held yield pressure, relaxed between convex solves (the plow's scheme), until the force
        # changes by less than outer_tol between updates
        s.lag_pressure = True
        st["py"] = 2.0 * phi0 * np.maximum(-pb.zq, 0.0)
        F_prev, n_outer, total = None, 0, 0
        for n_outer in range(1, outer + 1):
            st, info = s.solve(phi, st)
            total += info["iterations"]
            if F_prev is not None and abs(info["F_x"] - F_prev) < outer_tol * abs(F_prev):
                break
            F_prev = info["F_x"]
        info["iterations"] = total
        info["outer"] = n_outer
    else:
        st, info = s.solve(phi, st)
    exact = 0.5 * phi0 * (1 + m.mu_s) / (1 - m.mu_s)
    hist = info["history"]
    Fs = np.array([hh[3] for hh in hist])
    tail = Fs[-max(1, len(Fs) // 5):]  # the last fifth of the iterations
    return {"outer_updates": info.get("outer", 0), "h": h, "elements": int(pb.disc.nel), "dofs": int(pb.disc.nu + pb.disc.np_), "iterations": info["iterations"],
            "converged": info["converged"], "residual": hist[-1][1], "F_over_exact": info["F_x"] / exact,
            "F_over_exact_with_toe": info.get("F_x_toe", np.nan) / exact,
            "F_tail_spread": float((tail.max() - tail.min()) / exact), "seconds": time.perf_counter() - t0,
            "t_solve": info["t_solve"], "t_pointwise": info["t_pointwise"]}


def associated_level(h, tol=1e-4, force_tol=1e-5, r0=1.0, length=3.0, grading=4.0, tip_ratio=8.0):
    sc = load_scene("retaining-wall")
    m = sc.material
    pb = PlowProblem(h=h, grading=grading, length=length, depth=sc.bed.depth / sc.plate.depth, tip_ratio=tip_ratio)
    res = solve_associated(pb, m.mu_s, m.phi0, r0=r0, tol=tol, max_iter=40000, force_tol=force_tol)
    exact = 0.5 * m.phi0 * (1 + m.mu_s) / (1 - m.mu_s)
    return {"flow": "associated", "h": h, "elements": int(pb.disc.nel), "iterations": res["iterations"],
            "converged": res["converged"], "residual": res["history"][-1][1], "F_over_exact": res["F_x"] / exact,
            "seconds": res["seconds"]}


def davis_lower_bound(mu):
    """K*/K_p with Davis's reduced friction for psi = 0: sin phi* = tan phi*/sqrt(1 + tan^2), tan phi* = mu."""
    s_star = mu / np.sqrt(1.0 + mu**2)
    return ((1 + s_star) / (1 - s_star)) / ((1 + mu) / (1 - mu))


def observed_orders(rows):
    out = []
    for i in range(1, len(rows)):
        e0, e1 = abs(rows[i - 1]["F_over_exact"] - 1), abs(rows[i]["F_over_exact"] - 1)
        out.append(float(np.log(e0 / e1) / np.log(rows[i - 1]["h"] / rows[i]["h"])) if e1 > 0 else np.inf)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--levels", type=float, nargs="+", default=[0.1, 0.05, 0.025],
                    help="mesh levels h/d of the associated (exact) series")
    ap.add_argument("--incompressible-levels", type=float, nargs="*", default=[0.1, 0.05])
    ap.add_argument("--iters", type=int, default=4000)
    ap.add_argument("--delta", type=float, default=1e-3)
    ap.add_argument("--tol", type=float, default=1e-4, help="residual tolerance of the associated solves")
    ap.add_argument("--force-tol", type=float, default=1e-5, help="force change per 50 iterations, relative")
    a = ap.parse_args(argv)
    assoc = []
    for h in a.levels:
        r = associated_level(h, tol=a.tol, force_tol=a.force_tol)
        assoc.append(r)
        print(json.dumps(r, default=float), flush=True)
    for h, o in zip(a.levels[1:], observed_orders(assoc)):
        print(f"associated h={h}: error {abs(assoc[[r['h'] for r in assoc].index(h)]['F_over_exact'] - 1):.2e}, "
              f"observed order {o:.2f}")
    incomp = []
    for h in a.incompressible_levels:
        r = rankine_level(h, a.iters, relax=0.1, delta=a.delta, outer=0)
        r["flow"] = "incompressible"
        incomp.append(r)
        print(json.dumps(r, default=float), flush=True)
    mu = load_scene("retaining-wall").material.mu_s
    print(f"incompressible bounds: Davis {davis_lower_bound(mu):.3f} <= F/F_Rankine <= 1")
    out = Path(__file__).resolve().parents[1] / "docs" / "figures" / "fem_rankine.json"
    out.write_text(json.dumps({"associated": assoc, "associated_orders": observed_orders(assoc),
                               "incompressible": incomp, "davis_lower_bound": davis_lower_bound(mu)},
                              indent=1, default=float))


if __name__ == "__main__":
    main()
