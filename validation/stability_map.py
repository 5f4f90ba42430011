"""The stability map: where each method converges, converges slowly or fails, measured.

Rows (each measured here, on the machine that runs it):

- Newton on the regularised viscosity η = μ p_y/√(γ̇² + δ²) (csplow/fem/newton.py, CCR × P1DG),
  retaining wall (μ = 0.5, φ = 0.6), uniform criss-cross meshes 2 d × 1 d: the smallest δ that the
  δ-continuation (÷10, retried with ÷√10, ÷10^¼ … down to ÷1.5; 40 iterations per level; residual
  tolerance 1e-8) reaches on each level, for the held Rankine yield pressure (convex) and for the probe's
  coupled pressure p_y = max(p, 10⁻³) (DESIGN.md §4: 1e-4 at 448 elements, 1e-3 at 1.8k, 0.11 at 7.2k
  with Taylor-Hood);
- ALG2 (csplow/fem/alg2.py) on the same levels and the same held yield pressure, δ = 0: iterations to
  the residual ‖D'u − q‖/‖D'u‖ < 1e-3, 1e-4, 1e-5;
- φ transport (csplow/fem/transport.py): explicit upwind steps at Courant numbers 0.5-5 taken as one
  step (bypassing the sub-stepping) against ``Transport.advance`` (sub-steps): the range of φ;
- DEM velocity Verlet (csplow/dem): a hexagonal crystal of equal disks (kn = 2e4, undamped, frozen
  top and bottom rows, periodic in x) at dt/dt_limit = 0.8-1.1, frictionless and with μ = 0.5
  (kt = 2/7 kn): bounded or blown up in 10⁴ steps;
- well-posedness (csplow/wellposedness.py): λ_max/k² at k = 10², 10⁴/d_g for I = 10⁻³ and 2.

Run alone:  python validation/stability_map.py [--quick]      (--quick: the two coarse levels, < 60 s)
            (--replot: redraw the table and the figure from the stored json)
Writes:     docs/figures/stability_map{,_quick}.json, .png and .md (the markdown table)
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MU, PHI = 0.5, 0.6
PROBE_TH = [(448, 1e-4), (1800, 1e-3), (7200, 0.11)]   # DESIGN.md §4, Taylor-Hood, coupled pressure


def wall(h):
    from csplow.fem.problem import PlowProblem

    return PlowProblem(h=h, grading=1.0, length=2.0, depth=1.0, tip_ratio=1.0)


def newton_level(pb, pressure, target):
    from csplow.fem.newton import RegularisedNewton

    nw = RegularisedNewton(pb, MU, PHI, pressure=pressure, tol=1e-8, max_iter=40)
    t0 = time.perf_counter()
    out = nw.continuation(1.0, target, factor=10.0, min_factor=1.5, raise_on_failure=False)
    secs = time.perf_counter() - t0
    exact = 0.5 * PHI * (1 + MU) / (1 - MU)
    fail = out["failure"]
    conv = [lv for lv in out["levels"] if lv.converged]
    row = {"elements": pb.disc.nel, "h": pb.h, "pressure": pressure, "delta_min": out["delta"],
           "reached_target": out["reached_target"], "target": target,
           "F_over_rankine": None if out["delta"] is None else out["F_x"] / exact,
           "levels": [{"delta": lv.delta, "converged": lv.converged, "iterations": lv.iterations,
                       "final_residual": lv.history[-1], "contrast": lv.contrast} for lv in out["levels"]],
           "newton_iterations": int(sum(lv.iterations for lv in out["levels"])),
           "iterations_per_converged_level": float(np.mean([lv.iterations for lv in conv])) if conv else None,
           "factorisations": nw.factorisations, "seconds": secs,
           "failure": None if fail is None else str(fail).split("Cause: ")[-1],
           "failed_at": None if fail is None else fail.delta_failed,
           # how the last failed level stopped: the smallest residual it reached
           "failed_level_best_residual": None if fail is None else float(min(fail.history))}
    return row, nw.p_y


def alg2_level(pb, p_y, max_iter):
    from csplow import load_scene
    from csplow.fem.alg2 import ALG2
    from csplow.fem.law import Law

    law = Law.from_scene(load_scene("retaining-wall"))
    s = ALG2(pb, law, r0=1.0, tol=1e-5, max_iter=max_iter, phi_ref=PHI, delta=0.0)
    s.lag_pressure = True
    st = s.initial_state()
    st["py"] = p_y.copy()
    first = {}

    def cb(it, res, dF, Fx):
        for tol in (1e-3, 1e-4, 1e-5):
            if res < tol and tol not in first:
                first[tol] = it

    t0 = time.perf_counter()
    st, info = s.solve(np.full(pb.disc.nel, PHI), st, callback=cb)
    exact = 0.5 * PHI * (1 + MU) / (1 - MU)
    return {"elements": pb.disc.nel, "h": pb.h, "converged_1e-5": bool(info["converged"]),
            "iterations": info["iterations"], "final_residual": info["history"][-1][1],
            "iterations_to": {f"{k:g}": v for k, v in sorted(first.items(), reverse=True)},
            "F_over_rankine": info["F_x"] / exact, "seconds": time.perf_counter() - t0}


def transport_rows():
    from csplow.fem.discrete import Discretisation
    from csplow.fem.mesh import rectangle_mesh
    from csplow.fem.transport import Transport

    m = rectangle_mesh(20, 20)
    D = Discretisation(m)
    F = D.face_fluxes(D.velocity_dofs(lambda x: np.array([0.5 + x[1], 0.0 * x[0]])))
    tr = Transport(m)
    xc, zc = m.p[0, m.t].mean(0), m.p[1, m.t].mean(0)
    phi0 = 0.58 + 0.04 * np.exp(-((xc - 0.6) ** 2 + (zc - 0.5) ** 2) / 0.01)
    lo, hi = 0.58, 0.62
    dt1 = tr.max_dt(F, 1.0)                      # Courant number 1
    T = 40 * dt1
    rows = []
    for C in (0.5, 0.9, 1.0, 1.5, 2.0, 5.0):
        n = int(round(T / (C * dt1)))
        phi = phi0.copy()
        for _ in range(n):
            phi, _, _ = tr.step(phi, F, C * dt1, 0.6)
        phs, nsub = phi0.copy(), 0
        for _ in range(n):
            phs, _, _, k = tr.advance(phs, F, C * dt1, 0.6, cfl=0.5)
            nsub += k
        rows.append({"courant": C, "steps": n, "single_step_range": [float(phi.min()), float(phi.max())],
                     "single_step_bounded": bool(phi.min() >= lo - 1e-12 and phi.max() <= hi + 1e-12),
                     "advance_substeps_per_step": nsub / n,
                     "advance_range": [float(phs.min()), float(phs.max())],
                     "advance_bounded": bool(phs.min() >= lo - 1e-12 and phs.max() <= hi + 1e-12)})
    return rows


def dem_rows(quick):
    from csplow.dem import units
    from csplow.dem.engine import FROZEN, DiskSystem
    from csplow.errors import SimulationError

    kn = 2e4
    lim = units.stability_limit(kn, 1.0)
    nx, ny, a = 12, 10, 0.999
    xs, ys, kind = [], [], []
    for j in range(ny):
        for i in range(nx):
            xs.append(i * a + (0.5 * a if j % 2 else 0.0))
            ys.append(j * a * np.sqrt(3) / 2)
            kind.append(FROZEN if j in (0, ny - 1) else 0)
    xs, ys, kind = np.array(xs), np.array(ys), np.array(kind)
    mob = kind == 0
    fracs = (0.9, 0.95, 0.99, 1.02, 1.1) if quick else (0.7, 0.8, 0.9, 0.93, 0.95, 0.97, 0.99, 1.0, 1.02, 1.05, 1.1)
    rows = []
    for mu in (0.0, 0.5):
        for f in fracs:
            rng = np.random.default_rng(1)
            n = xs.size
            s = DiskSystem(np.ones(n), xs, ys, kind=kind, kn=kn, gn=0.0, mu=mu, dt=f * lim, g=0.0, Lx=nx * a,
                           check_dt=False, vx=1e-2 * rng.standard_normal(n) * mob,
                           vy=1e-2 * rng.standard_normal(n) * mob, w=1e-2 * rng.standard_normal(n) * mob)
            s.run(1)
            E0 = s.kinetic_energy()
            Emax, status = E0, "bounded"
            try:
                for _ in range(100):
                    s.run(100)
                    Emax = max(Emax, s.kinetic_energy())
            except SimulationError:
                status = f"blew up at step {s.step}"
            refused = False
            try:
                units.check_time_step(f * lim, kn, 1.0, kt=s.kt if mu > 0 else 0.0)
            except Exception:
                refused = True
            rows.append({"mu": mu, "dt_over_limit": f, "ke_growth": Emax / E0, "status": status,
                         "grows": bool(Emax / E0 > 10.0 or status != "bounded"), "refused_by_check": refused})
    return rows, lim


def wellposed_rows(quick):
    from csplow.wellposedness import max_growth_rate

    na = 31 if quick else 91
    rows = []
    for law in ("incompressible", "critical-state", "nonlocal"):
        for I in (1e-3, 2.0):
            lam = {k: max_growth_rate(k, I, law, n_angles=na) for k in (1e2, 1e4)}
            rows.append({"law": law, "I": I, "lambda_k1e2": lam[1e2], "lambda_k1e4": lam[1e4],
                         "lambda_over_k2_k1e4": lam[1e4] / 1e8,
                         "unbounded": bool(lam[1e4] > 0 and lam[1e4] / max(lam[1e2], 1e-300) > 1e3)})
    return rows


def fmt(x, nd=2):
    return "—" if x is None else f"{x:.{nd}g}"


def markdown(res):
    L = []
    L.append(f"Stability map ({'quick' if res['quick'] else 'full'}: `{res['command']}`, {res['date']}, "
             f"{res['seconds']:.0f} s)\n")
    L.append("Newton on η = μ p_y/√(γ̇² + δ²), CCR × P1DG, retaining wall, δ-continuation (tolerance 1e-8):\n")
    L.append("| elements | yield pressure | smallest δ reached [v/d] | failed at δ | F/F_Rankine there | Newton it. "
             "(per converged level) | s | how the failed level stopped |")
    L.append("|---|---|---|---|---|---|---|---|")
    for r in res["newton"]:
        best = r.get("failed_level_best_residual")
        if best is None:
            stop = "reached the target"
        elif best < 1e-6:
            stop = f"residual floor {best:.1e} (accuracy of the Newton correction)"
        else:
            stop = f"residual stuck at {best:.1e} (outside Newton's region of convergence)"
        L.append(f"| {r['elements']} | {r['pressure']} | {fmt(r['delta_min'])} | {fmt(r['failed_at'])} | "
                 f"{fmt(r['F_over_rankine'], 4)} | {r['newton_iterations']} ({fmt(r['iterations_per_converged_level'])}) | "
                 f"{r['seconds']:.0f} | {stop} |")
    L.append("\nALG2, held yield pressure (the same p_y as Newton's held rows), δ = 0:\n")
    L.append("| elements | it. to 1e-3 | it. to 1e-4 | it. to 1e-5 | final residual | F/F_Rankine | s |")
    L.append("|---|---|---|---|---|---|---|")
    for r in res["alg2"]:
        it = r["iterations_to"]
        L.append(f"| {r['elements']} | {it.get('0.001', '—')} | {it.get('0.0001', '—')} | {it.get('1e-05', '—')} | "
                 f"{r['final_residual']:.1e} | {r['F_over_rankine']:.4f} | {r['seconds']:.0f} |")
    L.append("\nφ transport, explicit upwind (20 × 20 criss-cross, u = (0.5 + z, 0), φ ∈ [0.58, 0.62]):\n")
    L.append("| Courant | one explicit step: φ range | bounded | advance(): sub-steps per step, φ range | bounded |")
    L.append("|---|---|---|---|---|")
    for r in res["transport"]:
        a, b = r["single_step_range"], r["advance_range"]
        L.append(f"| {r['courant']:g} | {a[0]:.4g} – {a[1]:.4g} | {'yes' if r['single_step_bounded'] else 'no'} | "
                 f"{r['advance_substeps_per_step']:.0f}, {b[0]:.4g} – {b[1]:.4g} | "
                 f"{'yes' if r['advance_bounded'] else 'no'} |")
    L.append(f"\nDEM velocity Verlet, hexagonal crystal (108 mobile disks, kn = 2e4, undamped), "
             f"dt_limit = {res['dem_limit']:.4g} (frictionless; with friction check_time_step refuses beyond 0.734 of it); 10⁴ steps:\n")
    L.append("| friction | dt/dt_limit | max KE / KE(0) | outcome | refused by check_time_step |")
    L.append("|---|---|---|---|---|")
    for r in res["dem"]:
        if not r["grows"]:
            outcome = "stable"
        elif r["status"] == "bounded":
            outcome = "unstable (KE grows; Coulomb sliding caps it, no blow-up)"
        else:
            outcome = f"unstable: {r['status']} (SimulationError)"
        L.append(f"| {r['mu']:g} | {r['dt_over_limit']:g} | {r['ke_growth']:.3g} | {outcome} | "
                 f"{'yes' if r['refused_by_check'] else 'no'} |")
    L.append("\nWell-posedness, largest growth rate (glass beads, units d_g, p0, ρ_s):\n")
    L.append("| law | I | λ_max(k = 10²) | λ_max(k = 10⁴) | λ/k² at 10⁴ | unbounded in k |")
    L.append("|---|---|---|---|---|---|")
    for r in res["wellposedness"]:
        L.append(f"| {r['law']} | {r['I']:g} | {r['lambda_k1e2']:.3g} | {r['lambda_k1e4']:.3g} | "
                 f"{r['lambda_over_k2_k1e4']:.3g} | {'yes' if r['unbounded'] else 'no'} |")
    return "\n".join(L) + "\n"


def figure(res, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from matplotlib.ticker import NullFormatter

    fig, ax = plt.subplots(2, 2, figsize=(11, 8.5))
    a = ax[0, 0]
    for pres, mk in (("held", "o-"), ("coupled", "s-")):
        rr = [r for r in res["newton"] if r["pressure"] == pres]
        if rr:
            a.loglog([r["elements"] for r in rr], [r["delta_min"] or 1.0 for r in rr], mk,
                     label=f"Newton, CCR×P1DG, {pres} p_y")
    a.loglog(*zip(*PROBE_TH), "k^--", label="probe, Taylor-Hood, coupled p (DESIGN §4)")
    a.set_xlabel("elements")
    a.set_ylabel("smallest δ reached [v/d]")
    a.set_title("Newton + δ-continuation")
    a.legend(fontsize=8)
    a = ax[0, 1]
    for tol, mk in (("0.001", "o-"), ("0.0001", "s-"), ("1e-05", "^-")):
        pts = [(r["elements"], r["iterations_to"][tol]) for r in res["alg2"] if tol in r["iterations_to"]]
        if pts:
            a.loglog(*zip(*pts), mk, label=f"ALG2 to {float(tol):g}")
    a.set_xlabel("elements")
    a.set_ylabel("iterations")
    a.set_title("ALG2, held yield pressure, δ = 0")
    a.legend(fontsize=8)
    a = ax[1, 0]
    C = [r["courant"] for r in res["transport"]]
    a.semilogy(C, [max(r["single_step_range"][1] - 0.62, 0.58 - r["single_step_range"][0], 1e-17)
                   for r in res["transport"]], "o-", label="one explicit step")
    a.semilogy(C, [max(r["advance_range"][1] - 0.62, 0.58 - r["advance_range"][0], 1e-17)
                   for r in res["transport"]], "s-", label="Transport.advance (sub-steps)")
    a.axvline(1.0, color="k", lw=0.8, ls=":")
    a.set_xlabel("Courant number of the step")
    a.set_ylabel("excursion of φ beyond its bounds")
    a.set_title("φ transport")
    a.legend(fontsize=8)
    a = ax[1, 1]
    for mu, mk in ((0.0, "o-"), (0.5, "s-")):
        rr = [r for r in res["dem"] if r["mu"] == mu]
        a.semilogy([r["dt_over_limit"] for r in rr], [r["ke_growth"] if r["status"] == "bounded" else 1e6 for r in rr],
                   mk, label=f"friction {mu:g}" + (" (kt = 2/7 kn)" if mu else ""))
    a.axvline(1.0, color="C0", lw=0.8, ls=":")
    a.axvline(1.0 / np.sqrt(1.0 + 6.0 / 7.0), color="C1", lw=0.8, ls=":")
    a.set_xlabel("dt / dt_limit (frictionless; dotted: refused beyond, per friction)")
    a.set_ylabel("max KE/KE(0) in 10⁴ steps (1e6: blew up)")
    a.set_title("DEM velocity Verlet, hexagonal crystal")
    a.legend(fontsize=8)
    for a in (ax[0, 0], ax[0, 1]):
        a.xaxis.set_minor_formatter(NullFormatter())
        a.yaxis.set_minor_formatter(NullFormatter())
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the two coarse mesh levels (< 60 s)")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    p.add_argument("--replot", action="store_true", help="redraw the table and figure from the stored json")
    args = p.parse_args(argv)
    stem = "stability_map_quick" if args.quick else "stability_map"
    if args.replot:
        res = json.loads((args.out / f"{stem}.json").read_text(encoding="utf-8"))
        (args.out / f"{stem}.md").write_text(markdown(res), encoding="utf-8")
        figure(res, args.out / f"{stem}.png")
        return
    t0 = time.perf_counter()
    hs = (0.25, 0.125) if args.quick else (0.25, 0.125, 0.0625, 0.03125)
    res = {"quick": args.quick, "command": "python validation/stability_map.py" + (" --quick" if args.quick else ""),
           "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "host": platform.node(),
           "newton": [], "alg2": [], "probe_taylor_hood": PROBE_TH}
    for h in hs:
        pb = wall(h)
        for pressure in ("coupled", "held"):
            if args.quick and pressure == "held" and h < 0.25:
                continue
            row, p_y = newton_level(pb, pressure, 1e-9)
            res["newton"].append(row)
            print(f"newton {pressure:7s} {row['elements']:6d} el: smallest delta {fmt(row['delta_min'])} "
                  f"({row['seconds']:.0f} s)", flush=True)
        res["alg2"].append(alg2_level(pb, p_y, 3000 if args.quick else 20000))
        r = res["alg2"][-1]
        print(f"alg2 {r['elements']:6d} el: {r['iterations_to']} ({r['seconds']:.0f} s)", flush=True)
    res["transport"] = transport_rows()
    res["dem"], res["dem_limit"] = dem_rows(args.quick)
    res["wellposedness"] = wellposed_rows(args.quick)
    res["seconds"] = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{stem}.json").write_text(json.dumps(res, indent=1, default=float), encoding="utf-8")
    (args.out / f"{stem}.md").write_text(markdown(res), encoding="utf-8")
    figure(res, args.out / f"{stem}.png")
    print(markdown(res))
    print(f"wrote {args.out / stem}.{{json,md,png}} in {res['seconds']:.0f} s")


if __name__ == "__main__":
    main()
