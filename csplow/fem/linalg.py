"""Direct solves with MKL PARDISO (pypardiso), keeping one factorisation for many right-hand sides."""

from __future__ import annotations

import os
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu


def new_pardiso(mtype: int):
    """A pypardiso solver of matrix type ``mtype``, or None without pypardiso.

    pypardiso looks for MKL's library on every construction (find_library, then a recursive glob of
    the prefix: 1.3-2.3 s here, more than a small factorisation); the path it found is put in
    ``PYPARDISO_MKL_RT``, pypardiso's own setting for it, so that later solvers open it directly
    (a fluidity solver is built per step with the moving top)."""
    try:
        import pypardiso
    except ImportError:  # pragma: no cover - pypardiso is a dependency on x86_64
        return None
    ps = pypardiso.PyPardisoSolver(mtype=mtype)
    os.environ.setdefault("PYPARDISO_MKL_RT", ps.libmkl._name)
    return ps


class _PardisoHandle:
    """What owns a PARDISO handle ``_ps`` (None once freed, or without pypardiso) releases it."""

    def free(self):
        """Release PARDISO's factors and handle (they live in MKL's memory, which Python's collector does
        not see: a run that builds a new solver every step and never frees the old one runs out of memory)."""
        if self._ps is not None:
            self._ps.free_memory(everything=True)
            self._ps = None

    def __del__(self):
        try:
            self.free()
        except Exception:  # pragma: no cover - at interpreter exit MKL may already be unloaded
            pass


class Factorised(_PardisoHandle):
    """LU (PARDISO, real unsymmetric) of a sparse matrix; ``solve(b)`` re-uses the factors.

    Every factorisation is checked with one random right-hand side: where the relative residual of
    the solve exceeds ``check`` (1e-6), iterative refinement is switched on (2 steps); where it still
    does, the factors are replaced by SuperLU's. ``fallback`` says which was needed (None, "refinement",
    "superlu"), ``residual`` what the final check measured. Why: PARDISO's perturbed pivots (iparm 10)
    need the refinement on some meshes — without it, solves on the plow's 4.5 d domain at h = 0.125 d had
    residuals of order 1 and ALG2 diverged at once, and on some moved meshes even 2 steps left residuals
    of 10-10^3. Falls back to SuperLU when pypardiso is not importable.
    """

    def __init__(self, A: sp.spmatrix, refinement: int = 2, check: float = 1e-6):
        self.refinement, self.check = int(refinement), check
        self._ps = None
        self.refactorise(A)

    def refactorise(self, A: sp.spmatrix) -> "Factorised":
        """Factorise new values, re-using the PARDISO handle (creating one searches the file system for
        MKL, ~1.4 s, more than a small factorisation) and checking the factors as the first time."""
        A = sp.csr_matrix(A)
        A.sort_indices()
        self.A = A
        self.fallback, self.solves = None, 0
        t0 = time.perf_counter()
        if self._ps is None:
            self._ps = new_pardiso(11)
        if self._ps is not None:
            # saddle-point systems: MKL's defaults (iparm(1) = 0) lose accuracy on the zero pressure
            # block (the Stokes MMS stalls at 1e-2); explicit scaling + weighted matching (11, 13),
            # METIS ordering (2), a 1e-8 pivot perturbation (10) and 2 steps of iterative refinement (8) fix it.
            # Each refinement step is one more back-substitution: the ALG2 iterations, which need far
            # less than the 1e-13 residual that 2 steps reach, ask for none (1e-7, 2.4x faster solves)
            # unless the check below finds the factors need it.
            for i, val in ((1, 1), (2, 2), (8, self.refinement), (10, 8), (11, 1), (13, 1)):
                self._ps.set_iparm(i, val)
            self._ps.factorize(A)
            self._lu = None
        else:
            self._lu = splu(A.tocsc())
        check = self.check
        self.residual = self._check_residual() if check else None
        if check and self._ps is not None and not self.residual <= check:
            if self.refinement < 2:
                self._ps.set_iparm(8, 2)
                self.fallback = "refinement"
                self.residual = self._check_residual()
            if not self.residual <= check:
                self.free()
                self._ps, self._lu = None, splu(A.tocsc())
                self.fallback = "superlu"
                self.residual = self._check_residual()
        self.factor_seconds = time.perf_counter() - t0
        self.solves = 0
        return self

    @property
    def accurate(self) -> bool:
        """The last check's residual is within ``check`` (True when unchecked)."""
        return self.residual is None or self.residual <= self.check

    def _check_residual(self) -> float:
        b = np.random.default_rng(0).standard_normal(self.A.shape[0])
        x = self.solve(b)
        return float(np.linalg.norm(self.A @ x - b) / np.linalg.norm(b))

    def solve(self, b: np.ndarray) -> np.ndarray:
        self.solves += 1
        if self._ps is None:
            return self._lu.solve(b)
        self._ps.set_phase(33)
        x = self._ps._call_pardiso(self.A, np.ascontiguousarray(b, dtype=np.float64))
        return x


