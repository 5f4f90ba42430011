r"""The constitutive law shared by the FEM and the DEM calibration: μ(I), critical-state dilatancy and
density-dependent friction, and the conversion between friction conventions.

All functions are vectorised over numpy arrays (quadrature points, particles, samples).

Inertial number and μ(I) (GDR MiDi 2004; Jop, Forterre & Pouliquen 2006)::

    I = γ̇ d_g / sqrt(p / ρ_s)
    μ(I) = μ_s + (μ_2 − μ_s) / (1 + I_0 / I)

Critical-state dilatancy (Roux & Radjai 1998; Pailha & Pouliquen 2009)::

    φ_eq(I) = φ_c − a I
    tan ψ   = K (φ − φ_eq(I))
    μ_eff   = μ(I) + tan ψ          (density-dependent friction)
    ∇·u     = tan ψ · γ̇             (dense dilates, loose compacts, critical neither)

Nonlocal granular fluidity (Kamrin & Koval 2012; Henann & Kamrin 2013), the internal length that
makes the quasi-static law well-posed (see :mod:`csplow.wellposedness`)::

    γ̇ = g μ,     ξ² ∇²g = g − g_loc(μ, p),     ξ(μ) = A d_g / sqrt(|μ − μ_s|)
    g_loc = I_loc(μ) sqrt(p/ρ_s) / (d_g μ),  I_loc = I_0 (μ − μ_s)/(μ_2 − μ) for μ_s < μ < μ_2, else 0

with μ = τ/p the stress ratio; A ≈ 0.48 for glass beads (Henann & Kamrin 2013).

Friction conventions. A plane-strain continuum yielding at τ = μ p with the 2D invariants
τ = sqrt(σ':σ'/2), p = −tr σ / 2 is a Mohr-Coulomb material with sin φ' = μ: that is the
*continuum* convention of every μ in a scene. The wedge model's μ is a sliding friction, tan φ'.

>>> round(float(sliding_from_continuum(0.5450)), 3), round(float(sliding_from_continuum(0.6151)), 3)
(0.65, 0.78)
>>> float(continuum_from_sliding(sliding_from_continuum(0.3)))
0.3
>>> float(mu_I(0.0, 0.38, 0.64, 0.279)), float(mu_I(0.279, 0.38, 0.64, 0.279))
(0.38, 0.51)
"""

from __future__ import annotations

import numpy as np


