"""The Helmholtz filter of φ that the softening sees (``fem.filter_length`` ℓ, ``fem.filter_weight`` m;
csplow.fem.plow.HelmholtzFilter): μ_eff sees φ_law = m φ̄ + (1 − m) φ and tan ψ sees φ̄ = (1 − ℓ²∇²)⁻¹ φ
(natural boundary conditions) or, with ``fem.filter_dilatancy = "local"``, φ itself.

Two exact properties are checked:
* it keeps the integral of φ (∫ φ̄ = ∫ φ under natural boundary conditions, and the weights sum to one),
  to round-off, for any m;
* a Neumann eigenmode cos(kx) of the strip is damped by the filter's symbol 1/(1 + ℓ²k²), so φ_law has
  the amplitude m/(1 + ℓ²k²) + 1 − m: the plain filter (m = 1) smooths a dilated band, the over-nonlocal
  one (m > 1) damps it further, and reverses it (negative amplitude) for m > 1 + 1/(ℓk)²: a narrow
  band's own dilation then strengthens it. Tolerance 1 % of the unit amplitude, the P1/P0
  discretisation error on h = λ/64.
"""

import numpy as np
import pytest
from skfem import MeshTri

from csplow.fem.plow import HelmholtzFilter

L = 1.0


def strip(n=64):
    return MeshTri.init_tensor(np.linspace(0.0, L, n + 1), np.linspace(0.0, 0.25, n // 4 + 1))


def centroids(mesh):
    return mesh.p[:, mesh.t].mean(axis=1)


def areas(mesh):
    p, t = mesh.p, mesh.t
    return 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                        - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))


@pytest.mark.parametrize("m", [1.0, 2.0, 3.5])
def test_filter_keeps_the_integral_of_phi(m):
    mesh = strip(32)
    phi = 0.6 + 0.03 * np.random.default_rng(3).random(mesh.t.shape[1])
    A = areas(mesh)
    for out in HelmholtzFilter(mesh, 0.1, weight=m)(phi):
        assert abs((A * out).sum() - (A * phi).sum()) < 1e-12 * (A * phi).sum()
        assert not np.allclose(out, phi)  # it did filter


@pytest.mark.parametrize("m", [1.0, 2.0, 4.0])
def test_filter_damps_a_neumann_mode_by_its_symbol(m):
    mesh = strip(64)
    k, ell = 2.0 * np.pi / L * 1.0, 0.1
    x = centroids(mesh)[0]
    mode = np.cos(k * x)
    friction, dilatancy = HelmholtzFilter(mesh, ell, weight=m)(0.6 + 0.01 * mode)
    amp, amp_psi = [((out - 0.6) * mode).sum() / (mode * mode).sum() / 0.01 for out in (friction, dilatancy)]
    expected = m / (1.0 + (ell * k) ** 2) + 1.0 - m
    assert abs(amp - expected) < 0.01
    assert abs(amp_psi - 1.0 / (1.0 + (ell * k) ** 2)) < 0.01  # the dilatancy sees the plain filter
    _, local = HelmholtzFilter(mesh, ell, weight=m, dilatancy="local")(0.6 + 0.01 * mode)
    assert np.array_equal(local, 0.6 + 0.01 * mode)  # or the packing itself
    # a band's own dilation counts against it: the short-wave response drops below the plain filter's
    assert amp <= 1.0 / (1.0 + (ell * k) ** 2) + 1e-12
    assert (amp < 0) == (m > 1.0 + 1.0 / (ell * k) ** 2)
