"""The nonlocal fluidity unit (csplow.fem.fluidity) against exact solutions.

1. Uniform shear: the nonlocal term vanishes and g = g_loc, i.e. μ = μ_eff(φ, I) (the local law).
2. A flowing strip next to unsheared material: where γ̇ = 0 the stress ratio of the flow rule is 0,
   the coupling is the constant c = μ_qs/(A d_g)², and the fluidity that diffuses in from the strip
   solves g'' = c g with g'(L) = 0: g = g(x_s) cosh((L − x)/ξ0)/cosh((L − x_s)/ξ0), ξ0 = A d_g/√μ_qs.
   The lumped P1 solution converges to it at second order, and so does the interior-penalty P1-DG one
   (FluidityDG) away from the strip's edge, where its g may jump by O(h).
3. FluidityDG's ξ → 0 limit is local element by element (the vertex P1 averages γ̇ over neighbours).
"""

import numpy as np
import pytest
from skfem import MeshTri

from csplow.fem.discrete import Discretisation
from csplow.fem.fluidity import Fluidity, FluidityDG
from csplow.fem.law import Law

# phi = phi_c: the threshold mu_qs is mu_s; a dilatant law (K a > 0) exercises the quadratic inverse
LAW = Law(mu_s=0.4, mu_2=0.7, I0=0.3, phi_c=0.6, K=2.0, a=0.2, c_I=0.01)
A, EPS = 0.5, 0.02  # A d_g / d = 0.01
XI0 = A * EPS / np.sqrt(LAW.mu_s)  # 0.0158


def strip(nx, length=0.2, x_s=0.04):
    m = MeshTri.init_tensor(np.linspace(0.0, length, nx + 1), np.linspace(0.0, 0.02, 3))
    D = Discretisation(m)
    fl = Fluidity(D, LAW, A=A, grain_ratio=EPS, g_min=1e-9, tol=1e-12)
    xv = m.p[0]
    gd = np.where(xv <= x_s + 1e-12, 5.0, 0.0)
    g = fl.solve_nodal(gd, np.ones_like(xv), np.full_like(xv, LAW.phi_c))
    return xv, g


@pytest.mark.parametrize("space", [Fluidity, FluidityDG])
def test_uniform_shear_gives_the_local_law(space):
    m = MeshTri.init_tensor(np.linspace(0, 1, 7), np.linspace(0, 1, 7))
    D = Discretisation(m)
    fl = space(D, LAW, A=A, grain_ratio=EPS, g_min=1e-9)
    for gd, p in ((0.5, 0.3), (20.0, 1.0)):
        g = fl.update(np.full((D.nel, D.nq), gd), np.full((D.nel, D.nq), p), np.full(D.nel, 0.61))
        I = LAW.inertial(gd, p)
        assert np.allclose(gd / (g + fl.g_min), LAW.mu_eff(0.61, I), rtol=1e-5)  # Newton tolerance 1e-6


def _error(nx):
    x_s, L = 0.04, 0.2  # x_s on a vertex at every level
    xv, g = strip(nx, L, x_s)
    gs = g[np.argmin(np.abs(xv - x_s))]
    far = xv > x_s + 1e-12
    exact = gs * np.cosh((L - xv[far]) / XI0) / np.cosh((L - x_s) / XI0)
    return np.max(np.abs(g[far] - exact)) / gs


def test_fluidity_decays_over_the_cooperativity_length():
    """Max error relative to g at the strip's edge: < 1 % at h = ξ0/4 and second order
    (measured 0.0038, 0.00098 at h = ξ0/2, ξ0/4: order 1.98)."""
    e1, e2 = _error(25), _error(50)  # h = 0.008 (xi0/2), 0.004
    assert e2 < 1e-2, e2
    assert np.log2(e1 / e2) == pytest.approx(2.0, abs=0.3), (e1, e2)


