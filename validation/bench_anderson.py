r"""Anderson acceleration of ALG2 (``fem.anderson``): what it costs and what it reaches, beside plain ALG2.

Question. ALG2's augmented-Lagrangian iteration converges linearly, and on the local law's softening band it
can settle into a cycle whose residual floor lies above a tight tolerance (h = 0.1 d at φ0 − φc = +0.027: about
10⁻³, so 5·10⁻⁴ is out of reach; docs/fem.md). Anderson acceleration of depth m recombines the last m
iterates (csplow.fem.alg2.Anderson). Where does it pay, where does it not, and does it reach the same answer?

Method. Each case is solved plain (m = 0) and accelerated (m = 5) in one process, one core, and reported as
the ratios accelerated/plain of ALG2 iterations and CPU:
  (a) the retaining wall (h = 0.1 d) with the yield pressure held at Rankine's mean stress 2 ρ g |z| — one
      convex solve with one stress field, whose force both must reach (F_Rankine = ½ K_p ρ g d²);
  (b) the paper-bulk plow, local law, φ0 = 0.63 (+0.027), h = 0.1 d, Δt = h/4, tolerance 5·10⁻⁴: the
      initial state's pressure updates and the first step — where plain ALG2 stalls (stall watch);
  (c) the same plow at h = 0.07 d, default tolerance 10⁻³, the initial state and 20 steps: the cost at the
      default;
  (d) the retaining wall with the yield pressure relaxed towards the computed one inside the iteration (the
      quasi-static checks' mode, not the plow's): the map changes as it is iterated.
With ``--against REV``, also
  (e) the recombination's own cost: ``Anderson.step`` of this csplow against that of revision REV (its
      module read from git, validation/revisions.py) on a 240 000-dimensional linear map (about the size of the
      packed ALG2 state at h = 0.05 d), depth m, 200 steps each, alternating new, old, new; the ratio of the
      times per step, and the largest difference of the iterates (round-off: the sums are ordered otherwise).

Run alone:  python validation/bench_anderson.py [--depth 5] [--quick] [--against REV] [--replot]
Writes:     docs/figures/bench_anderson.{json,md} (``--quick``: bench_anderson_quick.*, case (a) at 10⁻⁵ only)
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path


import numpy as np

from csplow import load_scene
from csplow.errors import SimulationError
from csplow.fem import run
from csplow.fem.alg2 import ALG2
from csplow.fem.verification import solve_rankine_wall

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"


def wall(m, tol, held=True):
    """Cases (a), (d): one ALG2 solve of the retaining wall (csplow.fem.verification.solve_rankine_wall)."""
    c0 = time.process_time()
    info, exact = solve_rankine_wall(tol, anderson=m, held=held)
    row = {"converged": bool(info["converged"]), "iterations": int(info["iterations"]),
           "cpu_s": time.process_time() - c0, "F_over_F_Rankine": info["F_x"] / exact,
           "restarts": int(info["anderson_restarts"])}
    if not info["converged"]:
        row["error"] = f"residual {info['history'][-1][1]:.2e} at the last iteration"
    return row


def plow(m, h, tol, steps):
    """Cases (b), (c): the plow's initial state and ``steps`` steps; a stall is reported with its floor."""
    sc = load_scene("paper-bulk").with_values({
        "model": "fem", "material.phi0": 0.63, "fem.mesh_h": h, "fem.time_step": h / 4, "fem.tolerance": tol,
        "fem.max_iterations": 20000, "fem.max_steps": steps, "drag.distance": 0.5, "fem.anderson": m})
    solves = []
    orig = ALG2.solve

    def counted(self, *a, **k):
        out = orig(self, *a, **k)
        solves.append(out[1]["iterations"])
        return out

    ALG2.solve = counted
    c0 = time.process_time()
    try:
        r = run(sc, progress=False)
        row = {"converged": True, "F_last": float(r.F_x[-1] / sc.force_scale)}
    except SimulationError as exc:
        stall = re.search(r"stalls at ([0-9.e+-]+)", str(exc))
        row = {"converged": False, "error": f"stalled at {stall.group(1)}" if stall else str(exc)[:200]}
    finally:
        ALG2.solve = orig
    return {**row, "iterations": int(sum(solves)), "solves": len(solves), "cpu_s": time.process_time() - c0}


