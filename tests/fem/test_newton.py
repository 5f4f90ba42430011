"""Newton on the regularised viscosity (csplow/fem/newton.py): where it works and how it fails.

Retaining wall (μ = 0.5, φ = 0.6, smooth wall on a rough rigid base), uniform criss-cross meshes
of 2 d × 1 d: h = 0.25 d (144 elements) and 0.125 d (544). The map of the same measurements on
finer meshes is validation/stability_map.py (docs/stability.md).
"""

import numpy as np
import pytest

from csplow import load_scene
from csplow.errors import SimulationError
from csplow.fem.alg2 import ALG2
from csplow.fem.law import Law
from csplow.fem.newton import NewtonFailure, RegularisedNewton
from csplow.fem.problem import PlowProblem

MU, PHI = 0.5, 0.6


def wall(h):
    return PlowProblem(h=h, grading=1.0, length=2.0, depth=1.0, tip_ratio=1.0)


@pytest.fixture(scope="module")
def coarse():
    return wall(0.25)


@pytest.fixture(scope="module")
def fine():
    return wall(0.125)


@pytest.fixture(scope="module")
def moderate(coarse):
    """Newton with line search from δ = 1 to δ = 0.1 (held Rankine yield pressure), tolerance 1e-10."""
    nw = RegularisedNewton(coarse, MU, PHI, tol=1e-10)
    return nw, nw.continuation(1.0, 0.1, factor=10.0)


def test_newton_agrees_with_alg2_at_moderate_delta(coarse, moderate):
    """ALG2 on the same regularised law (delta = 0.1, the same held yield pressure) gives the same wall
    force within 1e-6 (measured 1.4e-8 at ALG2 tolerance 1e-7) and the same strain-rate field within
    1e-4 in L2 (measured 8.5e-6): two independent solvers of one convex problem."""
    nw, out = moderate
    assert out["reached_target"] and out["delta"] == pytest.approx(0.1)
    law = Law.from_scene(load_scene("retaining-wall"))
    assert law.mu_s == MU and law.K == 0.0
    s = ALG2(coarse, law, r0=1.0, tol=1e-7, max_iter=5000, phi_ref=PHI, delta=0.1)
    s.lag_pressure = True                       # the yield pressure held during the solve
    st = s.initial_state()
    st["py"] = nw.p_y.copy()
    st, info = s.solve(np.full(coarse.disc.nel, PHI), st)
    assert info["converged"]
    assert abs(info["F_x"] - out["F_x"]) < 1e-6 * out["F_x"]
    D = coarse.disc
    diff = np.sqrt(np.sum(D.w * (D.strain(st["u"] - out["u"]) ** 2).sum(0)))
    assert diff < 1e-4
    assert abs(out["F_z"]) < 1e-10               # smooth wall: no shear traction


def test_newton_converges_quadratically_near_the_solution(moderate):
    """The last steps of the delta = 0.1 solve are full steps with r_{k+1} <= C r_k^2, C < 50
    (measured 2-9), and r falls from above 1e-3 to below 1e-10 in three steps."""
    _, out = moderate
    lev = out["levels"][-1]
    r = np.asarray(lev.history)
    assert r[-1] < 1e-10
    k = int(np.flatnonzero(r > 1e-3)[-1])         # the last residual above 1e-3
    assert len(r) - 1 - k <= 3
    tail = r[k:]
    ratios = tail[1:] / tail[:-1] ** 2
    assert np.all(ratios[tail[1:] > 1e-12] < 50.0), tail
    assert all(a == 1.0 for a in lev.steps[-3:])