def _error_dg(nx, x_ref=0.08, x_far=0.1):
    """FluidityDG on the strip (elements with centroid x < x_s shear at γ̇ = 5): the vertex values'
    largest error beyond x_far against the exact decay, both normalised at x_ref (the decay's shape,
    free of the O(h) jump at the strip's edge). Near-square elements: interior penalty's constants grow
    with the aspect ratio."""
    L, x_s = 0.2, 0.04
    m = MeshTri.init_tensor(np.linspace(0.0, L, nx + 1), np.linspace(0.0, 0.02, nx // 10 + 1))
    D = Discretisation(m)
    fl = FluidityDG(D, LAW, A=A, grain_ratio=EPS, g_min=1e-9, tol=1e-12)
    gd = np.where(D.xq[0].mean(axis=1)[:, None] < x_s, 5.0, 0.0) * np.ones((1, D.nq))
    g = fl.vertex_values(fl.solve_quadrature(gd, np.ones_like(gd), np.full_like(gd, LAW.phi_c)))
    xv = m.p[0]
    far = xv > x_far
    exact = np.cosh((L - xv[far]) / XI0) / np.cosh((L - x_ref) / XI0)
    return np.max(np.abs(g[far] / g[np.argmin(np.abs(xv - x_ref))] - exact))


def test_discontinuous_fluidity_decays_over_the_cooperativity_length():
    """Second order (measured 1.74e-3, 4.67e-4 at h = ξ0/4, ξ0/8: order 1.9)."""
    e1, e2 = _error_dg(50), _error_dg(100)
    assert e2 < 1e-3, e2
    assert np.log2(e1 / e2) == pytest.approx(2.0, abs=0.3), (e1, e2)


def test_discontinuous_fluidity_is_local_element_by_element_as_xi_vanishes():
    """A shear rate in one element only, ξ ≪ h: FluidityDG gives that element its local fluidity and
    its neighbours none (to 1e-3 of it), while the vertex fluidity spreads it to the neighbours."""
    m = MeshTri.init_tensor(np.linspace(0, 1, 9), np.linspace(0, 1, 9))
    D = Discretisation(m)
    gd = np.zeros((D.nel, D.nq))
    k = 37
    gd[k] = 2.0
    p, phi = np.ones_like(gd), np.full(D.nel, 0.6)
    for space, spread in ((FluidityDG, False), (Fluidity, True)):
        fl = space(D, LAW, A=1e-4, grain_ratio=EPS, g_min=1e-9)
        g = fl.update(gd, p, phi)
        g_k = g[k].mean()
        others = np.delete(g, k, axis=0)
        if spread:
            assert others.max() > 0.1 * g_k, space
        else:
            assert others.max() < 1e-3 * g_k, space
            I = LAW.inertial(2.0, 1.0)
            assert 2.0 / (g_k + fl.g_min) == pytest.approx(LAW.mu_eff(0.6, I), rel=1e-3)


def test_creep_keeps_its_volume_only_when_asked():
    """fem.creep_dilates: the dilating rate is the flow's γ̇ (default) or the local law's rate μ g_loc.

    Where the fluidity is the local one (uniform shear) both give tan ψ γ̇; in sub-yield material
    (μ < μ_qs(φ), g from a neighbour) the default dilates at tan ψ γ̇ and ``creep_dilates=False`` gives 0;
    above the threshold with g > g_loc (creep-enhanced) the rate is μ g_loc < γ̇.
    """
    from csplow.fem.alg2 import dilatancy_rate

    m = MeshTri.init_tensor(np.linspace(0, 1, 5), np.linspace(0, 1, 5))
    D = Discretisation(m)
    fl = Fluidity(D, LAW, A=A, grain_ratio=EPS, g_min=1e-9)
    phi, p = 0.62, 0.8  # dense: tan psi > 0, mu_qs = 0.44
    shape = (D.nel, D.nq)
    gd = np.full(shape, 3.0)
    g_loc = fl.update(gd, np.full(shape, p), np.full(D.nel, phi))  # uniform: g = g_loc
    args = (LAW, np.full(shape, phi), gd, np.full(shape, p), 0.0, fl)
    total = dilatancy_rate(*args, g_q=g_loc)
    assert np.all(total > 0)
    assert np.allclose(dilatancy_rate(*args, g_q=g_loc, creep_dilates=False), total, rtol=1e-6)
    # sub-yield creep: mu = 0.3 < mu_qs
    g_sub = np.full(shape, 3.0 / 0.3)
    assert np.allclose(dilatancy_rate(*args, g_q=g_sub), total)
    assert np.all(dilatancy_rate(*args, g_q=g_sub, creep_dilates=False) == 0.0)
    # above the threshold with 5 % more than the local fluidity: mu = mu_eff/1.05, between mu_qs and mu_eff
    mu = 3.0 / (1.05 * g_loc)
    assert np.all((mu > 0.44) & (mu < LAW.mu_eff(phi, LAW.inertial(3.0, p))))
    part = dilatancy_rate(*args, g_q=1.05 * g_loc, creep_dilates=False)
    assert np.all((part > 0) & (part < 0.9 * total))
