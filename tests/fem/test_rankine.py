"""Rankine passive state (retaining-wall scene) and independence of the regularisation delta.

Quick CI level (h = 0.1 d, tip refined 8x); the refinement series is validation/fem_rankine.py.
Rankine's force is the exact collapse load of the *associated* material (tr D = mu gamma_dot: the
limit theorems hold); for the scene's incompressible material it is an upper bound, with Davis's
reduced friction giving the lower bound 0.873 (docs/fem.md "Rankine retaining wall").
"""

import numpy as np
import pytest

from csplow import load_scene
from csplow.fem.alg2 import ALG2
from csplow.fem.law import Law
from csplow.fem.limit import project_cone, solve_associated
from csplow.fem.problem import PlowProblem

SQ2 = np.sqrt(2.0)


@pytest.fixture(scope="module")
def solves():
    sc = load_scene("retaining-wall")
    pb = PlowProblem(h=0.1, grading=4.0, length=3.0, depth=sc.bed.depth / sc.plate.depth, tip_ratio=8.0)
    law = Law.from_scene(sc)
    phi0 = sc.material.phi0
    out = {}
    for delta in (1e-2, 1e-3, 1e-4):
        s = ALG2(pb, law, r0=1.0, tol=1e-4, max_iter=3000, phi_ref=phi0, delta=delta)
        st, info = s.solve(np.full(pb.disc.nel, phi0), s.initial_state())
        out[delta] = (st, info)
    exact = 0.5 * phi0 * (1 + sc.material.mu_s) / (1 - sc.material.mu_s)  # units rho_s g d^2
    return pb, out, exact, phi0


def test_converged(solves):
    _, out, _, _ = solves
    for delta, (_, info) in out.items():
        assert info["converged"], (delta, info["history"][-3:])


def test_force_independent_of_delta(solves):
    """Once delta <= 1e-3 v/d the plate force moves by less than 0.3 %; from 1e-2 by less than 1.5 %."""
    _, out, _, _ = solves
    F = {d: info["F_x"] for d, (_, info) in out.items()}
    assert abs(F[1e-3] - F[1e-4]) / F[1e-4] < 3e-3
    assert abs(F[1e-2] - F[1e-4]) / F[1e-4] < 1.5e-2


def test_wall_stress_is_rankine(solves):
    """Along the upper wall (-0.6 < z < -0.15) sigma_xx / (rho g |z|) = K_p = 3 within 1.5 %."""
    pb, out, _, phi0 = solves
    st, _ = out[1e-4]
    D = pb.disc
    sxx = -D.pressure(st["p"]) + st["lam"][0] / SQ2
    X, Z = D.xq
    sel = (X < 0.02) & (Z < -0.15) & (Z > -0.6)
    ratio = -sxx[sel] / (phi0 * -Z[sel])
    assert abs(ratio.mean() - 3.0) < 0.045


def test_incompressible_force_within_the_bounds(solves):
    """psi = 0: Davis's lower bound K*/K_p = 0.873 <= F/F_Rankine <= 1 (Radenkovic's upper bound);
    measured 0.955 at this level (validation/fem_rankine.py); the toe dof changes it by < 1 %."""
    _, out, exact, _ = solves
    info = out[1e-4][1]
    s_star = 0.5 / np.sqrt(1.25)  # tan phi* = sin phi' = 0.5
    assert ((1 + s_star) / (1 - s_star)) / 3.0 < info["F_x"] / exact < 1.0
    assert abs(info["F_x_toe"] - info["F_x"]) / exact < 0.01


def test_cone_projection():
    """Proj_K is idempotent, maps the polar cone to 0, and leaves x - Proj(x) orthogonal to Proj(x)."""
    rng = np.random.default_rng(3)
    a, s = rng.normal(size=500), rng.normal(size=(2, 500))
    qa, qs = project_cone(a, s, 0.5)
    assert np.all(qa >= 0.5 * np.sqrt((qs**2).sum(0)) - 1e-12)
    qa2, qs2 = project_cone(qa, qs, 0.5)
    assert np.allclose(qa2, qa) and np.allclose(qs2, qs)
    assert np.allclose((a - qa) * qa + ((s - qs) * qs).sum(0), 0.0, atol=1e-12)
    polar = 0.5 * a <= -np.sqrt((s**2).sum(0))
    assert polar.any() and np.all(qa[polar] == 0.0)


def test_associated_force_is_rankine():
    """Associated flow: the collapse load is exactly Rankine's; within 0.2 % at h = 0.1 d
    (measured 0.9993; 0.9999 at h = 0.05 in validation/fem_rankine.py)."""
    sc = load_scene("retaining-wall")
    m = sc.material
    pb = PlowProblem(h=0.1, grading=4.0, length=3.0, depth=sc.bed.depth / sc.plate.depth, tip_ratio=8.0)
    res = solve_associated(pb, m.mu_s, m.phi0, r0=3.0, tol=1e-4, max_iter=5000)
    exact = 0.5 * m.phi0 * (1 + m.mu_s) / (1 - m.mu_s)
    assert res["converged"], res["history"][-3:]
    assert abs(res["F_x"] / exact - 1.0) < 2e-3
    # it dilates only where it flows (tr D = mu gamma_dot): a band and the fan at the toe
    band = res["div_u"] > 0.1 * res["div_u"].max()
    assert band.mean() < 0.5
