"""FEM benchmark: time per quasi-static step, ALG2 iterations per step, setup/solve split, memory,
and the same linear system in DOLFINx, side by side.

    python validation/bench_fem.py [--levels 0.07 0.028 0.0125] [--scene paper-bulk] [--quick]
                                   [--dolfinx-python /usr/bin/python3] [--repeat 3]

For each mesh level: set-up (spaces, precomputed operators, one PARDISO factorisation), a cold
first step, then a warm step after one transport step (what every step of a run costs).
Then the linear system alone: csplow's Stokes system int 2 eta D'(u):D'(v) - int p div v on its
(P2 + bubble) x P1DG pair, with eta the element mean of ALG2's 0.5 r (the augmentation, the
viscosity of step 1 of ALG2), without the wall-friction boundary term, Dirichlet dofs eliminated:
viscous-block assembly, elimination + PARDISO factorisation, one solve (minimum of --repeat).
The mesh, eta and phi go to a temporary .npz that validation/bench_fem_dolfinx.py (run on the
system python, which has DOLFINx 0.5.2 from Debian's python3-dolfinx-real) assembles and solves
with MUMPS on Taylor-Hood P2 x P1 (the issue's reference system) and on csplow's own pair; the
ratios printed are csplow's warm step and csplow's linear system over DOLFINx's assemble + solve.
DOLFINx gets MKL's thread count (OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = mkl_get_max_threads()).
``--quick``: the 4.7k-element level only, at most 40 ALG2 iterations per step (a smoke test).
"""

import argparse
import json
import os
import resource
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from csplow import load_scene
from csplow.fem.alg2 import ALG2
from csplow.fem.law import Law
from csplow.fem.linalg import SaddleSolver
from csplow.fem.problem import PlowProblem
from csplow.fem.transport import Transport


HERE = Path(__file__).resolve().parent


def bench(scene, h, max_iter=None):
    f = scene.fem
    d = scene.plate.depth
    t0 = time.perf_counter()
    pb = PlowProblem(h=h, grading=f.mesh_grading, length=f.domain_length,
                     depth=min(f.domain_depth, scene.bed.depth / d), wall_friction=scene.plate.wall_friction,
                     tip_ratio=f.tip_refinement)
    t_spaces = time.perf_counter() - t0
    law = Law.from_scene(scene)
    s = ALG2(pb, law, r0=f.augmentation, relax=f.pressure_relaxation, tol=f.tolerance,
             max_iter=max_iter or f.max_iterations,
             phi_ref=scene.material.phi0, delta=f.regularisation)
    phi = np.full(pb.disc.nel, scene.material.phi0)
    s.lag_pressure = True  # as in the plow: the yield pressure is held during a step
    st0 = s.initial_state()
    st0["py"] = 2.0 * scene.material.phi0 * np.maximum(-pb.zq, 0.0)
    t1 = time.perf_counter()
    st, cold = s.solve(phi, st0, dt=f.time_step)
    t_cold = time.perf_counter() - t1
    tr = Transport(pb.mesh)
    phi, *_ = tr.advance(phi, pb.disc.face_fluxes(st["u"]), f.time_step, scene.material.phi0, f.cfl)
    t2 = time.perf_counter()
    st, warm = s.solve(phi, st, dt=f.time_step)
    t_warm = time.perf_counter() - t2
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"h": h, "elements": pb.disc.nel, "dofs": pb.disc.nu + pb.disc.np_, "spaces_s": t_spaces,
            "setup_factor_s": s.setup_seconds, "cold_s": t_cold, "cold_it": cold["iterations"],
            "warm_s": t_warm, "warm_it": warm["iterations"], "warm_solve_s": warm["t_solve"],
            "warm_pointwise_s": warm["t_pointwise"], "per_iteration_ms": 1e3 * t_warm / warm["iterations"],
            "converged": cold["converged"] and warm["converged"], "max_rss_MiB": rss}, pb, s, phi


