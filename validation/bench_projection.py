r"""ALG2's pointwise projection: compiled point-by-point Newton against an earlier revision's, side by side.

Question. Step 2 of ALG2 solves r|q| + √2 τ(√2|q|) = |Λ| at every quadrature point, every iteration. Until
2026-12-17 it was a vectorised numpy Newton that iterated every point until the slowest had converged (7
iterations on average; 37 % of a coarse plow step, ``py-spy``). It is now a compiled Newton that stops each
point at its own residual 10⁻¹² |Λ| (and a closed form where δ = 0; csplow.fem.alg2.project). What does the
plow gain, and does it reach the same answer?

Method. The same plow (paper-bulk, local law, φ0 = 0.63, fixed top, Δt = h/4, the scene's δ = 10⁻³ v/d) is
run for a few steps on each level with this csplow's projection and with the ``project`` of the revision
``--against`` (read with ``git show`` and executed as a module of csplow.fem, so nothing of it is copied here),
in one process, one core, alternating: new, old, new (the two "new" runs bound the machine's drift). Reported:
the CPU ratio new/old (the mean of the two new runs over the old), the largest relative difference of the
plate force over the steps, and the ALG2 iterations of each.

Run alone:  python validation/bench_projection.py [--against 3f29f35] [--levels 0.14 0.1] [--steps 6] [--quick]
Writes:     docs/figures/bench_projection.{json,md} (``--quick``: bench_projection_quick.*, h = 0.14 d, 2 steps)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import csplow.fem.alg2 as alg2
from csplow import load_scene
from csplow.fem import run
from revisions import module_at  # validation/revisions.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
AGAINST = "3f29f35"  # the last commit with the vectorised numpy Newton


def project_at(rev):
    """``csplow.fem.alg2.project`` as it was at git revision ``rev`` (validation/revisions.py)."""
    return module_at(rev, "csplow/fem/alg2.py", "csplow.fem").project


def plow(h, steps):
    return load_scene("paper-bulk").with_values({
        "fem.mesh_h": h, "fem.max_steps": steps, "fem.time_step": 0.25 * h, "material.phi0": 0.63,
        "fem.top": "fixed"})


def timed(scene, project):
    alg2.project = project
    t0 = time.process_time()
    r = run(scene)
    return time.process_time() - t0, np.asarray(r.F_x), int(r.cost["nonlinear_iterations"]), r.cost["pointwise_seconds"]


def write(stem, meta, rows):
    """The benchmark's table, docs/figures/<stem>.md."""
    lines = [f"# ALG2's projection: compiled per-point Newton against {meta['against']}'s vectorised Newton", "",
             f"`{meta['command']}` ({meta['date_utc']} UTC; paper-bulk, φ0 = 0.63, fixed top, Δt = h/4, δ = 10⁻³ v/d, "
             "one core; runs in the order new, old, new). CPU: the whole run, the initial state's pressure updates "
             "and the steps; the pointwise column: ALG2's step 2 inside the steps only", "",
             "| h/d | steps | CPU new (two runs) | CPU old | ratio new/old | ALG2's pointwise step new / old "
             "| ALG2 it. new / old | largest force difference |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['h']:g} | {r['steps']} | {r['cpu_new_s'][0]:.1f}, {r['cpu_new_s'][1]:.1f} s | "
                     f"{r['cpu_old_s']:.1f} s | {r['cpu_ratio']:.2f} | {r['pointwise_new_s'][0]:.1f} / {r['pointwise_old_s']:.1f} s | "
                     f"{r['iterations_new']} / {r['iterations_old']} | "
                     f"{r['max_rel_force_difference']:.1e} |")
    (FIG / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--against", default=AGAINST, help=f"git revision of the reference projection (default {AGAINST})")
    ap.add_argument("--levels", type=float, nargs="+", default=[0.14, 0.1])
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--quick", action="store_true", help="h = 0.14 d, 2 steps")
    ap.add_argument("--replot", action="store_true", help="the table again from the stored json")
    a = ap.parse_args(argv)
    stem = "bench_projection" + ("_quick" if a.quick else "")
    if a.replot:
        doc = json.loads((FIG / f"{stem}.json").read_text())
        write(stem, doc["meta"], doc["rows"])
        return
    levels, steps = ([0.14], 2) if a.quick else (a.levels, a.steps)
    new, old = alg2.project, project_at(a.against)
    run(plow(levels[0], 1))  # compile the kernels before any timing
    rows = []
    for h in levels:
        sc = plow(h, steps)
        (c1, F1, i1, w1), (c0, F0, i0, w0), (c2, F2, i2, w2) = (timed(sc, f) for f in (new, old, new))
        alg2.project = new
        rows.append({"h": h, "steps": steps, "cpu_new_s": [c1, c2], "cpu_old_s": c0,
                     "cpu_ratio": 0.5 * (c1 + c2) / c0,
                     "pointwise_new_s": [w1, w2], "pointwise_old_s": w0, "iterations_new": i1, "iterations_old": i0,
                     "max_rel_force_difference": float(np.max(np.abs(F1 - F0) / np.abs(F0))),
                     "new_runs_identical": bool(np.array_equal(F1, F2))})
        print(json.dumps(rows[-1]), flush=True)
    meta = {"against": a.against, "command": "python validation/bench_projection.py" + " ".join(
        [""] + (["--quick"] if a.quick else []) + ([f"--against {a.against}"] if a.against != AGAINST else [])),
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()), "python": sys.version.split()[0]}
    FIG.mkdir(parents=True, exist_ok=True)
    (FIG / f"{stem}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    write(stem, meta, rows)


if __name__ == "__main__":
    main()