def test_delta_to_zero_stalls_on_the_finer_mesh_and_names_delta(coarse, fine):
    """The probe's formulation (yield pressure = the P1DG pressure itself, with the dη/dp term): on
    144 elements the continuation reaches delta = 1e-5; on 544 it stalls at delta = 0.01 and, after
    smaller continuation steps also fail, raises a SimulationError (exit 2 from the CLI) naming the
    delta that failed, the smallest delta reached and the residual history."""
    nw = RegularisedNewton(coarse, MU, PHI, pressure="coupled")
    out = nw.continuation(1.0, 1e-5, factor=10.0)
    assert out["reached_target"]
    nw = RegularisedNewton(fine, MU, PHI, pressure="coupled")
    with pytest.raises(NewtonFailure, match=r"stalled at delta = \S+ v/d \(smallest delta reached") as e:
        nw.continuation(1.0, 1e-5, factor=10.0)
    err = e.value
    assert isinstance(err, SimulationError)
    assert err.delta_reached is not None and err.delta_reached >= 1e3 * 1e-5
    assert "not resolvable on this mesh (544 elements)" in str(err)
    assert "residual history [" in str(err)
    assert min(err.history) > 1e-4               # a stall, not a near miss of the tolerance


def test_steps_too_large_for_the_nonlinearity_fail_and_are_reported(coarse):
    """Full Newton steps (no line search) from delta = 1 to 0.1 diverge (residual 1.2 -> 1e9 in five
    steps); with the line search, one step to 1e-4 does not converge in 40 iterations and, with
    smaller steps forbidden, is reported as a too-large continuation step; allowing them, the same
    request succeeds."""
    nw = RegularisedNewton(coarse, MU, PHI, line_search=False)
    with pytest.raises(NewtonFailure, match="no line search") as e:
        nw.continuation(1.0, 1e-4, factor=10.0, min_factor=10.0)
    assert e.value.delta_failed == pytest.approx(0.1) and e.value.delta_reached == pytest.approx(1.0)
    assert "divergence" in str(e.value)
    nw = RegularisedNewton(coarse, MU, PHI)
    with pytest.raises(NewtonFailure, match="continuation step .* too large"):
        nw.continuation(1.0, 1e-4, factor=1e4, min_factor=1e4)
    out = nw.continuation(1.0, 1e-4, factor=1e4, min_factor=1.5)
    assert out["reached_target"] and out["delta"] == pytest.approx(1e-4)


def test_explicit_dilatancy_rate_overshoots_where_the_linearly_implicit_rule_does_not():
    """The time march's dilatancy (ALG2.solve's ``dt``): a material point at the tip (gamma_dot = 8/h,
    h = 0.1 d) with the plow's step dt = 0.08 d/v has K phi gamma_dot dt = 17. The explicit rate
    div u = tan psi gamma_dot takes phi across phi_eq and out of [0, 1] within three steps (growth factor
    |1 - 17| per step); the linearly implicit rate div u = tan psi gamma_dot / (1 + K phi gamma_dot dt)
    contracts phi - phi_eq by about 1/(1 + 17) per step and never crosses phi_eq. Below
    K phi gamma_dot dt = 1 both agree to first order in dt."""
    law = Law.from_scene(load_scene("paper-bulk"))
    gd, dt, I = 8 / 0.1, 0.08, 1e-3
    phi_eq = law.phi_c - law.a * I

    def march(phi, implicit, n, dt=dt):
        out = [phi]
        for _ in range(n):
            g = law.tan_psi(phi, I) * gd
            if implicit:
                g = g / (1.0 + law.K * phi * gd * dt)
            phi = phi * (1.0 - dt * g)      # d phi/dt = -phi div u at a material point
            out.append(phi)
        return np.array(out)

    phi0 = 0.619
    assert law.K * phi0 * gd * dt > 10
    exp = march(phi0, False, 3)
    assert np.any((exp < 0) | (exp > 1)) or not np.all(np.isfinite(exp))
    imp = march(phi0, True, 20)
    assert np.all(imp - phi_eq >= 0) and np.all(np.diff(imp) <= 0)
    assert abs(imp[-1] - phi_eq) < 1e-6
    # consistency: one small step of either rule gives the same phi to O(dt^2)
    small = 1e-4
    e1, i1 = march(phi0, False, 1, small)[-1], march(phi0, True, 1, small)[-1]
    assert abs(e1 - i1) < 10 * (law.K * phi0 * gd * small) ** 2 * abs(phi0 - phi_eq)
