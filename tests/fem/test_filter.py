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

And its discretisation error: on the plow's criss-cross mesh the filtered amplitude of a Neumann mode at
the over-nonlocal band's own scale (ℓk = 1, where m = 2 turns a mode's softening into strengthening)
converges to the symbol at second order, so the length the discrete filter applies is ℓ(1 + c h²/ℓ²).
The errors are measured on exact cell averages of the mode (the data the transport's P0 packing holds).
"""

import numpy as np
import pytest
from skfem import MeshTri

from csplow.fem.mesh import rectangle_mesh
from csplow.fem.plow import HelmholtzFilter
from csplow.fem.verification import cell_averages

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


@pytest.mark.parametrize("kx, kz", [(20.0, 0.0), (20.0, 20.0)])
def test_filter_converges_to_its_symbol_at_second_order(kx, kz):
    """ℓ = 0.05 d (the over-nonlocal studies' length), modes with ℓk = 1 and √2 on a box of side π/10 (a
    Neumann eigenmode), criss-cross meshes h = 0.039, 0.020, 0.0098 (ℓ/h = 1.3, 2.5, 5.1). Measured: errors
    of the plain filter's amplitude −0.0172, −0.0043, −0.0011 (ℓk = 1), orders 2.005 and 2.001; the length
    it applies 3.5 %, 0.86 %, 0.21 % long. Asserted: order within 2 ± 0.1 on each pair; the error doubled
    in the over-nonlocal packing (m = 2), as its formula says; the discrete filter smooths more than the
    exact one (the P0 → P1 → P0 transfer adds smoothing), so its length is never short."""
    ell, side = 0.05, np.pi / 10.0
    k2 = kx**2 + kz**2
    errors = []
    for n in (8, 16, 32):
        mesh = rectangle_mesh(n, n, 0.0, side, 0.0, side)
        mode = cell_averages(mesh, lambda x, z: np.cos(kx * x) * np.cos(kz * z))
        amps = []
        for m in (1.0, 2.0):
            friction, _ = HelmholtzFilter(mesh, ell, weight=m)(0.6 + 0.01 * mode)
            amps.append(((friction - 0.6) * mode).sum() / (mode * mode).sum() / 0.01)
        symbol = 1.0 / (1.0 + ell**2 * k2)
        errors.append(amps[0] - symbol)
        assert abs((amps[1] - (2.0 * symbol - 1.0)) - 2.0 * errors[-1]) < 1e-12
        assert amps[0] < symbol  # the applied length exceeds ℓ
    errors = np.abs(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(orders - 2.0) < 0.1), orders
    # at ℓ/h = 5 the applied length is within 0.5 % of ℓ
    assert np.sqrt((1.0 / (1.0 / (1.0 + ell**2 * k2) - errors[-1]) - 1.0) / k2) / ell - 1.0 < 0.005
