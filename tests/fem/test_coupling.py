"""The march's coupling of flow and packing (csplow.fem.coupling) against the exact solution of a sheared point.

The point: a material element sheared at γ̇(φ) = γ̇₀ (1 + c (φ_eq − φ)) (a denser element is stronger and shears
more slowly: the strength's feedback on the flow) dilates at the law's rate, φ̇ = −φ K (φ − φ_eq) γ̇ / (1 + K φ γ̇ δ)
with δ the step the rate is made implicit over (alg2.dilatancy_rate). The staggered step takes the flow at φⁿ; the
midpoint step (coupling.midpoint_corrector) at the half step; both carry φ as the MUSCL transport does. The
reference is scipy's solve_ivp at rtol 1e-12.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from csplow.fem.coupling import COUPLINGS, midpoint_corrector, predictor_dt

K, PHI_EQ, GD0, C = 4.38, 0.595, 10.0, 10.0  # the paper's K; a band's γ̇ ~ 10 v/d (docs/localisation.md)
PHI0, T_END = 0.63, 0.1  # the band's dense start; 0.1 d of travel: φ − φ_eq falls by e^-1.2


def shear_rate(phi):
    return GD0 * (1.0 + C * (PHI_EQ - phi))


def rate(phi_flow, phi_dilatancy, delta):
    """div u: the dilatancy of the element at phi_dilatancy, sheared as the flow of phi_flow says."""
    gd = shear_rate(phi_flow)
    return K * (phi_dilatancy - PHI_EQ) * gd / (1.0 + K * phi_dilatancy * gd * delta)


def advance(phi, g, dt):
    """The point's φ carried over dt at a fixed div u = g by Heun's step, as the MUSCL transport carries it
    (csplow.fem.transport: its time step is second order; the upwind one's forward Euler is first order)."""
    phi1 = phi * (1.0 - dt * g)
    return 0.5 * (phi + phi1 * (1.0 - dt * g))


def march(coupling, n):
    dt, phi = T_END / n, PHI0
    for _ in range(n):
        g = rate(phi, phi, predictor_dt(dt, coupling))
        if coupling == "midpoint":
            g = midpoint_corrector(phi, g, lambda half, start: rate(half, start, 0.5 * dt), advance,
                                   lambda g_: g_, dt)
        phi = advance(phi, g, dt)
    return phi


def exact():
    sol = solve_ivp(lambda t, y: -y * K * (y - PHI_EQ) * shear_rate(y), (0.0, T_END), [PHI0], rtol=1e-12,
                    atol=1e-14, method="Radau")
    return float(sol.y[0, -1])


@pytest.mark.parametrize("coupling, order", [("staggered", 1.0), ("midpoint", 2.0)])
def test_coupling_order_against_the_sheared_point(coupling, order):
    """Halving Δt from 0.1/4 to 0.1/64 d/v (K φ γ̇ Δt from 0.45 to 0.03), the error in φ at 0.1 d falls at the
    coupling's order: staggered 1 (measured 0.96–1.00), midpoint 2 (measured 2.00–2.04); each observed order
    within 0.15 of it on the three finest halvings."""
    ref = exact()
    err = np.array([abs(march(coupling, n) - ref) for n in (4, 8, 16, 32, 64)])
    orders = np.log2(err[:-1] / err[1:])
    assert np.all(np.abs(orders[1:] - order) < 0.15), (err, orders)


def test_midpoint_error_is_far_below_the_staggered_at_the_plows_time_step():
    """At Δt = 0.0125 d/v (h/4 on h = 0.05 d, the step whose renewals are twice the converged size) the midpoint
    step's error is below a twentieth of the staggered step's (measured 1/32), for two solves per step instead
    of one."""
    ref = exact()
    n = int(round(T_END / 0.0125))
    e_st, e_mid = (abs(march(c, n) - ref) for c in COUPLINGS)
    assert e_mid < e_st / 20, (e_st, e_mid)


def test_an_unknown_coupling_is_refused():
    with pytest.raises(ValueError, match="allowed"):
        predictor_dt(0.1, "trapezoidal")