class SymmetricSolver(_PardisoHandle):
    """x = J⁻¹ b for a sequence of real symmetric sparse matrices J that share one sparsity pattern
    (the Jacobians of a Newton iteration, K + diag(d) for a fixed K).

    PARDISO's LDLᵀ with Bunch-Kaufman pivoting (mtype −2: J may be indefinite), its upper triangle
    passed; the fill-reducing ordering and symbolic factorisation (phase 11) are done once per
    pattern and every matrix costs one numerical factorisation and solve (phase 23). Why: the nonlocal
    fluidity's Newton factorises a new Jacobian several thousand times per plow run, and SuperLU's
    ``splu`` (which orders and analyses every time) was 3-6x slower on them
    (``python validation/bench_fluidity_solve.py``). Each solution's residual is checked (one product
    with J); where it exceeds ``check`` (relative), SuperLU's solution is returned instead and counted
    in ``fallbacks``, as is every solve of a matrix whose pattern lacks a diagonal entry (PARDISO's
    symmetric factorisations need it stored); ``analyses`` counts the patterns analysed. Without
    pypardiso every solve is SuperLU's.

    >>> import scipy.sparse as sp
    >>> K = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(5, 5), format="csr")
    >>> s = SymmetricSolver()
    >>> x = s.solve(K + sp.diags([-3.0] * 5), np.ones(5))     # indefinite: eigenvalues -2.7 ... 0.7
    >>> bool(np.allclose((K - 3.0 * sp.eye(5)) @ x, 1.0)), s.fallbacks
    (True, 0)
    """

    def __init__(self, check: float = 1e-10):
        self.check = check
        self.fallbacks = self.solves = self.analyses = 0
        self._pattern = None  # (indptr, indices) of the analysed J
        self.analysed = None  # the analysed J itself
        self._upper = None  # positions of J's upper triangle in J.data
        self._ps = new_pardiso(-2)
        if self._ps is not None:
            for i, val in ((1, 1), (2, 2), (8, 0), (10, 8), (11, 1), (13, 1)):
                self._ps.set_iparm(i, val)

    def _analyse(self, J: sp.csr_matrix):
        """Order and analyse J's pattern; nothing (``_upper`` None) where a diagonal entry is not stored,
        which PARDISO's symmetric solvers need (a zero there must be stored explicitly).

        The analysis depends on J's values too (the weighted matching and scaling, iparm 11 and 13, are
        chosen here), so the factors of later matrices depend on the one analysed: ``analysed`` keeps it,
        and :meth:`analyse` with it restores a solver that gives the same solutions to the last bit (a
        resumed plow run)."""
        self.analysed = J.copy()
        rows = np.repeat(np.arange(J.shape[0]), np.diff(J.indptr))
        self._pattern = (J.indptr.copy(), J.indices.copy())
        if np.count_nonzero(J.indices == rows) < J.shape[0]:
            self._upper = None
            return
        self._upper = np.flatnonzero(J.indices >= rows)
        self._U = sp.csr_matrix((J.data[self._upper], J.indices[self._upper],
                                 np.r_[0, np.cumsum(np.bincount(rows[self._upper], minlength=J.shape[0]))]),
                                shape=J.shape)
        self._ps.set_phase(11)
        self._ps._call_pardiso(self._U, np.zeros(J.shape[0]))
        self.analyses += 1

    def analyse(self, J: sp.spmatrix):
        """Analyse ``J`` (ordering, matching and scaling) for the matrices of its pattern that follow."""
        J = sp.csr_matrix(J)
        J.sort_indices()
        if self._ps is not None:
            self._analyse(J)

    def _superlu(self, J, b):
        self.fallbacks += 1
        return splu(J.tocsc(), permc_spec="MMD_AT_PLUS_A").solve(b)

    def solve(self, J: sp.spmatrix, b: np.ndarray) -> np.ndarray:
        J = sp.csr_matrix(J)
        J.sort_indices()
        self.solves += 1
        if self._ps is None:
            return splu(J.tocsc(), permc_spec="MMD_AT_PLUS_A").solve(b)
        pat = self._pattern
        if pat is None or not (np.array_equal(pat[0], J.indptr) and np.array_equal(pat[1], J.indices)):
            self._analyse(J)
        if self._upper is None:
            return self._superlu(J, b)
        self._U.data[:] = J.data[self._upper]
        self._ps.set_phase(23)
        x = self._ps._call_pardiso(self._U, np.ascontiguousarray(b, dtype=np.float64))
        if not np.linalg.norm(J @ x - b) <= self.check * max(np.linalg.norm(b), 1e-300):
            return self._superlu(J, b)
        return x


