"""DOLFINx reference for validation/bench_fem.py: assemble + MUMPS solve of the plow's Stokes system.

    /usr/bin/python3 validation/bench_fem_dolfinx.py MESH.npz [--repeat 3] [--pairs th csplow]

Runs with the system python (Debian bookworm ``python3-dolfinx-real``, DOLFINx 0.5.2); it does not
import csplow. MESH.npz (written by bench_fem.py) holds ``points`` (2, N), ``triangles`` (3, nel),
``eta`` (nel,) the viscosity per element (DG0), ``phi`` (nel,) the packing (body force -phi e_z),
``length`` and ``depth`` of the domain [0, L] x [-H, 0] (plate tip at x = 0, z = -1).

System: int 2 eta D'(u):D'(v) - int p div v - int q div u = int f.v, D' the 2D deviator of the
strain rate (csplow's viscous block), on two element pairs:
  th      Taylor-Hood P2 x P1 (continuous pressure): the issue's reference system;
  csplow  (P2 + cubic bubble) x discontinuous P1: csplow's pair (ufl.EnrichedElement), quadrature
          degree 4 as in csplow.
Dirichlet velocity exactly as csplow's PlowProblem: plate (x = 0, z > -1) u_x = 0; below the tip
(x = 0, z < -1), floor (z = -H), upstream (x = L) u = (-1, 0); the toe vertex (0, -1) u = (0, 0);
the top z = 0 traction free (so the pressure has no null space). Dirichlet rows are eliminated
DOLFINx's way (identity rows/columns in the monolithic matrix, lifting in the right-hand side).

Timed separately, each repeated ``--repeat`` times, minimum reported (form JIT compilation is done
once before and not timed):
  assemble_s  matrix (including its sparsity pattern) + right-hand side with lifting and set_bc;
  factor_s    KSP preonly + LU (MUMPS) set-up: analysis + numeric factorisation;
  solve_s     factor_s + the forward/back substitution (ksp.solve), i.e. one complete solve.
Threads: one MPI rank; Debian's MUMPS 5.5 is built without OpenMP, its dense kernels run in the
BLAS behind libblas.so.3 (OpenBLAS pthreads once libopenblas0-pthread is installed, threads from
OPENBLAS_NUM_THREADS / OMP_NUM_THREADS; the reference BLAS otherwise, single-threaded and slow).
Prints one JSON line per pair (prefixed ``DOLFINX_JSON``; max_rss_MiB is the process's peak).
"""

import argparse
import json
import os
import resource
import sys
import time

import numpy as np


