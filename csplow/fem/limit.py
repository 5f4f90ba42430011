"""Limit analysis of the associated Drucker-Prager material: where Rankine's force is exact.

For a cohesionless plane-strain material that yields at tau <= mu p (tau = sqrt(sigma':sigma'/2),
mu = sin phi'), the limit theorems hold for the *associated* flow rule, tr D = mu gamma_dot: the
static and kinematic bounds meet, so Rankine's passive force on a smooth wall,
F/W = 1/2 rho g d^2 (1 + sin phi')/(1 - sin phi'), is the exact collapse load. For the
incompressible (non-associated, psi = 0) material of the plow it is only an upper bound
(Radenkovic), with Davis's reduced friction tan phi* = sin phi' cos psi/(1 - sin phi' sin psi)
giving a lower one; the collapse load between them depends on the solution path (see docs/fem.md).

The solver is ALG2 on the convex problem, with the same spaces, boundary conditions and
consistent-reaction force as the plow (``PlowProblem``):

    find u, q in K, lambda:   (u) int r eps(u):eps(v) = int f.v + int (r q - lambda):eps(v)
                              (q) q = Proj_K(eps(u) + lambda/r)
                              (lambda) lambda += r (eps(u) - q)

with K = {e : tr e >= mu gamma_dot(e')} the cone of admissible plastic strain rates; at
convergence lambda is the stress (tension positive) and lies in the polar cone tau <= mu p.
In the orthonormal coordinates e = a I/sqrt2 + deviator s (``Discretisation.strain``),
a = tr e/sqrt2 and K = {a >= mu |s|}: a second-order cone whose projection is closed form
(``project_cone``). The velocity step is a linear-elastic-like solve with one factorisation.

Example:
    >>> from csplow.fem.problem import PlowProblem
    >>> pb = PlowProblem(h=0.25, length=3.0, depth=1.0)
    >>> res = solve_associated(pb, mu=0.5, phi=0.6, tol=1e-3, max_iter=3000)
    >>> 0.9 < res["F_x"] / (0.5 * 0.6 * 3.0) < 1.1
    True
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .linalg import Factorised

SQ2 = np.sqrt(2.0)


def project_cone(a, s, mu):
    """Euclidean projection of (a, s) onto K = {a >= mu |s|}; a (...), s (2, ...).

    Inside K: unchanged; inside its polar cone {|s| <= -mu a} (the admissible stresses): 0;
    otherwise onto the boundary ray (cos b, sin b s/|s|), tan b = 1/mu.
    """
    rho = np.sqrt((s**2).sum(0))
    cb, sb = mu / np.sqrt(1.0 + mu**2), 1.0 / np.sqrt(1.0 + mu**2)  # cos b, sin b
    inside = a >= mu * rho
    polar = mu * a <= -rho  # the polar cone of K: |s| <= -mu a
    t = a * cb + rho * sb  # length along the boundary ray
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(rho > 0, s / np.where(rho > 0, rho, 1.0), 0.0)
    qa = np.where(inside, a, np.where(polar, 0.0, t * cb))
    qs = np.where(inside, s, np.where(polar, 0.0, t * sb * unit))
    return qa, qs


def solve_associated(pb, mu, phi, r0=1.0, tol=1e-4, max_iter=20000, callback=None, force_tol=None):
    """Collapse state of the associated material on ``pb`` (a PlowProblem); returns a dict with the
    plate force F_x (units rho_s g d^2 per width, like the plow), iterations, convergence, history.

    Converged: ||eps(u) - q|| / ||eps(u)|| < tol and F_x changes by less than ``force_tol``
    (relative; default tol) over the last 50 iterations.
    """
    force_tol = tol if force_tol is None else force_tol
    D = pb.disc
    w = D.w
    r = r0 * mu * phi * np.maximum(-pb.zq, 0.05)  # ~ the local yield stress over the rate v/d
    Wr = sp.diags((0.5 * r * w).ravel())
    A = (D.viscous_matrix(0.5 * r) + D.Divop.T @ Wr @ D.Divop).tocsr()
    free = np.setdiff1d(np.arange(D.nu), pb.dirichlet)
    fact = Factorised(A[free][:, free])
    A_fd = A[free][:, pb.dirichlet]
    f = pb.body_force(np.full(D.nel, phi))
    DivTw = (sp.diags(w.ravel()) @ D.Divop).T.tocsr()

    def load(ta, ts):  # int t:eps(v) = int t_a div v / sqrt2 + t_s . s(v)
        return DivTw @ (ta.ravel() / SQ2) + D.stress_load(ts)

    u = pb.u_dir_full.copy()
    qa, qs = np.zeros_like(r), np.zeros((2,) + r.shape)
    la, ls = np.zeros_like(r), np.zeros((2,) + r.shape)
    hist, F_hist, converged = [], [], False
    t0 = time.perf_counter()
    for it in range(1, max_iter + 1):
        rhs = f + load(r * qa - la, r * qs - ls)
        u[free] = fact.solve(rhs[free] - A_fd @ pb.u_dir)
        ea, es = D.divergence(u) / SQ2, D.strain(u)
        qa, qs = project_cone(ea + la / r, es + ls / r, mu)
        la, ls = la + r * (ea - qa), ls + r * (es - qs)
        if it % 10 == 0:
            num = np.sqrt(np.sum(w * ((ea - qa) ** 2 + ((es - qs) ** 2).sum(0))))
            den = np.sqrt(np.sum(w * (ea**2 + (es**2).sum(0))))
            res = num / max(den, 1e-30)
            R = load(la + r * (ea - qa), ls + r * (es - qs)) - f
            Fx = pb.forces(R)[0]
            F_hist.append(Fx)
            dF = abs(F_hist[-1] - F_hist[-6]) / max(abs(Fx), 1e-30) if len(F_hist) > 5 else np.inf
            hist.append((it, res, dF, Fx))
            if callback is not None:
                callback(it, res, dF, Fx)
            if not np.isfinite(res):
                break
            if res < tol and dF < force_tol:
                converged = True
                break
    fact.free()
    return {"F_x": F_hist[-1] if F_hist else np.nan, "iterations": it, "converged": converged, "history": hist,
            "u": u, "seconds": time.perf_counter() - t0, "div_u": qa * SQ2}  # tr D = mu gamma_dot where it flows
