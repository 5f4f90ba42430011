"""The FEM's law adapter (csplow/fem/law.py) and the ``fem.rate_terms`` probe.

A material point sheared at a fixed inertial number I under the plow's linearly implicit dilatancy
(csplow.fem.alg2.dilatancy_rate, the rule every step uses) relaxes to a steady packing φ_ss, where
its friction is μ_eff(φ_ss, I). Exactly, with φ_eq(I) = φc − a I:

    rate_terms    φ_ss          μ_eff(φ_ss, I)
    both          φc − a I      μ(I)             (the critical state of the μ(I) law)
    friction      φc            μ(I) + K a I     (rate strengthening, no over-dilation)
    dilatancy     φc − a I      μ(I) − K a I     (over-dilation, no rate strengthening)
"""

import numpy as np
import pytest

from csplow import InputError, load_scene, rheology
from csplow.fem.alg2 import dilatancy_rate
from csplow.fem.law import Law

SCENE = load_scene("paper-bulk").with_values({"model": "fem"})


def steady_state(law, I, gd=20.0, dt=0.02, steps=4000):
    p = (law.c_I * gd / I) ** 2           # the pressure at which this shear rate has inertial number I
    phi = SCENE.material.phi0
    for _ in range(steps):
        phi = phi * (1.0 - dt * float(dilatancy_rate(law, np.array(phi), gd, np.array(p), dt=dt)))
    assert float(law.inertial(gd, p)) == pytest.approx(I, rel=1e-12)
    return phi


@pytest.mark.parametrize("terms, dphi_per_aI, dmu_per_KaI", [("both", -1, 0), ("friction", 0, +1),
                                                              ("dilatancy", -1, -1)])
def test_rate_terms_steady_states_are_the_analytic_ones(terms, dphi_per_aI, dmu_per_KaI):
    """Tolerance 1e-9 on φ_ss (4000 contracting steps) and on μ_eff; I = 0.05, a = 0.2 (paper-bulk):
    the terms being told apart are a I = 0.01 in φ and K a I = 0.044 in μ, far above it."""
    law = Law.from_scene(SCENE.with_values({"fem.rate_terms": terms}))
    m, I = SCENE.material, 0.05
    phi_ss = steady_state(law, I)
    assert phi_ss == pytest.approx(m.phi_c + dphi_per_aI * m.phi_eq_slope * I, abs=1e-9)
    mu_I = float(rheology.mu_I(I, m.mu_s, m.mu_2, m.I0))
    assert float(law.mu_eff(phi_ss, I)) == pytest.approx(
        mu_I + dmu_per_KaI * m.dilatancy_K * m.phi_eq_slope * I, abs=1e-9)


def test_both_is_the_shared_law():
    law, m = Law.from_scene(SCENE), SCENE.material
    phi, I = np.linspace(0.57, 0.64, 8), np.logspace(-4, -0.5, 8)
    args = (m.mu_s, m.mu_2, m.I0, m.phi_c, m.dilatancy_K, m.phi_eq_slope)
    assert np.array_equal(law.mu_eff(phi, I), rheology.mu_eff(phi, I, *args))
    assert np.array_equal(law.tan_psi(phi, I), rheology.tan_psi(phi, I, m.phi_c, m.dilatancy_K, m.phi_eq_slope))


def test_unknown_rate_terms_are_refused():
    with pytest.raises(InputError, match="fem.rate_terms.*both.*friction.*dilatancy"):
        SCENE.with_values({"fem.rate_terms": "none"})