def step_cost(m, rev, n=240_000, steps=200):
    """Case (e): seconds per ``Anderson.step`` of this csplow and of revision ``rev`` on x -> M x + b."""
    from csplow.fem.alg2 import Anderson
    from revisions import module_at  # validation/revisions.py, beside this script

    Old = module_at(rev, "csplow/fem/alg2.py", "csplow.fem").Anderson
    rng = np.random.default_rng(0)
    M, b = rng.uniform(0.5, 0.99, n), rng.normal(size=n)

    def timed(cls):
        aa, x = cls(m), np.zeros(n)
        t0 = time.process_time()
        for _ in range(steps):
            x = aa.step(x, M * x + b)
        return (time.process_time() - t0) / steps, x

    (t1, x1), (t0, x0), (t2, _) = timed(Anderson), timed(Old), timed(Anderson)
    return {"n": n, "steps": steps, "new_s_per_step": [t1, t2], "old_s_per_step": t0,
            "ratio": 0.5 * (t1 + t2) / t0, "max_rel_difference": float(np.max(np.abs(x1 - x0)) / np.max(np.abs(x0)))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--depth", type=int, default=5, help="Anderson depth m of the accelerated runs (default 5)")
    ap.add_argument("--quick", action="store_true", help="case (a) at 1e-5 only (seconds)")
    ap.add_argument("--replot", action="store_true", help="rewrite the table from the stored json")
    ap.add_argument("--against", metavar="REV", help="also case (e): Anderson.step's cost against git revision REV's")
    a = ap.parse_args(argv)
    if a.replot:
        stem = "bench_anderson" + ("_quick" if a.quick else "")
        try:
            doc = json.loads((FIG / f"{stem}.json").read_text())
        except (OSError, ValueError) as exc:
            print(f"error: no readable stored benchmark docs/figures/{stem}.json ({exc}); run it first", file=sys.stderr)
            return 2
        print(write(doc, stem))
        return 0
    if not 1 <= a.depth <= 50:
        ap.error(f"--depth is the Anderson depth, an integer in [1, 50], got {a.depth}")
    cases = [("(a) held Rankine wall, h = 0.1 d", "tolerance 1e-5", lambda m: wall(m, 1e-5))]
    if not a.quick:
        cases += [("(a) held Rankine wall, h = 0.1 d", "tolerance 1e-7", lambda m: wall(m, 1e-7)),
                  ("(b) plow +0.027, h = 0.1 d, initial state + 1 step", "tolerance 5e-4", lambda m: plow(m, 0.1, 5e-4, 1)),
                  ("(c) plow +0.027, h = 0.07 d, initial state + 20 steps", "tolerance 1e-3",
                   lambda m: plow(m, 0.07, 1e-3, 20)),
                  ("(d) retaining wall, h = 0.1 d, pressure relaxed inside the iteration (δ = 1e-4)", "tolerance 1e-6",
                   lambda m: wall(m, 1e-6, held=False))]
    rows = []
    for name, setting, fn in cases:
        plain, acc = fn(0), fn(a.depth)
        rows.append({"case": name, "setting": setting, "plain": plain, "anderson": acc})
        print(json.dumps(rows[-1]), flush=True)
    stem = "bench_anderson" + ("_quick" if a.quick else "")
    cmd = "python validation/bench_anderson.py" + (f" --depth {a.depth}" if a.depth != 5 else "") + \
        (" --quick" if a.quick else "") + (f" --against {a.against}" if a.against else "")
    meta = {"command": cmd, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "depth": a.depth}
    if a.against:
        meta["step_cost"] = {"against": a.against, **step_cost(a.depth, a.against)}
        print(json.dumps(meta["step_cost"]), flush=True)
    FIG.mkdir(parents=True, exist_ok=True)
    (FIG / f"{stem}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    print(write({"meta": meta, "rows": rows}, stem))
    return 0


def write(doc, stem):
    """The markdown table of a stored benchmark (also ``--replot``)."""
    meta, rows = doc["meta"], doc["rows"]
    lines = [f"Anderson acceleration of ALG2, depth {meta['depth']}, against plain ALG2 (`{meta['command']}`, "
             f"{meta['date']}; one core, both in one process)", "",
             "| case | setting | plain: converged, iterations, CPU s | Anderson: converged, iterations, CPU s "
             "| ratio iterations | ratio CPU | answer (plain / Anderson) |", "|---|---|---|---|---|---|---|"]

    def cell(r):
        return f"{'yes' if r['converged'] else 'no, ' + r.get('error', 'not converged')}, {r['iterations']}, {r['cpu_s']:.0f}"

    for row in rows:
        p, q = row["plain"], row["anderson"]
        if "F_over_F_Rankine" in p:
            ans = f"F/F_Rankine {p['F_over_F_Rankine']:.6f} / {q['F_over_F_Rankine']:.6f}"
        else:
            ans = " / ".join(f"{r['F_last']:.4f} ρgWd²" if r["converged"] else "—" for r in (p, q))
        lines.append(f"| {row['case']} | {row['setting']} | {cell(p)} | {cell(q)} | {q['iterations'] / p['iterations']:.2f} "
                     f"| {q['cpu_s'] / p['cpu_s']:.2f} | {ans} |")
    sc = meta.get("step_cost")
    if sc:
        lines += ["", f"(e) the recombination alone, `Anderson.step` at depth {meta['depth']} on a {sc['n']:,}-dimensional "
                  f"linear map, {sc['steps']} steps, against revision {sc['against']}'s: "
                  f"{1e3 * sc['new_s_per_step'][0]:.2f} and {1e3 * sc['new_s_per_step'][1]:.2f} ms per step against "
                  f"{1e3 * sc['old_s_per_step']:.2f} ms, ratio {sc['ratio']:.2f}; iterates equal to "
                  f"{sc['max_rel_difference']:.0e} (relative)."]
    (FIG / f"{stem}.md").write_text("\n".join(lines) + "\n")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
