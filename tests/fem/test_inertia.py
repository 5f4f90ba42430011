"""The bed's inertia (``fem.inertia``): the discrete mass and convection, and the plow's work balance with them.

With ρ Du/Dt in the momentum balance the consistent plate force and the balance of csplow.fem.power gain the
inertial force's work, ∫ ρ Du/Dt · u_lab; the balance must still close to the ALG2 tolerance, with that term
far above the tolerance (so a missing or mis-signed term, or one taken in the plate frame, breaks it).
"""

import numpy as np
import pytest
from skfem import Basis, ElementTriCCR, ElementVector

from csplow import load_scene
from csplow.fem import run
from csplow.fem.discrete import Discretisation
from csplow.fem.mesh import plow_mesh
from csplow.fem.power import power_balance

TOL = 4e-3  # as tests/fem/test_power.py: 4 x the ALG2 tolerance


def test_convection_of_a_linear_field_is_its_exact_acceleration():
    """For u linear, (u·∇)u is linear and both lie in P2: ∫ m (u·∇)u · v must equal M a, a = (u·∇)u,
    to round-off."""
    mesh = plow_mesh(0.25, 2.0, 1.0, 1.0)
    D = Discretisation(mesh)
    exact = Basis(mesh, ElementVector(ElementTriCCR()), intorder=6)  # its L2 projection is exact on P2+bubble
    G, c = np.array([[0.3, -0.7], [1.1, -0.3]]), np.array([0.2, -0.5])

    def velocity(x):
        return np.einsum("ij,j...->i...", G, x) + c[:, None, None]

    def acceleration(x):
        return np.einsum("ij,j...->i...", G, velocity(x))

    u, a = exact.project(velocity), exact.project(acceleration)
    m = np.full((D.nel, D.nq), 0.63)
    C = D.convection_load(u, m)
    np.testing.assert_allclose(C, D.mass_matrix(m) @ a, atol=1e-14 * np.abs(C).max())
    assert np.abs(C).max() > 1e-3


@pytest.fixture(scope="module")
def heavy():
    """paper-bulk, dense, h = 0.14 d, 4 steps, inertia 2000 times the physical (ρ v²/(ρ g d) ≈ 4)."""
    sc = load_scene("paper-bulk").with_values({"model": "fem", "material.phi0": 0.63, "fem.mesh_h": 0.14,
                                               "fem.max_steps": 4, "drag.distance": 0.16, "fem.inertia": 2000.0})
    steps = []
    r = run(sc, on_step=lambda st: steps.append(power_balance(st.solver, st.state, st.phi, 0.6165)))
    return sc, r, steps


def test_balance_closes_with_the_inertial_work(heavy):
    sc, r, steps = heavy
    froude2 = sc.plate.speed**2 / (sc.bed.gravity * sc.plate.depth)
    assert r.extra["inertia_coefficient"] == pytest.approx(2000.0 * froude2)
    for b in steps:
        assert abs(b["residual"]) <= TOL * b["plate"], b
    # the term is not negligible: without it the balance fails by far more than the tolerance
    assert max(abs(b["inertia"]) / b["plate"] for b in steps) > 5 * TOL
    assert max(abs(b["residual"] + b["inertia"]) / b["plate"] for b in steps) > 5 * TOL