def linear_system(pb, s, phi, repeat=3):
    """csplow's assembly + factorisation + one solve of the Stokes system of ALG2's step 1, with the
    element-mean viscosity (what the DOLFINx script builds). Minimum over ``repeat`` runs."""
    D = pb.disc
    eta_el = (0.5 * s.r * D.w).sum(axis=1) / D.area
    eta_q = np.repeat(eta_el[:, None], D.nq, axis=1)
    f = pb.body_force(phi)
    G = np.zeros(D.np_)
    ta, tf, tp, ts = [], [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        A = D.viscous_matrix(eta_q)
        t1 = time.perf_counter()
        sol = SaddleSolver(A, D.B, pb.dirichlet)
        t2 = time.perf_counter()
        u, p = sol.solve(f, G, pb.u_dir)
        t3 = time.perf_counter()
        ta.append(t1 - t0)
        tf.append(t2 - t1)
        tp.append(sol.fact.factor_seconds)
        ts.append(t3 - t2)
        sol.fact.free()
    lin = {"lin_assemble_s": min(ta), "lin_factor_s": min(tf), "lin_pardiso_factor_s": min(tp),
           "lin_solve_s": min(ts)}
    lin["lin_total_s"] = lin["lin_assemble_s"] + lin["lin_factor_s"] + lin["lin_solve_s"]
    return lin, eta_el


def mkl_threads():
    """The threads MKL (PARDISO) will use, or the CPU count when that cannot be asked."""
    try:
        import pypardiso

        return int(pypardiso.PyPardisoSolver().libmkl.mkl_get_max_threads())
    except (ImportError, AttributeError, OSError):
        return os.cpu_count()


def dolfinx_python(candidate):
    """The interpreter that can import dolfinx, or None."""
    if not candidate or not Path(candidate).exists():
        return None
    try:
        r = subprocess.run([candidate, "-c", "import dolfinx"], capture_output=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return candidate if r.returncode == 0 else None


def run_dolfinx(py, pb, phi, eta_el, tmp, repeat, threads):
    """Write the mesh and fields, run bench_fem_dolfinx.py on ``py``; {pair: result}."""
    m = pb.mesh
    path = Path(tmp) / f"mesh_{pb.disc.nel}.npz"
    np.savez(path, points=m.p, triangles=m.t, eta=eta_el, phi=phi, length=pb.length, depth=pb.depth)
    env = dict(os.environ)
    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        env[k] = str(threads)
    env.pop("PYTHONPATH", None)
    r = subprocess.run([py, str(HERE / "bench_fem_dolfinx.py"), str(path), "--repeat", str(repeat)],
                       capture_output=True, text=True, env=env)
    out = {}
    for line in r.stdout.splitlines():
        if line.startswith("DOLFINX_JSON "):
            d = json.loads(line[len("DOLFINX_JSON "):])
            out[d["pair"]] = d
        elif line.startswith("#"):
            print(line, flush=True)
    if r.returncode != 0 or not out:
        print(f"DOLFINx run failed (rc {r.returncode}):\n{r.stderr[-2000:]}", flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--levels", type=float, nargs="+", default=[0.07, 0.028, 0.0125])
    ap.add_argument("--scene", default="paper-bulk")
    ap.add_argument("--quick", action="store_true", help="4.7k elements only, <= 40 ALG2 iterations per step")
    ap.add_argument("--dolfinx-python", default="/usr/bin/python3")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the linear-system timings (minimum)")
    a = ap.parse_args(argv)
    levels, max_iter = ([0.07], 40) if a.quick else (a.levels, None)
    sc = load_scene(a.scene).with_values({"model": "fem"})
    threads = mkl_threads()
    py = dolfinx_python(a.dolfinx_python)
    if py is None:
        print("DOLFINx not available: ratio not computed")
    print(f"threads: {threads} (csplow: MKL PARDISO; DOLFINx: OpenBLAS under MUMPS, 1 MPI rank)")
    hdr = ("elements", "dofs", "spaces_s", "setup_factor_s", "cold_s", "cold_it", "warm_s", "warm_it",
           "warm_solve_s", "warm_pointwise_s", "per_iteration_ms", "converged", "max_rss_MiB")
    lhdr = ("elements", "dofs", "lin_assemble_s", "lin_factor_s", "lin_pardiso_factor_s", "lin_solve_s",
            "lin_total_s")
    xhdr = ("pair", "elements", "dofs", "dirichlet", "assemble_s", "factor_s", "solve_s", "total_s",
            "relative_residual", "blas_threads")
    fmt = lambda r, keys: " | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k in keys)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for h in levels:
            r, pb, s, phi = bench(sc, h, max_iter)
            print("step:   " + " | ".join(hdr))
            print("        " + fmt(r, hdr), flush=True)
            lin, eta_el = linear_system(pb, s, phi, a.repeat)
            lin.update(elements=r["elements"], dofs=r["dofs"])
            print("csplow linear system (viscous block + B, eliminated Dirichlet): " + " | ".join(lhdr))
            print("        " + fmt(lin, lhdr), f"(Dirichlet dofs {len(pb.dirichlet)})", flush=True)
            dx = run_dolfinx(py, pb, phi, eta_el, tmp, a.repeat, threads) if py else {}
            if dx:
                print("DOLFINx assemble + MUMPS: " + " | ".join(xhdr))
                for d in dx.values():
                    print("        " + fmt(d, xhdr), flush=True)
                th = dx.get("th")
                same = dx.get("csplow")
                if th:
                    print(f"ratio  csplow warm step / DOLFINx TH assemble+solve: {r['warm_s'] / th['total_s']:.3g}  "
                          f"(goal < 1: {'met' if r['warm_s'] < th['total_s'] and r['converged'] else 'not met'})")
                    print(f"ratio  csplow linear system / DOLFINx TH assemble+solve: "
                          f"{lin['lin_total_s'] / th['total_s']:.3g}")
                if same:
                    print(f"ratio  csplow linear system / DOLFINx same pair assemble+solve: "
                          f"{lin['lin_total_s'] / same['total_s']:.3g}  (dofs {lin['dofs']} vs {same['dofs']})")
                    print(f"ratio  csplow warm step / DOLFINx same pair assemble+solve: "
                          f"{r['warm_s'] / same['total_s']:.3g}", flush=True)
            rows.append({**r, **lin, "dolfinx": dx})
    print("JSON " + json.dumps(rows, default=float))


if __name__ == "__main__":
    main()
