r"""The nonlocal fluidity's Newton solves: SuperLU against PARDISO's LDLᵀ on one pattern, side by side.

Question. With the nonlocal law (``fem.rheology = "nonlocal"``) ALG2 updates the fluidity g every 10 of its
iterations by Newton on the nodal equations K g + m c(μ) (g − g_loc) = 0 (csplow/fem/fluidity.py), and
every Newton step solves with a new Jacobian J = K + diag(d): several thousand factorisations per plow
run. SuperLU's ``splu``, which csplow used until this benchmark, orders and analyses every J from scratch;
J's pattern never changes, so ``csplow.fem.linalg.SymmetricSolver`` orders and analyses it once and then
pays one numerical LDLᵀ factorisation (PARDISO, mtype −2: J may be indefinite) per solve. How much does
that save, and does it change the answer?

Method. For each mesh level the paper-bulk scene's nonlocal plow (φ0 = 0.62, fixed top) is set up and
its initial state solved; every 10th Newton system (J, b) it meets is recorded. The same systems are then
solved by (a) ``splu(J.tocsc())`` (the old code) and (b) one ``SymmetricSolver``, in one process, one
after the other, three times (minimum kept); the table gives ms per solve, the ratio (a)/(b), the largest
relative difference between the two solutions, and (b)'s fallbacks to SuperLU. ``--end-to-end`` also
times the whole initial state (the plow's most Newton-heavy phase) both ways.

Run alone:  python validation/bench_fluidity_solve.py [--levels 0.14 0.07 0.05] [--end-to-end] [--quick]
            (--quick: h = 0.14 d only, 200 systems; about 1 min on one core)
Writes:     docs/figures/bench_fluidity_solve{,_quick}.{json,md}
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.sparse.linalg import splu

from csplow import load_scene
from csplow.fem import fluidity, run
from csplow.fem.linalg import SymmetricSolver

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
PHI0 = 0.62


def old_solve(self, J, b):
    """What Fluidity._linear_solve was before SymmetricSolver: SuperLU, ordered and analysed every time."""
    return splu(J.tocsc()).solve(b)


class _Stop(Exception):
    pass


def initial_state(h, linear_solve=None, keep=None):
    """Wall seconds of the nonlocal plow's initial state at level h; ``keep`` collects its Newton systems."""
    sc = load_scene("paper-bulk").with_values({"model": "fem", "material.phi0": PHI0, "fem.mesh_h": h,
                                               "fem.rheology": "nonlocal", "fem.max_steps": 1})
    new = fluidity.Fluidity._linear_solve
    seen = [0]

    def recording(self, J, b):  # every 10th system: at h = 0.05 d all of them would take 2.7 GB
        if seen[0] % 10 == 0:
            keep.append((J.copy(), b.copy()))
        seen[0] += 1
        return new(self, J, b)

    fluidity.Fluidity._linear_solve = recording if keep is not None else (linear_solve or new)

    def stop(step):
        raise _Stop

    t0 = time.perf_counter()
    try:
        run(sc, on_step=stop)
    except _Stop:
        pass
    finally:
        fluidity.Fluidity._linear_solve = new
    return time.perf_counter() - t0


def time_solves(systems, repeat=3):
    """(ms per solve by splu, by SymmetricSolver, max relative difference, fallbacks)."""
    t_old, t_new = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        x_old = [splu(J.tocsc()).solve(b) for J, b in systems]
        t_old.append(time.perf_counter() - t0)
        s = SymmetricSolver()
        t0 = time.perf_counter()
        x_new = [s.solve(J, b) for J, b in systems]
        t_new.append(time.perf_counter() - t0)
        s.free()
    diff = max(np.linalg.norm(a - c) / max(np.linalg.norm(a), 1e-300) for a, c in zip(x_old, x_new))
    n = len(systems)
    return 1e3 * min(t_old) / n, 1e3 * min(t_new) / n, float(diff), s.fallbacks


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--levels", type=float, nargs="+", default=[0.14, 0.07, 0.05])
    ap.add_argument("--end-to-end", action="store_true", help="also time the whole initial state both ways")
    ap.add_argument("--quick", action="store_true", help="h = 0.14 d only, 200 systems (a smoke run)")
    a = ap.parse_args(argv)
    if any(h <= 0 for h in a.levels):
        ap.error("--levels are mesh sizes in plate depths, > 0")
    levels = [0.14] if a.quick else a.levels
    rows = []
    for h in levels:
        systems = []
        initial_state(h, keep=systems)
        n_all = 10 * len(systems)
        if a.quick:
            systems = systems[:: max(1, n_all // 200)][:200]
        ms_old, ms_new, diff, fb = time_solves(systems)
        row = {"h": h, "unknowns": int(systems[0][0].shape[0]), "nnz": int(systems[0][0].nnz),
               "newton_systems_about": n_all, "timed": len(systems), "splu_ms": ms_old, "symmetric_ms": ms_new,
               "ratio": ms_old / ms_new, "max_rel_diff": diff, "fallbacks": fb}
        if a.end_to_end:
            row["initial_state_new_s"] = initial_state(h)
            row["initial_state_splu_s"] = initial_state(h, linear_solve=old_solve)
            row["initial_state_ratio"] = row["initial_state_splu_s"] / row["initial_state_new_s"]
        print(json.dumps(row), flush=True)
        rows.append(row)
    stem = "bench_fluidity_solve" + ("_quick" if a.quick else "")
    meta = {"command": "python validation/bench_fluidity_solve.py" + (" --quick" if a.quick else "")
            + (" --end-to-end" if a.end_to_end else "") + ("" if a.quick else " --levels " + " ".join(map(str, levels))),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "phi0": PHI0, "scene": "paper-bulk"}
    FIG.mkdir(parents=True, exist_ok=True)
    (FIG / f"{stem}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = [f"Fluidity Newton solves, SuperLU vs PARDISO LDLᵀ on one pattern (`{meta['command']}`, {meta['date']})",
             "", "| h / d | unknowns | Newton systems | splu ms | SymmetricSolver ms | ratio | max rel. diff |"
             " fallbacks |" + (" initial state: splu s / new s (ratio) |" if a.end_to_end else ""),
             "|---|---|---|---|---|---|---|---|" + ("---|" if a.end_to_end else "")]
    for r in rows:
        e2e = (f" {r['initial_state_splu_s']:.1f} / {r['initial_state_new_s']:.1f} ({r['initial_state_ratio']:.2f}) |"
               if a.end_to_end else "")
        lines.append(f"| {r['h']:g} | {r['unknowns']} | {r['newton_systems_about']} | {r['splu_ms']:.2f} | "
                     f"{r['symmetric_ms']:.2f} | {r['ratio']:.2f} | {r['max_rel_diff']:.1e} | {r['fallbacks']} |" + e2e)
    (FIG / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
