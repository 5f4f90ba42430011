"""How a march step couples the flow and the packing (``fem.coupling``).

A step of the plow solves the quasi-static flow u for a packing φ and carries φ with it over Δt. The packing
sets the flow (the strength μ_eff(φ), the dilatancy tan ψ(φ)) and the flow moves the packing (dilatancy,
advection), so the step's order in Δt is set by the packing the flow is solved for:

``staggered`` (the default)
    u from φⁿ, with the dilatancy linearly implicit over Δt (csplow.fem.alg2.dilatancy_rate); then
    φⁿ⁺¹ = T(φⁿ, u, Δt). First order: the flow is a step behind the packing it moves, and in a band that
    softens as it dilates that lag feeds the force cycle (docs/localisation.md "The exponential dilatancy step").
``midpoint``
    the predictor u_p from φⁿ with the dilatancy implicit over Δt/2, φ* = T(φⁿ, u_p, Δt/2); the corrector u_c
    from the strength and weight of φ* and the dilatancy of φ̂ = φ* + (Δt/2) φⁿ div u_p (the packing the
    material at the half step started the step with: φ* without the predictor's dilatancy), implicit over Δt/2;
    then φⁿ⁺¹ = T(φⁿ, u_c, Δt). The implicit midpoint rule for the packing, second order with the MUSCL
    transport, whose Heun step carries φ's own factor in −φ div u to second order (the upwind transport's
    forward Euler leaves a first-order error ∝ (φ − φ_eq)², tests/fem/test_coupling.py). For the dilatancy's
    relaxation φ̇ = −k (φ − φ_eq) it is Crank–Nicolson, φⁿ⁺¹ − φ_eq = (φⁿ − φ_eq)(1 − kΔt/2)/(1 + kΔt/2):
    A-stable (bounded at any kΔt), not L-stable (for kΔt > 2 the step overshoots φ_eq, by less than it started
    from it), and, as the staggered step's, its rate stays bounded as γ̇ grows (at the tip, γ̇ ~ v/h): the
    corrector with the law's explicit rate at φ* stalls there (ALG2's residual at 7·10⁻³ on the third step of
    the 16-grain plate at h = 0.14 d). Two solves per step; the force and band recorded at step n are the
    predictor's, at φⁿ, as with the staggered step. The yield pressure, held over a solve and relaxed after it
    (fem.pressure_relaxation), is updated twice per step.

T is the φ transport (csplow.fem.transport), which sees the dilatancy through div u.
"""

from __future__ import annotations

COUPLINGS = ("staggered", "midpoint")


def predictor_dt(dt, coupling):
    """The time step the first solve of a step integrates the dilatancy over.

    >>> predictor_dt(0.1, "staggered"), predictor_dt(0.1, "midpoint")
    (0.1, 0.05)
    """
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling {coupling!r}: allowed {COUPLINGS}")
    return dt if coupling == "staggered" else 0.5 * dt


def midpoint_corrector(phi, u_p, solve, advance, divergence, dt):
    """The corrector of the midpoint coupling: φ* = advance(φ, u_p, Δt/2), φ̂ = φ* + (Δt/2) φ divergence(u_p),
    then ``solve(φ*, φ̂)`` (the flow at the half step: the strength of φ*, the dilatancy of φ̂ implicit over Δt/2);
    returns what ``solve`` returns. The step then carries φ (from φⁿ, not φ*) with the corrector's flow over the
    whole Δt.

    On the relaxation of a sheared point (φ̇ = −φ g, g = k (φ − φ_eq), k fixed) the whole step is
    Crank–Nicolson:

    >>> k, phi_eq, dt = 4.0, 0.6, 0.1
    >>> def g(phi, dt_d):  # the linearly implicit rate over dt_d, as alg2.dilatancy_rate
    ...     return k * (phi - phi_eq) / (1.0 + k * phi * dt_d)
    >>> advance = lambda phi, g_, dt_: phi * (1.0 - dt_ * g_)
    >>> phi0 = 0.61
    >>> g_c = midpoint_corrector(phi0, g(phi0, dt / 2), lambda half, start: g(start, dt / 2), advance,
    ...                          lambda g_: g_, dt)
    >>> x = k * phi0 * dt
    >>> bool(abs((advance(phi0, g_c, dt) - phi_eq) / (phi0 - phi_eq) - (1 - x / 2) / (1 + x / 2)) < 1e-12)
    True
    """
    phi_half = advance(phi, u_p, 0.5 * dt)
    return solve(phi_half, phi_half + 0.5 * dt * phi * divergence(u_p))