class SaddleSolver:
    """Solves  [A  -B^T; -B  0] [u; p] = [f; -G]  with Dirichlet velocity dofs eliminated.

    ``A`` (nu x nu) symmetric velocity block, ``B`` (np x nu) with B[k, i] = int s_k div v_i.
    One factorisation; ``solve`` takes the right-hand sides and the Dirichlet values. ``factorised``: a
    :class:`Factorised` to re-factorise for this system instead of a new one (its PARDISO handle and
    memory are re-used: the moving top builds a system per step; it keeps its own ``check``).
    """

    def __init__(self, A, B, dirichlet: np.ndarray, penalty_pressure: float = 0.0, Mp=None, refinement: int = 2,
                 factorised: Factorised | None = None, check: float = 1e-6):
        nu = A.shape[0]
        self.nu, self.np_ = nu, B.shape[0]
        mask = np.ones(nu, dtype=bool)
        mask[dirichlet] = False
        self.free = np.flatnonzero(mask)
        self.fixed = np.asarray(dirichlet, dtype=int)
        A = sp.csr_matrix(A)
        B = sp.csr_matrix(B)
        self.A_fd = A[self.free][:, self.fixed]
        self.B_d = B[:, self.fixed]
        Aff = A[self.free][:, self.free]
        Bf = B[:, self.free]
        C = None
        if penalty_pressure:
            C = -penalty_pressure * Mp
        K = sp.bmat([[Aff, -Bf.T], [-Bf, C]], format="csr")
        self.fact = (Factorised(K, refinement=refinement, check=check) if factorised is None
                     else factorised.refactorise(K))

    def solve(self, f: np.ndarray, G: np.ndarray, u_dir: np.ndarray):
        """f: velocity load (nu,), G: int g s_k (np,), u_dir: values at the Dirichlet dofs."""
        rhs_u = f[self.free] - self.A_fd @ u_dir
        rhs_p = -G + self.B_d @ u_dir
        x = self.fact.solve(np.concatenate([rhs_u, rhs_p]))
        u = np.zeros(self.nu)
        u[self.free] = x[: len(self.free)]
        u[self.fixed] = u_dir
        return u, x[len(self.free):]
