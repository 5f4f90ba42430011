"""The constitutive law, taken from the shared :mod:`csplow.rheology` (one definition for all models).

Only thin, vectorised adapters live here: the FEM works in units of the plate depth d, the speed v
and rho_s g d, so the inertial number reads I = c_I gamma_dot / sqrt(p) with
c_I = v d_g / (d sqrt(g d)).
"""

from __future__ import annotations

import numpy as np

from csplow import rheology


#: where the rate term a I of phi_eq(I) = phi_c - a I acts (``fem.rate_terms``): (in mu_eff, in tan psi)
RATE_TERMS = {"both": (True, True), "friction": (True, False), "dilatancy": (False, True)}


class Law:
    """mu_eff(phi, I) = mu(I) + K (phi - phi_eq(I)) and tan psi, for one scene's ``[material]``.

    ``c_I`` turns dimensionless (gamma_dot, p) into the inertial number. ``a`` is the slope of phi_eq(I)
    seen by the friction, ``a_psi`` (default ``a``) the one seen by the dilatancy. The law has them equal;
    ``fem.rate_terms`` sets one of them to zero to tell apart what the rate term does (docs/localisation.md):
    in mu_eff it is a rate strengthening K a I, in tan psi an over-dilation, the sheared material driven
    to phi_c - a I, looser than critical.

    >>> law = Law(0.4, 0.7, 0.3, 0.6, 2.0, 0.2, c_I=0.01, a_psi=0.0)
    >>> float(law.tan_psi(0.6, 0.1)), round(float(law.mu_eff(0.6, 0.1) - rheology.mu_I(0.1, 0.4, 0.7, 0.3)), 12)
    (0.0, 0.04)
    """

    def __init__(self, mu_s, mu_2, I0, phi_c, K, a, c_I, a_psi=None):
        self.mu_s, self.mu_2, self.I0 = float(mu_s), float(mu_2), float(I0)
        self.phi_c, self.K, self.a, self.c_I = float(phi_c), float(K), float(a), float(c_I)
        self.a_psi = self.a if a_psi is None else float(a_psi)

    @classmethod
    def from_scene(cls, scene):
        m = scene.material
        d, v, g = scene.plate.depth, scene.plate.speed, scene.bed.gravity
        in_mu, in_psi = RATE_TERMS[scene.fem.rate_terms]
        a = m.phi_eq_slope
        return cls(m.mu_s, m.mu_2, m.I0, m.phi_c, m.dilatancy_K, a if in_mu else 0.0,
                   v * m.grain_diameter / (d * np.sqrt(g * d)), a_psi=a if in_psi else 0.0)

    def inertial(self, gamma_dot, p):
        """I = c_I gamma_dot / sqrt(p) (p > 0 assumed clamped by the caller)."""
        return self.c_I * gamma_dot / np.sqrt(p)

    def mu_eff(self, phi, I):
        """mu_eff = mu(I) + tan psi (continuum convention, rheology.mu_eff)."""
        return rheology.mu_eff(phi, I, self.mu_s, self.mu_2, self.I0, self.phi_c, self.K, self.a)

    def dmu_eff_dI(self, I):
        """d mu_eff / dI = dmu/dI + K a."""
        return rheology.dmu_dI(I, self.mu_s, self.mu_2, self.I0) + self.K * self.a

    def tan_psi(self, phi, I):
        """tan psi = K (phi - phi_eq(I)) (rheology.tan_psi, with phi_eq's slope a_psi); div u = tan psi gamma_dot."""
        return rheology.tan_psi(phi, I, self.phi_c, self.K, self.a_psi)
