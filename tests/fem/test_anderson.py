"""Anderson acceleration of ALG2 (csplow.fem.alg2.Anderson).

On a linear fixed point x = M x + b Anderson acceleration with unlimited depth is GMRES applied to
(I - M) x = b (Walker & Ni 2011), so it reaches the fixed point in at most dim + 1 steps; the plain
iteration's error falls only as the spectral radius to the power k. On ALG2 the accelerated solve must
reach the same force as the plain one, within the tolerance both are run to.
"""

import numpy as np

from csplow import load_scene
from csplow.fem.alg2 import Anderson
from csplow.fem.verification import solve_rankine_wall


def linear_map(n, rho, seed=0):
    """x -> M x + b with M symmetric, eigenvalues spread over [-rho, rho], and its fixed point."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    M = Q @ np.diag(np.linspace(-rho, rho, n)) @ Q.T
    b = rng.normal(size=n)
    return M, b, np.linalg.solve(np.eye(n) - M, b)


def test_linear_fixed_point_in_dim_plus_two_steps():
    """n = 12, spectral radius 0.99: depth n reaches the fixed point to 1e-8 (relative) within n + 2 steps;
    the plain iteration is then still at least 0.99^(n+2) = 87 % of its initial error away (a slow eigenvector)."""
    n = 12
    M, b, xs = linear_map(n, 0.99)
    aa, x, y = Anderson(n), np.zeros(n), np.zeros(n)
    for _ in range(n + 2):
        x = aa.step(x, M @ x + b)
        y = M @ y + b
    assert np.linalg.norm(x - xs) < 1e-8 * np.linalg.norm(xs)
    assert np.linalg.norm(y - xs) > 0.1 * np.linalg.norm(xs)
    assert aa.restarts == 0


def test_restart_takes_the_plain_iterate():
    """Where the fixed-point residual grows more than ``restart`` times beyond the smallest seen, the history
    is dropped and the step returns the plain image g unchanged."""
    aa = Anderson(3, restart=10.0)
    x = np.zeros(4)
    for k in range(3):  # a contraction: residuals fall
        x = aa.step(x, 0.5 * x + 1.0)
    g = x + 1e3  # a residual 1e3 x 2: far beyond 10 x the best
    out = aa.step(x, g)
    assert aa.restarts == 1 and np.array_equal(out, g)


def test_accelerated_alg2_reaches_rankine_force_in_fewer_iterations():
    """Retaining wall at h = 0.1 d with the yield pressure held at Rankine's mean stress p = 2 ρ g |z| (the plow's
    held-pressure step: a convex problem, one stress field): plain and accelerated (depth 5) ALG2, tolerance 1e-5,
    reach the same force within 1e-4 (relative; measured 8.5e-6), Rankine's within 0.3 % (measured 0.9982 F_R:
    the mesh's error), and depth 5 in under 0.7 of the plain iterations (measured 680 against 1 210; at 1e-7
    7 750 against 14 390 with the forces 6e-10 apart)."""
    out = {}
    for m in (0, 5):
        info, exact = solve_rankine_wall(1e-5, anderson=m, max_iter=5000)
        assert info["converged"], (m, info["history"][-3:])
        out[m] = info
    assert abs(out[5]["F_x"] - out[0]["F_x"]) < 1e-4 * abs(out[0]["F_x"])
    assert abs(out[0]["F_x"] / exact - 1.0) < 3e-3
    assert out[5]["iterations"] < 0.7 * out[0]["iterations"], (out[5]["iterations"], out[0]["iterations"])


def test_the_plow_converges_below_plain_alg2s_floor():
    """The local law's band at φ0 − φc = +0.027, h = 0.1 d, tolerance 5e-4: plain ALG2's residual cycles at 1.01e-3 in
    the initial state's 25th pressure update and the run stops as stalled (validation/bench_anderson.py, 147 s);
    with depth 5 the initial state and the first step converge (measured: 32 solves, 2 860 iterations, 61 s)."""
    from csplow.fem import run

    sc = load_scene("paper-bulk").with_values({
        "model": "fem", "material.phi0": 0.63, "fem.mesh_h": 0.1, "fem.time_step": 0.025, "fem.tolerance": 5e-4,
        "fem.max_iterations": 20000, "fem.max_steps": 1, "drag.distance": 0.5, "fem.anderson": 5})
    r = run(sc, progress=False)  # a stall raises SimulationError
    assert r.cost["steps"] == 2 and np.all(np.isfinite(r.F_x))
