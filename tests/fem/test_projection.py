"""ALG2's pointwise projection r s + √2 τ(√2 s) = |Λ| (csplow.fem.alg2.project): the closed form (δ = 0) and
the compiled per-point Newton (δ > 0) solve it, checked by putting the answer back into the equation with the
law's own τ (csplow.fem.alg2.shear_stress), over points spanning eight decades of |Λ| and ten of p."""

import numpy as np
import pytest

from csplow.fem.alg2 import SQ2, project, shear_stress
from csplow.fem.law import Law

# glass beads' μ(I) with the paper-bulk scene's dilatancy (K = 4.38, a = 0.2) and a c_I of the plow's size
LAW = Law(0.38, 0.64, 0.28, 0.6, 4.38, 0.2, c_I=0.0123)


def points(n=50_000, seed=1):
    rng = np.random.default_rng(seed)
    Lam = 10 ** rng.uniform(-6, 2, n)
    r = 10 ** rng.uniform(-3, 1, n)
    p = np.where(rng.random(n) < 0.05, 0.0, 10 ** rng.uniform(-8, 2, n))  # 5 % at the free surface, p = 0
    phi = rng.uniform(0.55, 0.65, n)
    return Lam, r, p, phi


def residual(s, Lam, r, p, phi, delta):
    tau, _ = shear_stress(SQ2 * s, p, phi, LAW, delta)
    return np.abs(r * s + SQ2 * tau - Lam) / Lam


def test_closed_form_solves_the_projection_to_round_off():
    """δ = 0: where |Λ| exceeds the yield stress √2 μ_qs p the root satisfies the equation to 1e-13 (relative);
    below it the point is rigid (s = 0 exactly); where p = 0 the material has no strength (s = |Λ|/r)."""
    Lam, r, p, phi = points()
    s = project(Lam, r, p, phi, LAW)
    tau0, _ = shear_stress(np.zeros_like(Lam), p, phi, LAW)
    yielded = Lam > SQ2 * tau0
    assert 0.2 < yielded.mean() < 0.95  # both kinds of point are tested
    assert np.all(s[~yielded] == 0.0)
    assert residual(s, Lam, r, p, phi, 0.0)[yielded].max() < 1e-13
    free = p == 0.0
    np.testing.assert_allclose(s[free], Lam[free] / r[free], rtol=1e-15)


@pytest.mark.parametrize("delta", [1e-3, 0.1])
def test_compiled_newton_solves_the_regularised_projection(delta):
    """δ > 0 (the scene's default is 10⁻³ v/d): every point yields (τ(0) = 0) and each is solved to its own
    residual 1e-12 |Λ| (asserted at 1e-10: round-off in τ at the largest p); warm-started from a guess 10 %
    off (as ALG2 does from the previous iterate) it reaches the same s to 1e-9."""
    Lam, r, p, phi = points()
    s = project(Lam, r, p, phi, LAW, delta)
    assert np.all(s > 0)
    assert residual(s, Lam, r, p, phi, delta).max() < 1e-10
    warm = project(Lam, r, p, phi, LAW, delta, s0=0.9 * s)
    np.testing.assert_allclose(warm, s, rtol=1e-9)


def test_closed_form_and_newton_agree_at_delta_zero():
    """The two ways of solving the δ = 0 projection agree to 1e-10 of the bracket |Λ|/r at every point (a
    relative error in s itself grows without bound where |Λ| just exceeds the yield stress and s → 0)."""
    Lam, r, p, phi = points(seed=2)
    diff = np.abs(project(Lam, r, p, phi, LAW) - project(Lam, r, p, phi, LAW, newton=True))
    assert np.all(diff <= 1e-10 * Lam / r), (diff / (Lam / r)).max()
