"""The direct solvers of csplow.fem.linalg against dense LAPACK solutions of the same systems."""

import numpy as np
import scipy.sparse as sp
from skfem import Basis, BilinearForm, ElementTriP1, MeshTri
from skfem.helpers import dot, grad

from csplow.fem.linalg import SymmetricSolver


@BilinearForm
def laplace(u, v, w):
    return dot(grad(u), grad(v))


def stiffness(n):
    m = MeshTri.init_tensor(np.linspace(0, 1, n), np.linspace(0, 1, n))
    return laplace.assemble(Basis(m, ElementTriP1())).tocsr()


def test_newton_sequence_on_one_pattern_is_exact_and_analysed_once():
    """K + diag(d_k) as the fluidity's Newton builds it: shifts that are positive, then negative enough to
    make J indefinite (so LDLᵀ must pivot) — each solution within 1e-10 of LAPACK's, one analysis."""
    K = stiffness(12)
    n = K.shape[0]
    rng = np.random.default_rng(3)
    s = SymmetricSolver()
    for shift in (50.0, 1.0, -0.5, -3.0, -20.0):
        J = K + sp.diags(shift * rng.uniform(0.5, 1.5, n))
        b = rng.standard_normal(n)
        if shift < 0:
            assert np.linalg.eigvalsh(J.toarray()).min() < 0  # the case is indefinite
        x = s.solve(J, b)
        exact = np.linalg.solve(J.toarray(), b)
        assert np.linalg.norm(x - exact) <= 1e-10 * np.linalg.norm(exact)
    assert s.analyses == 1 and s.fallbacks == 0 and s.solves == 5


def test_a_new_pattern_is_analysed_again():
    s = SymmetricSolver()
    for n in (8, 11):
        K = stiffness(n) + sp.eye(n * n)
        b = np.ones(K.shape[0])
        assert np.allclose(K @ s.solve(K, b), b, rtol=0, atol=1e-11)
    assert s.analyses == 2


def test_a_failed_check_falls_back_to_superlu_with_the_right_answer():
    """check = 0 fails every solve's residual test: SuperLU's solution is returned, still exact."""
    K = stiffness(9) + sp.eye(81)
    b = np.arange(81.0)
    s = SymmetricSolver(check=0.0)
    x = s.solve(K, b)
    assert s.fallbacks == 1
    assert np.allclose(x, np.linalg.solve(K.toarray(), b), rtol=1e-12, atol=0)


def test_a_pattern_without_its_diagonal_is_solved_by_superlu():
    """LDLᵀ needs the diagonal in the pattern (a saddle point's zero block stored explicitly): without
    it the solve is SuperLU's, counted as a fallback, and still exact."""
    J = sp.csr_matrix(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 2.0], [0.0, 2.0, 1.0]]))
    s = SymmetricSolver()
    x = s.solve(J, np.array([1.0, 2.0, 3.0]))
    assert s.fallbacks == 1 and s.analyses == 0
    assert np.allclose(J @ x, [1.0, 2.0, 3.0], rtol=0, atol=1e-14)