def build(msh, pair):
    import ufl
    from dolfinx import fem

    c = msh.ufl_cell()
    if pair == "th":
        Ve = ufl.VectorElement("Lagrange", c, 2)
        Qe = ufl.FiniteElement("Lagrange", c, 1)
        md = {}
    else:
        Ve = ufl.VectorElement(ufl.EnrichedElement(ufl.FiniteElement("Lagrange", c, 2),
                                                   ufl.FiniteElement("Bubble", c, 3)))
        Qe = ufl.FiniteElement("DG", c, 1)
        md = {"quadrature_degree": 4}
    W = fem.FunctionSpace(msh, ufl.MixedElement([Ve, Qe]))
    return W, md


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--pairs", nargs="+", default=["th", "csplow"], choices=["th", "csplow"])
    a = ap.parse_args(argv)

    from mpi4py import MPI
    from petsc4py import PETSc
    import ufl
    import dolfinx
    from dolfinx import fem, mesh
    import dolfinx.fem.petsc as fp

    d = np.load(a.mesh)
    pts, tri = np.asarray(d["points"], float), np.asarray(d["triangles"], np.int64)
    L, H = float(d["length"]), float(d["depth"])
    comm = MPI.COMM_SELF
    domain = ufl.Mesh(ufl.VectorElement("Lagrange", "triangle", 1))
    msh = mesh.create_mesh(comm, tri.T.copy(), pts.T.copy(), domain)
    oci = np.asarray(msh.topology.original_cell_index)  # DOLFINx cell -> input triangle
    nel = msh.topology.index_map(2).size_local
    eps = 1e-9
    fdim = 1
    msh.topology.create_connectivity(fdim, 2)
    plate_f = mesh.locate_entities_boundary(msh, fdim, lambda x: (np.abs(x[0]) < eps) & (x[1] > -1.0 - eps))
    rigid_f = mesh.locate_entities_boundary(
        msh, fdim, lambda x: ((np.abs(x[0]) < eps) & (x[1] < -1.0 + eps)) | (np.abs(x[1] + H) < eps)
        | (np.abs(x[0] - L) < eps))
    toe_v = mesh.locate_entities_boundary(msh, 0, lambda x: (np.abs(x[0]) < eps) & (np.abs(x[1] + 1.0) < eps))

    env = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    blas = os.path.realpath("/lib/x86_64-linux-gnu/libblas.so.3")
    blas_threads = None
    try:  # OpenBLAS (the libblas.so.3 alternative MUMPS links to) reports its thread count
        import ctypes

        blas_threads = int(ctypes.CDLL(blas).openblas_get_num_threads())
    except (OSError, AttributeError):
        pass
    print(f"# DOLFINx {dolfinx.__version__}, PETSc {'.'.join(map(str, PETSc.Sys.getVersion()))}, "
          f"1 MPI rank, threads {env}, BLAS {blas} ({blas_threads} threads)", flush=True)

    for pair in a.pairs:
        try:
            W, md = build(msh, pair)
        except Exception as e:  # pragma: no cover - depends on the DOLFINx version
            print(f"# pair {pair}: not supported by this DOLFINx ({type(e).__name__}: {e}); skipped", flush=True)
            continue
        V0, _ = W.sub(0).sub(0).collapse()
        Q0 = fem.FunctionSpace(msh, ("DG", 0))
        eta, phi = fem.Function(Q0), fem.Function(Q0)
        eta.x.array[:nel] = np.asarray(d["eta"], float)[oci[:nel]]
        phi.x.array[:nel] = np.asarray(d["phi"], float)[oci[:nel]]
        (u, p), (v, q) = ufl.TrialFunctions(W), ufl.TestFunctions(W)
        dx = ufl.dx(metadata=md)
        Dd = lambda w: ufl.dev(ufl.sym(ufl.grad(w)))
        f = ufl.as_vector((0.0, -phi))
        a_form = fem.form(2.0 * eta * ufl.inner(Dd(u), Dd(v)) * dx - p * ufl.div(v) * dx - q * ufl.div(u) * dx)
        L_form = fem.form(ufl.inner(f, v) * dx)
        Wx, Wz = W.sub(0).sub(0), W.sub(0).sub(1)
        plate_x = fem.locate_dofs_topological(Wx, fdim, plate_f)
        rig_x = fem.locate_dofs_topological(Wx, fdim, rigid_f)
        rig_z = fem.locate_dofs_topological(Wz, fdim, rigid_f)
        toe_x = fem.locate_dofs_topological(Wx, 0, toe_v)
        toe_z = fem.locate_dofs_topological(Wz, 0, toe_v)
        rig_x = np.setdiff1d(rig_x, toe_x).astype(np.int32)
        S = PETSc.ScalarType
        bcs = [fem.dirichletbc(S(-1.0), rig_x, Wx), fem.dirichletbc(S(0.0), rig_z, Wz),
               fem.dirichletbc(S(0.0), plate_x, Wx), fem.dirichletbc(S(0.0), toe_z, Wz)]
        n_dir = len(np.unique(np.concatenate([plate_x, rig_x, rig_z, toe_z])))
        ndofs = W.dofmap.index_map.size_local * W.dofmap.index_map_bs

        t_ass, t_fac, t_sol, res = [], [], [], None
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            A = fp.assemble_matrix(a_form, bcs=bcs)
            A.assemble()
            b = fp.assemble_vector(L_form)
            fp.apply_lifting(b, [a_form], bcs=[bcs])
            b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            fp.set_bc(b, bcs)
            t1 = time.perf_counter()
            ksp = PETSc.KSP().create(comm)
            ksp.setOperators(A)
            ksp.setType("preonly")
            pc = ksp.getPC()
            pc.setType("lu")
            pc.setFactorSolverType("mumps")
            x = A.createVecRight()
            t2 = time.perf_counter()
            ksp.setUp()
            t3 = time.perf_counter()
            ksp.solve(b, x)
            t4 = time.perf_counter()
            t_ass.append(t1 - t0)
            t_fac.append(t3 - t2)
            t_sol.append(t4 - t2)
            r = b.duplicate()
            A.mult(x, r)
            r.axpy(-1.0, b)
            res = r.norm() / max(b.norm(), 1e-300)
            reason = ksp.getConvergedReason()
            ksp.destroy(), A.destroy(), b.destroy(), x.destroy(), r.destroy()
        out = {"pair": pair, "elements": int(nel), "dofs": int(ndofs), "dirichlet": int(n_dir),
               "assemble_s": min(t_ass), "factor_s": min(t_fac), "solve_s": min(t_sol),
               "total_s": min(t_ass) + min(t_sol), "repeat": a.repeat, "relative_residual": float(res),
               "ksp_reason": int(reason), "mpi_ranks": comm.size, "blas_threads": blas_threads,
               "omp_num_threads": env["OMP_NUM_THREADS"], "mumps_openmp": False,
               "blas": os.path.basename(os.path.dirname(blas)), "dolfinx": dolfinx.__version__,
               "max_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
        print("DOLFINX_JSON " + json.dumps(out), flush=True)


if __name__ == "__main__":
    sys.exit(main())
