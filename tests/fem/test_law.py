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


def _relax(law, phi0, gd, p, dt, n, step):
    """A material point sheared at gamma_dot under the march's dilatancy: d phi/dt = -phi div u."""
    phi, out = phi0, [phi0]
    for _ in range(n):
        phi = phi * (1.0 - dt * float(dilatancy_rate(law, np.array(phi), gd, np.array(p), dt=dt, step=step)))
        out.append(phi)
    return np.array(out)


def test_dilatancy_steps_converge_at_first_order_with_the_exponential_error_smaller_by_y_over_phi_eq():
    """``fem.dilatancy_step``. At fixed γ̇ and I the point relaxes as dφ/dt = −K γ̇ φ (φ − φ_eq), whose exact
    solution (y = φ − φ_eq, c = K γ̇) is y(t) = φ_eq y0 e^{−c φ_eq t} / (φ_eq + y0 (1 − e^{−c φ_eq t})).
    Over two relaxation times, at x = K φ0 γ̇ Δt = 0.3, 0.15, 0.075, both steps are first order (observed
    order 1 ± 0.1). Their local errors are x²/2 · φ_eq/φ and x²/2 · y/φ (Taylor), so the exponential step's
    error is at most y0/φ_eq = 0.045 of the implicit one's (measured 0.021)."""
    law = Law.from_scene(SCENE)
    gd, I, phi0 = 10.0, 1e-3, 0.63
    p = (law.c_I * gd / I) ** 2
    phi_eq = law.phi_c - law.a * I
    c, y0 = law.K * gd, phi0 - phi_eq
    T = 2.0 / (c * phi_eq)
    e = np.exp(-c * phi_eq * T)
    exact = phi_eq + phi_eq * y0 * e / (phi_eq + y0 * (1.0 - e))
    err = {}
    for step in ("implicit", "exponential"):
        err[step] = []
        for x in (0.3, 0.15, 0.075):
            n = int(round(T * law.K * phi0 * gd / x))
            err[step].append(abs(_relax(law, phi0, gd, p, T / n, n, step)[-1] - exact))
        orders = np.log2(np.array(err[step][:-1]) / np.array(err[step][1:]))
        assert np.all(np.abs(orders - 1.0) < 0.1), (step, orders)
    assert np.all(np.array(err["exponential"]) < y0 / phi_eq * np.array(err["implicit"]))


def test_exponential_dilatancy_step_stops_at_phi_eq_where_the_step_is_far_too_large():
    """At the tip (γ̇ = 8/h, h = 0.1 d, Δt = 0.08 d/v: K φ γ̇ Δt = 17) the exponential step, like the implicit
    one (tests/fem/test_newton.py), takes φ monotonically to φ_eq and not past it: φ − φ_eq shrinks by
    e^{−17} per step, to round-off of φ_eq (1e-12) within two steps."""
    law = Law.from_scene(load_scene("paper-bulk"))
    gd, dt, I = 8 / 0.1, 0.08, 1e-3
    p = (law.c_I * gd / I) ** 2
    phi_eq = law.phi_c - law.a * I
    phi = _relax(law, 0.619, gd, p, dt, 20, "exponential")
    assert law.K * 0.619 * gd * dt > 10
    assert np.all(phi - phi_eq >= -1e-12) and np.all(np.diff(phi) <= 1e-15)
    assert abs(phi[2] - phi_eq) < 1e-12


def test_unknown_dilatancy_step_is_refused():
    with pytest.raises(InputError, match="fem.dilatancy_step.*implicit.*exponential"):
        SCENE.with_values({"fem.dilatancy_step": "midpoint"})