def inertial_number(gamma_dot, p, grain_diameter, grain_density):
    """I = γ̇ d_g / sqrt(p/ρ_s); I = inf where p = 0 and γ̇ > 0, 0 where γ̇ = 0."""
    gamma_dot = np.asarray(gamma_dot, dtype=float)
    p = np.asarray(p, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        I = gamma_dot * grain_diameter / np.sqrt(np.maximum(p, 0.0) / grain_density)
    return np.where(gamma_dot == 0.0, 0.0, I)


def mu_I(I, mu_s, mu_2, I0):
    """μ(I) = μ_s + (μ_2 − μ_s)/(1 + I_0/I), written as μ_s + (μ_2 − μ_s) I/(I + I_0) (finite at I = 0)."""
    I = np.asarray(I, dtype=float)
    return mu_s + (mu_2 - mu_s) * I / (I + I0)


def dmu_dI(I, mu_s, mu_2, I0):
    """dμ/dI = (μ_2 − μ_s) I_0 / (I + I_0)², for Newton linearisations."""
    I = np.asarray(I, dtype=float)
    return (mu_2 - mu_s) * I0 / (I + I0) ** 2


def phi_eq(I, phi_c, a):
    """Steady-state packing fraction φ_eq(I) = φ_c − a I."""
    return phi_c - a * np.asarray(I, dtype=float)


def tan_psi(phi, I, phi_c, K, a):
    """Dilatancy angle tan ψ = K (φ − φ_eq(I)): positive (dilation) for material denser than φ_eq."""
    return K * (np.asarray(phi, dtype=float) - phi_eq(I, phi_c, a))


def mu_eff(phi, I, mu_s, mu_2, I0, phi_c, K, a):
    """Density-dependent friction μ_eff = μ(I) + tan ψ (continuum convention)."""
    return mu_I(I, mu_s, mu_2, I0) + tan_psi(phi, I, phi_c, K, a)


def mu_quasistatic(phi, mu_s, phi_c, K):
    """μ_eff in the quasi-static limit I → 0: μ_s + K (φ − φ_c) (continuum convention).

    This is the friction law μ(φ) of the paper's wedge model once converted with
    :func:`sliding_from_continuum`.
    """
    return mu_s + K * (np.asarray(phi, dtype=float) - phi_c)


def material_mu_quasistatic(material, phi):
    """:func:`mu_quasistatic` with the parameters of a scene's ``[material]`` section."""
    return mu_quasistatic(phi, material.mu_s, material.phi_c, material.dilatancy_K)


def sliding_from_continuum(mu):
    """tan φ' from μ = sin φ': the friction of a sliding block with the same friction angle."""
    mu = np.asarray(mu, dtype=float)
    if np.any((mu <= -1) | (mu >= 1)):
        raise ValueError("a continuum friction sin(phi') must lie in (-1, 1)")
    return mu / np.sqrt(1.0 - mu**2)


def continuum_from_sliding(mu_sliding):
    """sin φ' from μ = tan φ'."""
    m = np.asarray(mu_sliding, dtype=float)
    return m / np.sqrt(1.0 + m**2)


def friction_angle_deg(mu_continuum):
    """The Mohr-Coulomb friction angle φ' (degrees) of a continuum friction μ = sin φ'."""
    return np.degrees(np.arcsin(np.asarray(mu_continuum, dtype=float)))


def passive_coefficient(mu_continuum):
    """Rankine's passive coefficient K_p = (1 + sin φ')/(1 − sin φ') = tan²(45° + φ'/2)."""
    s = np.asarray(mu_continuum, dtype=float)
    return (1.0 + s) / (1.0 - s)


def I_from_mu(mu, mu_s, mu_2, I0):
    """The inverse of μ(I): I_loc(μ) = I_0 (μ − μ_s)/(μ_2 − μ) for μ_s < μ < μ_2, 0 below μ_s, inf above μ_2.

    >>> float(I_from_mu(mu_I(0.01, 0.38, 0.64, 0.279), 0.38, 0.64, 0.279))
    0.01
    """
    mu = np.asarray(mu, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        I = I0 * (mu - mu_s) / (mu_2 - mu)
    return np.where(mu <= mu_s, 0.0, np.where(mu >= mu_2, np.inf, I))


def I_from_mu_eff(mu, phi, mu_s, mu_2, I0, phi_c, K, a):
    """The inverse of μ_eff(φ, I) = μ(I) + K (φ − φ_c + a I) in I (0 at or below μ_qs(φ) = μ_s + K (φ − φ_c)).

    With m = μ − μ_qs(φ) > 0 and b = K a, I solves b I² + (μ_2 − μ_s + b I_0 − m) I − m I_0 = 0 (the positive
    root; finite for every μ when b > 0, :func:`I_from_mu` when b = 0).

    >>> I = I_from_mu_eff(mu_eff(0.62, 0.05, 0.38, 0.64, 0.279, 0.6, 4.0, 0.2), 0.62, 0.38, 0.64, 0.279, 0.6, 4.0, 0.2)
    >>> round(float(I), 12)
    0.05
    """
    mu = np.asarray(mu, dtype=float)
    m = mu - mu_quasistatic(phi, mu_s, phi_c, K)
    b = K * a
    if b == 0.0:
        return I_from_mu(mu_s + m, mu_s, mu_2, I0)
    B = (mu_2 - mu_s) + b * I0 - m
    mp = np.maximum(m, 0.0)
    # the root written without cancellation: 2 m I0 / (B + sqrt(B^2 + 4 b m I0)) when B > 0
    disc = np.sqrt(B * B + 4.0 * b * mp * I0)
    with np.errstate(divide="ignore", invalid="ignore"):
        I = np.where(B > 0, 2.0 * mp * I0 / np.where(B > 0, B + disc, 1.0), (disc - B) / (2.0 * b))
    return np.where(m <= 0, 0.0, I)


def fluidity_local(mu, p, grain_diameter, grain_density, mu_s, mu_2, I0):
    """Local fluidity g_loc = γ̇_loc/μ = I_loc(μ) sqrt(p/ρ_s)/(d_g μ) (zero at or below μ_s)."""
    mu = np.asarray(mu, dtype=float)
    rate = np.sqrt(np.maximum(np.asarray(p, dtype=float), 0.0) / grain_density) / grain_diameter
    with np.errstate(divide="ignore", invalid="ignore"):
        g = I_from_mu(mu, mu_s, mu_2, I0) * rate / mu
    return np.where(mu > mu_s, g, 0.0)


def cooperativity_length(mu, grain_diameter, A, mu_s):
    """ξ(μ) = A d_g / sqrt(|μ − μ_s|): the nonlocal length, diverging at the yield threshold."""
    return A * grain_diameter / np.sqrt(np.abs(np.asarray(mu, dtype=float) - mu_s))
