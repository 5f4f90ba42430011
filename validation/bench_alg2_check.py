r"""ALG2's convergence test every iteration, and its operators' cost: what a plow step costs and what it finds.

Question. ALG2 tests its convergence (residual and the plate force's drift over the last 10 iterations,
csplow.fem.alg2) every ``fem.check_every`` iterations. With the test every 10 iterations, as every study up to
now was run, a warm-started step takes 20 iterations at least, and the over-nonlocal transition's steps at
Δt = 0.0021875 d/v take 23.6 on average (h = 0.035 d, φ0 = 0.61): most of them stop at the 20th, the first
test that can pass, however early the criterion held. Tested every iteration a step stops at the first
iteration where it holds. The test itself used to cost a tenth of an iteration (the reaction on every velocity
row); it now reads the plate's rows alone, and the 'smooth' yield pressure is one precomputed operator. How
much CPU does each save, and how far does the force record move against the march's own path sensitivity?

Method. The transition study's plow (16-grain plate, over-nonlocal strength ℓ = 0.05 d, m = 2, local dilatancy,
MUSCL, tolerance 5·10⁻⁴, Anderson m = 5; validation/fem_overnonlocal_transition.py) at φ0 on level h, Δt =
0.0021875 d/v, over the first ``--distance`` d of drag, run in one process, one core, from the same start:
  (a) ALG2 as it is at git revision REV (its module read from git, validation/revisions.py: the reaction on
      every row, the yield pressure through scikit-fem's interpolation), tested every 10 iterations;
  (b) today's ALG2, tested every 10 iterations: (b)/(a) is what the operators save, and (b)'s record must be (a)'s
      to round-off;
  (c) today's ALG2 tested every iteration (``fem.check_every = 1``);
  (d) today's ALG2 tested every 10 iterations at half the tolerance: the scale of the march's own path
      sensitivity (docs/fem.md "What the tolerance buys").
Reported: ALG2 iterations and CPU per march step (the initial state and the set-up left out), the ratios to (b),
and each record's step-by-step relative force difference from (b) (maximum and median).

Run alone:  python validation/bench_alg2_check.py [--h 0.05] [--phi0 0.63] [--distance 0.25] [--against REV]
            [--quick]
Writes:     docs/figures/bench_alg2_check.{json,md} (``--quick``: bench_alg2_check_quick.*, h = 0.14 d, 0.05 d)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import csplow.fem.plow as fem_plow
from csplow.fem import run

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fem_mesh_convergence import scene_for  # noqa: E402  (validation/, beside this script)
from fem_overnonlocal_transition import ELL, LAW, PLATE  # noqa: E402
from revisions import module_at  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
DT_D = 0.0021875  # d/v: the transition study's time-converged step
AGAINST = "c540a2e"  # the last revision with the reaction on every row and the checks every 10 iterations
CASES = (("(a) revision's ALG2, every 10", "old", 10, 1.0), ("(b) every 10", "new", 10, 1.0),
         ("(c) every iteration", "new", 1, 1.0), ("(d) every 10, tolerance / 2", "new", 10, 0.5))


def one(h, phi0, distance_d, solver, check_every, tol_factor, against):
    overrides = {**PLATE, **LAW, "fem.transport": "muscl", "fem.check_every": check_every}
    overrides["fem.tolerance"] = tol_factor * LAW["fem.tolerance"]
    sc = scene_for("paper-bulk", phi0, h, "filtered", ELL, distance_d, DT_D, overrides=overrides)
    steps = []

    def record(step):
        steps.append((time.process_time(), int(step.info["iterations"]), float(step.info["F_x"])))

    saved = fem_plow.ALG2
    if solver == "old":
        old = module_at(against, "csplow/fem/alg2.py", "csplow.fem").ALG2

        def fem_plow_alg2(*args, check_every=10, **kw):  # the revision's ALG2 tests every 10 iterations
            return old(*args, **kw)

        fem_plow.ALG2 = fem_plow_alg2
    try:
        run(sc, on_step=record)
    finally:
        fem_plow.ALG2 = saved
    t, it, F = (np.array(c) for c in zip(*steps))
    march = slice(1, None)  # the initial state (n = 0) and the set-up before it are left out
    return {"check_every": check_every, "tolerance": sc.fem.tolerance, "steps": int(len(t) - 1),
            "cpu_s_per_step": float((t[-1] - t[0]) / (len(t) - 1)),
            "iterations_per_step": float(it[march].mean()),
            "cpu_s_per_iteration": float((t[-1] - t[0]) / it[march].sum()),
            "F": [float(f / sc.force_scale) for f in F]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--h", type=float, default=0.05, help="mesh size in d (default 0.05)")
    ap.add_argument("--phi0", type=float, default=0.63)
    ap.add_argument("--distance", type=float, default=0.25, help="drag in d (default 0.25: 115 steps)")
    ap.add_argument("--against", default=AGAINST, metavar="REV", help=f"case (a)'s revision (default {AGAINST})")
    ap.add_argument("--quick", action="store_true", help="h = 0.14 d, 0.05 d of drag (CI)")
    a = ap.parse_args(argv)
    if a.quick:
        a.h, a.distance = 0.14, 0.05
    if a.h <= 0 or a.distance <= 0 or not 0.4 < a.phi0 < 0.7:
        ap.error("--h and --distance are > 0 (in d); --phi0 is a packing fraction in (0.4, 0.7)")
    rows = []
    for name, solver, every, tf in CASES:
        row = {"case": name, **one(a.h, a.phi0, a.distance, solver, every, tf, a.against)}
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "F"}), flush=True)
    ref = rows[1]
    F0 = np.array(ref["F"])
    for row in rows:
        rel = np.abs(np.array(row["F"]) - F0) / np.abs(F0)
        row["max_rel_dF"], row["median_rel_dF"] = float(rel.max()), float(np.median(rel))
        for k in ("cpu_s_per_step", "iterations_per_step", "cpu_s_per_iteration"):
            row[k + "_ratio"] = row[k] / ref[k]
    cmd = ("python validation/bench_alg2_check.py" + (" --quick" if a.quick else
           f" --h {a.h:g} --phi0 {a.phi0:g} --distance {a.distance:g}") + f" --against {a.against}")
    meta = {"command": cmd, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "scene": "paper-bulk",
            "h": a.h, "phi0": a.phi0, "distance_d": a.distance, "dt_d": DT_D, "against": a.against}
    stem = "bench_alg2_check" + ("_quick" if a.quick else "")
    FIG.mkdir(parents=True, exist_ok=True)
    (FIG / f"{stem}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1), encoding="utf-8")
    lines = [f"ALG2's convergence test and operators on the over-nonlocal plow (`{cmd}`, {meta['date']}): φ0 = "
             f"{a.phi0:g}, h = {a.h:g} d, Δt = {DT_D:g} d/v, {rows[0]['steps']} march steps, one process, one core.",
             "", "| case | tolerance | iterations / step | CPU / step (s) | CPU / iteration (ms) | ratios to (b): "
             "iterations, CPU / step, CPU / iteration | force vs (b): max, median relative difference |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['tolerance']:.2g} | {r['iterations_per_step']:.1f} | {r['cpu_s_per_step']:.3f} "
                     f"| {1e3 * r['cpu_s_per_iteration']:.1f} | {r['iterations_per_step_ratio']:.3f}, "
                     f"{r['cpu_s_per_step_ratio']:.3f}, {r['cpu_s_per_iteration_ratio']:.3f} | "
                     f"{r['max_rel_dF']:.1e}, {r['median_rel_dF']:.1e} |")
    (FIG / f"{stem}.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
