"""Augmented-Lagrangian (ALG2) solver for the pressure-dependent viscoplastic step.

The quasi-static step minimises, for the current packing phi, the dissipation
    j(q) = int W(gamma_dot(q)),  dW/dgamma_dot = tau(gamma_dot) = mu_eff(phi, I) p,
under q = D'(u), div u = g (dilatancy), with the yield stress taken from the current pressure
(fixed point in p, as in Ionescu, Mangeney, Bouchut & Roche 2015). With a multiplier lambda
(the deviatoric stress) and augmentation r, one iteration is
  1. (u, p):  int r D'(u):D'(v) - int p div v = int f.v + int (r q - lambda):D'(v),  div u = g
     -- a Stokes problem whose matrix never changes: one PARDISO factorisation serves all
     iterations and all time steps;
  2. q pointwise:  Lambda = lambda + r D'(u);  |q| solves  r|q| + sqrt2 tau(sqrt2 |q|) = |Lambda|
     when |Lambda| > sqrt2 tau(0) (yielded), else q = 0 (rigid);  q parallel to Lambda;
  3. lambda += r (D'(u) - q).
With delta = 0 (fem.regularisation = 0) rigid zones are exactly rigid and the yield surface exact
(tau = mu_eff p); the scene's default delta = 1e-3 v/d regularises tau's rate-independent part
(shear_stress; docs/fem.md compares the two).
The tension cut-off is p+ = max(p, p_floor) in tau. The wall friction is a boundary multiplier of
the same kind (slip s_b, traction lambda_b, |lambda_b| <= mu_w sigma_n).
Converged: ||D'(u) - q|| / ||D'(u)|| < tol and the plate force drifts by less than tol (relative)
per 50 iterations, measured over the last 10 (5 x the change in 10 iterations), tested every
``check_every`` iterations (fem.check_every): every 10, a warm-started step takes 20 iterations at least;
every iteration, it stops at the first one where the criterion holds, from the 11th. The force is the
reaction on the plate's rows alone, so testing costs a few residual norms.
The yield pressure is the vertex average of the element-mean pressure ('smooth'), relaxed by
``relax`` per iteration: with the raw P1DG pressure the fixed point in p has a period-2 cycle
(band elements flip rigid at p > 0 <-> fluid at p < 0), with element means it stalls at 1e-3.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
from numba import njit

from .linalg import SaddleSolver

SQ2 = np.sqrt(2.0)
I_CAP = 0.5  # largest inertial number used in phi_eq(I) (reached only in the p -> 0 surface layer)
# The largest relative residual of step 1's solve that ALG2 takes without PARDISO's refinement steps
# (each one more back-substitution). PARDISO leaves 0.5-4e-6 on most of the plow's meshes, and at 1.3e-6 the
# force of a 1 d plow run moved by 2.8e-5 (relative) against the 1e-3 tolerance, with the same
# iterations and 0.72x the CPU (validation/bench_alg2_refinement.py); the check still sends the
# factorisations that need it (residuals 3-190 at h = 0.07 d) to refinement or SuperLU.
SOLVE_CHECK = 1e-5
# Iterations without a 1 % (STALL_DROP) fall of the best residual after which the plow's ALG2 stops as stalled
# (StallWatch); above the default fem.max_iterations (2000), so it acts only where more iterations are allowed.
STALL_WINDOW, STALL_DROP = 2000, 0.01
# The convergence test: every CHECK_EVERY iterations (fem.check_every, one of CHECK_CADENCES: the drift is
# measured over DRIFT_SPAN iterations, so the cadence divides it), the plate force's drift is DRIFT_SCALE times
# its change over the last DRIFT_SPAN iterations (its drift per 50). With a check every 10 iterations a
# warm-started step takes 20 at least; checked every iteration it stops from the 11th.
CHECK_EVERY, CHECK_CADENCES, DRIFT_SPAN, DRIFT_SCALE = 10, (1, 2, 5, 10), 10, 5.0
# The wall friction's normal stress sigma_n (ALG2.wall_normal_stress): 'element', from the adjacent element's means;
# 'reaction', the consistent normal traction of the plate's dofs
WALL_NORMALS = ("element", "reaction")


class SmoothPressure:
    """The sparse map from the P1DG pressure dofs to the 'smooth' yield pressure at the quadrature points
    (nel nq x np_): element means of the pressure, averaged onto the vertices (each vertex the plain mean of
    its elements'), interpolated linearly inside each element. Kept as its three sparse factors (3 entries per
    row each), applied in turn: their product has some 50 entries per row and costs as much as the three steps
    through scikit-fem's interpolation did.

    >>> from csplow.fem.mesh import rectangle_mesh
    >>> from csplow.fem.discrete import Discretisation
    >>> m = rectangle_mesh(4, 3); D = Discretisation(m)
    >>> Y = SmoothPressure(D, m)
    >>> bool(np.allclose(Y @ np.full(D.np_, 2.0), 2.0))   # a uniform pressure stays uniform
    True
    """

    def __init__(self, D, mesh):
        self.factors = _smooth_pressure_factors(D, mesh)

    def __matmul__(self, p):
        mean, to_vertex, interp = self.factors
        return interp @ (to_vertex @ (mean @ p))


def _smooth_pressure_factors(D, mesh):
    from skfem import Basis, ElementTriP1

    nel, nq, nv = D.nel, D.nq, mesh.p.shape[1]
    # element means: (1/|K|) sum_q w_q p(x_q)
    rq = np.repeat(np.arange(nel), nq)
    mean = sp.csr_matrix(((D.w / D.area[:, None]).ravel(), (rq, np.arange(nel * nq))), shape=(nel, nel * nq)) @ D.Pop
    t = mesh.t
    cnt = np.bincount(t.ravel(), minlength=nv)
    to_vertex = sp.csr_matrix((1.0 / cnt[t.ravel()], (t.ravel(), np.tile(np.arange(nel), 3))), shape=(nv, nel))
    # the P1 basis at the quadrature points: barycentric coordinates (nel nq x nv)
    p1 = Basis(mesh, ElementTriP1(), quadrature=D.ub.quadrature)
    lam = np.stack([np.asarray(p1.basis[k][0]) for k in range(3)], axis=-1)  # (nel, nq, 3)
    cols = np.repeat(p1.element_dofs.T[:, None, :], nq, axis=1)
    interp = sp.csr_matrix((lam.ravel(), (np.repeat(np.arange(nel * nq), 3), cols.ravel())), shape=(nel * nq, nv))
    return mean.tocsr(), to_vertex, interp


def _wall_traction_ops(pb):
    """The plate's P2 trace of u_x at its friction quadrature points (nf nq x nu), its x-dofs off the toe with
    their lumped boundary masses int phi_i ds, the toe's x-dofs and the dof whose traction each takes
    (the nearest plate x-dof)."""
    ux_op = pb.plate_trace(0)
    mass = np.asarray(pb.plate_w.ravel() @ ux_op).ravel()
    rows = pb.react_x
    z = pb.disc.ub.doflocs[1]
    toe_from = np.array([rows[np.argmin(np.abs(z[rows] - z[k]))] for k in pb.toe_x], dtype=int)
    return ux_op, rows, mass[rows], pb.toe_x, toe_from


def _reaction_rows(D, rows):
    """The operators of the reaction R = int sigma':D'(v) - int p div v - int f.v on the velocity rows ``rows``:
    (the quadrature points they read, D' there from u, the weighted stress transposes on those rows and
    points, the divergence block's transpose on those rows)."""
    SopTw_r = [S[rows] for S in D.SopTw]
    cols = np.unique(np.concatenate([S.indices for S in SopTw_r]))
    return (cols, [S[cols] for S in D.Sop], [S[:, cols].tocsr() for S in SopTw_r], D.B.T.tocsr()[rows])


class StallWatch:
    """Says when an iteration has stopped converging: no residual within the last ``window`` iterations
    has fallen ``drop`` (relative) below the best one reached before them. ALG2's augmented Lagrangian
    converges linearly, and on a softening band it can settle into a cycle whose residual floor lies
    above a tight tolerance (h = 0.07 d at φ0 − φc = +0.027: 6.7-7.0e-4 over 20 000 iterations, the
    same with every linear solve refined; docs/localisation.md "And how much is the solver's
    tolerance"); a stall then costs the rest of ``max_iterations`` and the floor is its cause.

    >>> w = StallWatch(window=100)
    >>> [w.update(it, 1e-2 * 0.99 ** it) for it in range(10, 500, 10)][-1], w.floor   # still falling
    (False, None)
    >>> w = StallWatch(window=100)
    >>> stalls = [w.update(it, 7e-4 * (1.0 + 0.02 * ((it // 10) % 3))) for it in range(10, 500, 10)]
    >>> stalls.index(True) * 10 + 10, w.floor           # the best stays 7e-4 from it = 30 on
    (130, 0.0007)
    """

    def __init__(self, window: int = STALL_WINDOW, drop: float = STALL_DROP):
        self.window, self.drop = window, drop
        self.best, self.it_best, self.floor = np.inf, 0, None

    def update(self, it: int, res: float) -> bool:
        """Record the residual at iteration ``it``; True once the iteration has stalled (``floor`` is then
        the best residual it reached)."""
        if res < (1.0 - self.drop) * self.best:
            self.best, self.it_best = res, it
        elif it - self.it_best >= self.window:
            self.floor = float(self.best)
            return True
        return False


@njit(cache=True)
def _tau_point(gd, p, mu_qs, dmu, cI, I0, Ka, delta):
    """tau(gamma_dot) and dtau/dgamma_dot at one point (the formula of :func:`shear_stress`, p >= 0)."""
    sp_ = math.sqrt(p)
    if delta > 0.0:
        rt = math.sqrt(gd * gd + delta * delta)
        tau = mu_qs * p * gd / rt
        dtau = mu_qs * p * delta * delta / (rt * rt * rt)
    else:
        tau, dtau = mu_qs * p, 0.0
    # p I/(I + I0) = p cI gd / (cI gd + I0 sqrt p), 0 where both vanish
    den = cI * gd + I0 * sp_
    if den > 0.0:
        tau += dmu * p * cI * gd / den
        dtau += dmu * p * cI * I0 * sp_ / (den * den)
    return tau + Ka * cI * gd * sp_, dtau + Ka * cI * sp_


@njit(cache=True)
def _shear_stress_points(gd, p, mu_qs, dmu, cI, I0, Ka, delta):
    tau, dtau = np.empty(gd.size), np.empty(gd.size)
    for i in range(gd.size):
        tau[i], dtau[i] = _tau_point(gd[i], p[i], mu_qs[i], dmu, cI, I0, Ka, delta)
    return tau, dtau


@njit(cache=True)
def _project_newton(Lam, r, p, mu_qs, dmu, cI, I0, Ka, delta, s0, warm, tol):
    """The projection's safeguarded Newton, point by point, each point until its residual
    |r s + sqrt2 tau(sqrt2 s) - |Lambda|| is at most ``tol`` |Lambda| (or s is at round-off; 60 iterations
    at most)."""
    sq2 = math.sqrt(2.0)
    out = np.zeros(Lam.size)
    for i in range(Lam.size):
        tau0, _ = _tau_point(0.0, p[i], mu_qs[i], dmu, cI, I0, Ka, delta)
        excess = Lam[i] - sq2 * tau0
        if excess <= 0.0:
            continue
        lo, hi = 0.0, Lam[i] / r[i]
        s = min(max(s0[i], 0.0), hi) if warm else excess / r[i]
        for _ in range(60):
            tau, dtau = _tau_point(sq2 * s, p[i], mu_qs[i], dmu, cI, I0, Ka, delta)
            F = r[i] * s + sq2 * tau - Lam[i]
            if abs(F) <= tol * Lam[i]:
                break
            if F < 0.0:
                lo = s
            else:
                hi = s
            s_new = s - F / (r[i] + 2.0 * dtau)
            if s_new <= lo or s_new >= hi:
                s_new = 0.5 * (lo + hi)
            if abs(s_new - s) <= 1e-15 * s:  # at round-off: no better s exists in floating point
                s = s_new
                break
            s = s_new
        out[i] = s
    return out


def _law_points(law, p, phi, *arrays):
    """The flat float arrays of the pointwise kernels: p, mu_qs(phi) = max(mu_s + K (phi - phi_c), 0) and
    ``arrays``, broadcast together, with the shape to restore."""
    bc = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(phi, dtype=float),
                             *(np.asarray(x, dtype=float) for x in arrays))
    flat = [np.ascontiguousarray(x).ravel() for x in bc]
    mu_qs = np.maximum(law.mu_s + law.K * (flat[1] - law.phi_c), 0.0)
    return bc[0].shape, flat[0], mu_qs, flat[2:]


def shear_stress(gd, p, phi, law, delta=0.0):
    """tau(gamma_dot) = mu_eff(phi, I) p with I = c_I gamma_dot / sqrt(p), finite at p = 0.

    Returns (tau, dtau/dgamma_dot). mu_eff = mu_s + K (phi - phi_c) + dmu I/(I + I0) + K a I.
    With ``delta`` > 0 the rate-independent part is regularised as in the viscosity
    eta = mu p / sqrt(gamma_dot^2 + delta^2): tau_qs = mu_qs p gamma_dot / sqrt(gamma_dot^2 + delta^2)
    (the scene's default, fem.regularisation = 1e-3 v/d; docs/fem.md compares it with delta = 0).

    >>> from csplow.fem.law import Law
    >>> law = Law(0.38, 0.64, 0.28, 0.6, 4.38, 0.2, c_I=0.01)
    >>> tau, dtau = shear_stress(np.array([0.0, 28.0]), 1.0, 0.6, law)   # I = 0, then I = I0: mu_s + dmu/2 + K a I0
    >>> [round(float(t), 6) for t in tau]
    [0.38, 0.75528]
    """
    shape, p_, mu_qs, (gd_,) = _law_points(law, p, phi, gd)
    tau, dtau = _shear_stress_points(gd_, p_, mu_qs, law.mu_2 - law.mu_s, law.c_I, law.I0, law.K * law.a,
                                     float(delta))
    return tau.reshape(shape), dtau.reshape(shape)


def project(Lam_norm, r, p, phi, law, delta=0.0, s0=None, newton=False):
    """|q| from r|q| + sqrt2 tau(sqrt2 |q|) = |Lambda| (0 where |Lambda| <= sqrt2 tau(0)).

    The left side is increasing in |q|. With the regularised law (``delta`` > 0, the scene's default) a
    safeguarded Newton inside the bracket [0, |Lambda|/r], warm-started from ``s0``, solves it point by
    point (compiled, :func:`_project_newton`), each point until its residual is at most 1e-12 |Lambda|
    (as vectorised numpy, every point iterated until the slowest had converged, 7 iterations on average,
    this cost 37 % of a coarse plow step). With ``delta`` = 0 it is solved in closed form: with s = |q| and
    tau = mu_qs p + dmu p c_I gd / (c_I gd + I0 sqrt p) + K a c_I gd sqrt p (gd = sqrt2 s,
    :func:`shear_stress`), multiplying by the positive denominator leaves the quadratic

        A s^2 + B s + C = 0,  A = a1 e,  B = a1 f + c0 e + 2 dmu c_I p,  C = c0 f,
        a1 = r + 2 K a c_I sqrt p,  c0 = sqrt2 mu_qs p - |Lambda|,  e = sqrt2 c_I,  f = I0 sqrt p,

    whose roots have the product C/A <= 0 where the point yields (c0 < 0): the non-negative one is the
    projection, taken in the form without cancellation, exact to round-off (``newton=True`` takes the
    Newton instead, to check it).

    >>> from csplow.fem.law import Law
    >>> law = Law(0.38, 0.64, 0.28, 0.6, 4.38, 0.2, c_I=0.01)   # mu_s, mu_2, I0, phi_c, K, a
    >>> Lam, r, p, phi = np.array([0.5, 2.0, 9.0, 1.0]), 1.0, np.array([1.0, 1.0, 4.0, 0.0]), np.full(4, 0.62)
    >>> s = project(Lam, r, p, phi, law)
    >>> float(s[0]), float(s[3])         # below the yield stress: rigid; at p = 0: no strength, s = |Lambda|/r
    (0.0, 1.0)
    >>> tau, _ = shear_stress(SQ2 * s, p, phi, law)
    >>> bool(np.allclose(r * s[1:] + SQ2 * tau[1:], Lam[1:], rtol=1e-13, atol=0))
    True
    >>> bool(np.allclose(s, project(Lam, r, p, phi, law, newton=True), rtol=1e-9, atol=1e-12))
    True
    """
    dmu, Ka = law.mu_2 - law.mu_s, law.K * law.a
    if delta > 0.0 or newton:
        shape, p_, mu_qs, (Lam_, r_, s0_) = _law_points(law, p, phi, Lam_norm, r, 0.0 if s0 is None else s0)
        out = _project_newton(Lam_, r_, p_, mu_qs, dmu, law.c_I, law.I0, Ka, float(delta), s0_, s0 is not None,
                              1e-12)
        return out.reshape(shape)
    tau0, _ = shear_stress(np.zeros_like(Lam_norm), p, phi, law)
    excess = Lam_norm - SQ2 * tau0
    yielded = excess > 0
    if (dmu == 0.0 and Ka == 0.0) or law.c_I == 0.0:  # rate-independent: tau = mu_qs p
        return np.where(yielded, excess / r, 0.0)
    sp_ = np.sqrt(p)
    a1 = r + 2.0 * Ka * law.c_I * sp_
    c0 = -excess
    e, f = SQ2 * law.c_I, law.I0 * sp_
    A, B, C = a1 * e, a1 * f + c0 * e + 2.0 * dmu * law.c_I * p, c0 * f
    D = np.sqrt(np.maximum(B * B - 4.0 * A * C, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.where(B <= 0.0, (D - B) / (2.0 * A), -2.0 * C / np.where(B > 0.0, B + D, 1.0))
    return np.where(yielded, root, 0.0)


DILATANCY_STEPS = ("implicit", "exponential")


def step_factor(x, step="implicit"):
    """The factor on the law's rate K (phi - phi_eq) gamma_dot that one march step of x = K phi gamma_dot dt
    applies: ``"implicit"`` 1 / (1 + x) (linearly implicit Euler: local error x^2/2 of phi - phi_eq, first
    order) or ``"exponential"`` (1 - e^-x) / x, the exact relaxation of phi - phi_eq over the step at the
    step's phi and gamma_dot (its local error is (phi - phi_eq)/phi times the implicit one). Both are 1 at
    x = 0 and bring phi to phi_eq at most, never past it (x -> infinity: 1/x).

    >>> [round(float(step_factor(x, s)), 6) for s in DILATANCY_STEPS for x in (0.0, 0.3)]
    [1.0, 0.769231, 1.0, 0.863939]
    """
    x = np.asarray(x, dtype=float)
    if step == "implicit":
        return 1.0 / (1.0 + x)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(x > 1e-8, -np.expm1(-x) / np.where(x > 1e-8, x, 1.0), 1.0 - 0.5 * x)


def dilatancy_rate(law, phi_q, gd, py, dt=0.0, fluidity=None, g_q=None, creep_dilates=True, step="implicit"):
    """div u = tan psi(phi, I) gamma_dot_v, implicit in phi when ``dt`` > 0 (see ALG2.solve; ``step``: how,
    step_factor).

    gamma_dot_v is the shear rate that dilates: the flow's gamma_dot, or with ``creep_dilates=False`` under
    the nonlocal law (``fluidity`` and its quadrature-point ``g_q``) the local law's rate at the current
    stress ratio mu = gamma_dot / (g + g_min), min(gamma_dot, mu g_loc(mu, p, phi)): zero where mu is
    below the yield threshold mu_qs(phi), gamma_dot where the fluidity is the local one.
    """
    # I diverges where p -> 0 (free surface); the dilatancy uses I capped at I_CAP
    I = np.minimum(law.inertial(gd, np.maximum(py, 1e-12)), I_CAP)
    gd_v = gd
    if not creep_dilates and fluidity is not None and g_q is not None:
        mu = gd / (g_q + fluidity.g_min)
        gd_v = np.minimum(gd, mu * fluidity.local(mu, np.maximum(py, 0.0), phi_q))
    g = law.tan_psi(phi_q, I) * gd_v
    if dt > 0:
        x = law.K * phi_q * gd * dt
        # (the implicit rule divides, as it always has: its results stay bit for bit those of earlier runs)
        g = g / (1.0 + x) if step == "implicit" else g * step_factor(x, step)
    return g


class Anderson:
    """Anderson acceleration (type II, depth ``m``) of a fixed-point map x -> G(x) (Walker & Ni 2011).

    Given the plain iterate g = G(x) and its residual f = g - x, the next iterate is
        x+ = g - dG γ,   γ = argmin ||f - dF γ||,
    with dG, dF the differences of the last m iterates and residuals. On a linear map it is GMRES in
    disguise (with m >= dim it reaches the fixed point after at most dim + 2 calls, the first one plain); on ALG2, whose
    augmented-Lagrangian iteration converges linearly and on a softening band can cycle at a residual floor
    above the tolerance, it recombines the cycle's iterates into one that leaves it (docs/fem.md "Anderson
    acceleration"). The least-squares problem is solved by its m x m normal equations, kept up to date one
    column at a time (O(n m) per step, not the O(n m²) of a QR), with a relative ridge ``ridge`` that keeps
    them solvable when the differences become parallel; the differences live in two (m, n) arrays used as
    ring buffers, so that each step is three matrix-vector products. Safeguard: where ||f|| grows beyond
    ``restart`` times the smallest seen, the history is dropped and the plain iterate taken.

    >>> M = np.diag([0.99, 0.98, 0.95, 0.9, 0.5]); b = np.ones(5)     # x = M x + b, fixed point b/(1 - diag M)
    >>> aa, x = Anderson(5), np.zeros(5)
    >>> for k in range(8):
    ...     x = aa.step(x, M @ x + b)
    >>> bool(np.allclose(x, b / (1 - np.diag(M)), rtol=1e-8))          # plain iteration: 0.99^8 of the way off
    True
    """

    def __init__(self, m, ridge=1e-12, restart=10.0):
        self.m, self.ridge, self.restart = int(m), float(ridge), float(restart)
        self.restarts = 0
        self.DG = self.DF = None  # (m, n): the differences, in ring-buffer slots
        self._reset()
        self.best = np.inf

    def _reset(self):
        self.k = self.head = 0  # filled slots; the slot the next difference overwrites (the oldest)
        self.gram = np.zeros((self.m, self.m))  # DF DF^T, in slot order
        self.g_prev = self.f_prev = None

    def step(self, x, g):
        """The accelerated iterate (a new array) from the current one ``x`` and its plain image ``g`` = G(x)."""
        f = g - x
        nf = float(np.linalg.norm(f))
        if nf > self.restart * self.best:  # diverging: restart from the plain iterate
            self._reset()
            self.restarts += 1
            self.best = nf
        if self.g_prev is not None:
            if self.DF is None:
                self.DG, self.DF = np.empty((self.m, f.size)), np.empty((self.m, f.size))
            j = self.head
            np.subtract(f, self.f_prev, out=self.DF[j])
            np.subtract(g, self.g_prev, out=self.DG[j])
            self.k, self.head = min(self.k + 1, self.m), (j + 1) % self.m
            col = self.DF[:self.k] @ self.DF[j]
            self.gram[j, :self.k] = col
            self.gram[:self.k, j] = col
        self.g_prev, self.f_prev = g, f
        self.best = min(self.best, nf)
        k = self.k
        if k == 0:
            return g.copy()
        gram = self.gram[:k, :k]
        A = gram + self.ridge * max(float(np.trace(gram)), 1e-300) * np.eye(k)
        gam = np.linalg.solve(A, self.DF[:k] @ f)
        return g - gam @ self.DG[:k]


class HeldPressure:
    """The outer fixed point of the held yield pressure p_y and wall normal stress σ_n: what the initial state's
    settling iterates before the march (csplow.fem.plow). With the pressure held (``ALG2.lag_pressure``) a solve is
    a map x -> T(x) of the held x = (p_y, σ_n) to the ones of its solution, and each solve hands on the relaxed
    G(x) = (1 − ω) x + ω T(x). Plain (``m`` = 0) the settling takes G's iterates; on the rough plate's finer
    meshes they swing, undamped, with a period of some 50 updates (docs/localisation.md, "The first solve
    settled"): an eigenvalue of G's linearisation on the unit circle. From the swing's period and constant
    amplitude T's eigenvalue is about 0.98 + 0.25i, for which the best ω (0.26) still leaves a modulus of
    0.998. With ``m`` > 0 the updates are Anderson-accelerated (:class:`Anderson` on G, L2-weighted by the
    quadrature and plate weights ``w``, ``w_b``): on a linear map a Krylov method, which removes a rotating mode
    in a few updates as well as a slow real one. On the plow it narrows the swing (5x on h = 0.1 d, 1.3x on
    h = 0.05 d) but does not end it: T is not smooth where the held pressure decides whether an element at the
    flowing zone's edge yields, and the residual stops at 0.1-1.4 % (docs/localisation.md, "Accelerating the
    settling").

    ``update`` records the relative residual ‖T(x) − x‖ / ‖T(x)‖ of each update. With acceleration the force's
    changes no longer shrink geometrically (``settling_remainder`` does not apply): ``remainder`` is the larger
    of the force's last two changes.

    A held pressure whose target is a rotation about its fixed point (x* = 2, 2), slightly unstable: the plain
    updates circle it, the accelerated ones reach it.

    >>> c, s_ = np.cos(0.126), np.sin(0.126)
    >>> T = lambda x: 2.0 + 1.02 * np.array([[c, -s_], [s_, c]]) @ (x - 2.0)
    >>> for m in (0, 3):
    ...     held, x = HeldPressure(m, 0.5, 0.0, np.ones((1, 1)), np.ones(1)), np.array([1.5, 2.5])
    ...     for k in range(30):
    ...         st = {"py": x[:1].reshape(1, 1).copy(), "pn": x[1:].copy()}
    ...         x0 = held.take(st)
    ...         st["py"], st["pn"] = 0.5 * st["py"] + 0.5 * T(x)[:1].reshape(1, 1), 0.5 * st["pn"] + 0.5 * T(x)[1:]
    ...         r = held.update(x0, st); x = np.concatenate([st["py"].ravel(), st["pn"]])
    ...     print(m, f"{r:.2f}" if r > 1e-10 else "< 1e-10")
    0 0.06
    3 < 1e-10
    """

    def __init__(self, m, relax, p_floor, w, w_b):
        self.relax, self.p_floor = float(relax), float(p_floor)
        self.accelerated = int(m) > 0
        self.aa = Anderson(int(m)) if self.accelerated else None
        self.sw, self.swb = np.sqrt(w), np.sqrt(w_b)

    def take(self, state):
        """The held (p_y, σ_n) of ``state``, weighted into one vector (before the solve)."""
        pn = state.get("pn")
        pn = np.zeros(self.swb.shape) if pn is None else pn
        return np.concatenate([(state["py"] * self.sw).ravel(), (pn * self.swb).ravel()])

    def update(self, x, state):
        """After the solve from ``x``: its relaxed update G(x), in ``state``, accelerated in place where m > 0;
        returns the relative residual ‖T(x) − x‖ / ‖T(x)‖, T(x) = x + (G(x) − x)/ω."""
        g = self.take(state)
        t = x + (g - x) / self.relax
        res = float(np.linalg.norm(t - x) / max(np.linalg.norm(t), 1e-300))
        if self.accelerated:
            x_new = self.aa.step(x, g)
            n = state["py"].size
            state["py"] = np.maximum(x_new[:n].reshape(state["py"].shape) / self.sw, self.p_floor)
            state["pn"] = np.maximum(x_new[n:].reshape(state["pn"].shape) / self.swb, 0.0)
        return res

    @staticmethod
    def remainder(F):
        """The accelerated settling's estimate of the force still to come: the larger of its last two changes."""
        return max(abs(F[-1] - F[-2]), abs(F[-2] - F[-3])) if len(F) >= 3 else np.inf


class ALG2:
    """ALG2 for one PlowProblem; ``solve(phi_el, state)`` runs the iterations of one quasi-static step."""

    def __init__(self, problem, law, r0=1.0, r_floor_depth=0.05, p_floor=0.0, tol=1e-4, max_iter=3000,
                 phi_ref=None, relax=0.1, pmode="smooth", delta=0.0, anderson=0, rb_factor=1.0, fluidity=None,
                 fluidity_every=10, creep_dilates=True, factorised=None, stall_window=None,
                 dilatancy_step="implicit", check_every=CHECK_EVERY, wall_normal="element"):
        self.pb, self.law = problem, law
        # None: no stall test (the verification problems run to max_iter as before); the plow gives STALL_WINDOW
        self.stall_window = None if stall_window is None else int(stall_window)
        D = problem.disc
        phi_ref = phi_ref if phi_ref is not None else law.phi_c
        scale = max(law.mu_s, 0.1) * phi_ref
        self.r = r0 * scale * np.maximum(-problem.zq, r_floor_depth)  # (nel, nq)
        self.rb = rb_factor * r0 * scale * np.maximum(-problem.plate_zq, r_floor_depth) / problem.h
        t0 = time.perf_counter()
        A = D.viscous_matrix(0.5 * self.r)
        if problem.wall_friction > 0:
            A = A + problem.plate_uzT_w @ (sp.diags(self.rb.ravel()) @ problem.plate_uz_op)
        self.A = A.tocsr()
        # factorised: the previous mesh's factorisation, re-used for this one (the moving top)
        self.solver = SaddleSolver(self.A, D.B, problem.dirichlet, refinement=0, factorised=factorised,
                                   check=SOLVE_CHECK)
        self.setup_seconds = time.perf_counter() - t0
        self.p_floor, self.tol, self.max_iter, self.relax = p_floor, tol, max_iter, relax
        self.pmode, self.delta, self.anderson = pmode, float(delta), int(anderson)
        # nonlocal flow rule (csplow.fem.fluidity): the projection uses the viscosity p/(g + g_min) of
        # the fluidity g, updated from the current shear rate every ``fluidity_every`` iterations
        self.fluidity, self.fluidity_every = fluidity, int(fluidity_every)
        self.creep_dilates = bool(creep_dilates)
        if dilatancy_step not in DILATANCY_STEPS:
            raise ValueError(f"dilatancy_step {dilatancy_step!r}: allowed {DILATANCY_STEPS}")
        self.dilatancy_step = dilatancy_step
        if int(check_every) not in CHECK_CADENCES:
            raise ValueError(f"check_every {check_every!r}: allowed {CHECK_CADENCES}")
        self.check_every = int(check_every)
        self._force_ops = None  # the reaction's rows at the plate (built on the first force)
        if wall_normal not in WALL_NORMALS:
            raise ValueError(f"wall_normal {wall_normal!r}: allowed {WALL_NORMALS}")
        self.wall_normal = wall_normal
        self.freeze_wall = False  # True: the wall's normal stress is held (lagged from the last step)
        # lag_pressure: the yield pressure (and wall normal stress) are those of the previous step,
        # so each step is a convex problem (converges); they are relaxed towards the new pressure
        # after the step. Used by the time-dependent plow; quasi-static checks relax inside.
        self.lag_pressure = False
        self.inertia = None  # set_inertia: (coefficient, dt, M_ref)

    def set_inertia(self, coefficient, dt, phi_ref):
        """Add the material's inertia, ``coefficient`` φ Du/Dt with Du/Dt = (u − uⁿ)/dt + (uⁿ·∇)uⁿ in the
        plate's frame (backward Euler, the convection lagged), to every later :meth:`solve`.

        In the units of the plow (d, v, ρ_s g d) the density of the bed is φ and the acceleration's scale
        v²/d, so the physical coefficient is the Froude number squared, Fr² = v²/(g d). The factorised
        block holds the mass of the packing ``phi_ref``; the step's own φ enters through the load
        (exact at convergence). uⁿ is the state's velocity when :meth:`solve` is called, i.e. the
        previous step's: the mesh must stay fixed in the plate frame (the fixed top).
        """
        D = self.pb.disc
        c = float(coefficient)
        M_ref = D.mass_matrix(np.full((D.nel, D.nq), c * phi_ref))
        self.solver = SaddleSolver((self.A + M_ref / dt).tocsr(), D.B, self.pb.dirichlet, refinement=0,
                                   factorised=self.solver.fact)
        self.inertia = (c, float(dt), M_ref)

    def _inertia_terms(self, phi_el, u_n):
        """(M_phi / dt, load) of the step: M_phi (u − uⁿ)/dt + C(uⁿ) = M_phi/dt @ u − load."""
        c, dt, _ = self.inertia
        D = self.pb.disc
        m_q = np.repeat((c * phi_el)[:, None], D.nq, axis=1)
        M_dt = D.mass_matrix(m_q) / dt
        return M_dt, M_dt @ u_n - D.convection_load(u_n, m_q)

    def initial_state(self):
        D, pb = self.pb.disc, self.pb
        return {"u": pb.u_dir_full.copy(), "p": np.zeros(D.np_), "q": np.zeros((2, D.nel, D.nq)),
                "lam": np.zeros((2, D.nel, D.nq)), "lam_b": np.zeros(pb.plate_w.shape),
                "s_b": np.zeros(pb.plate_w.shape), "gd": np.zeros((D.nel, D.nq)),
                "py": np.zeros((D.nel, D.nq)), "g": None}

    def solve(self, phi_el, state, dilatancy=True, callback=None, dt=0.0, phi_law=None, phi_dilatancy=None):
        """Iterate to convergence; returns (state, info). Raises nothing: info['converged'] tells.

        ``dt`` > 0 (the march's time step) makes the dilatancy linearly implicit in phi:
        div u = g = K (phi - phi_eq) gamma_dot / (1 + K phi gamma_dot dt), the rate that takes phi to
        phi^n (1 - dt g) with tan psi evaluated there; it equals tan psi gamma_dot for small
        gamma_dot dt and never drives phi past phi_eq within one step (the explicit rate does, by
        far, in the band and at the tip where gamma_dot ~ 1/h).
        """
        pb, D, law, r = self.pb, self.pb.disc, self.law, self.r
        f_body = pb.body_force(phi_el)
        # phi_law: the packing the constitutive law sees (a filtered phi); the weight uses phi_el;
        # phi_dilatancy: the one tan psi sees, where it differs (the over-nonlocal filter: HelmholtzFilter)
        phi_q = np.repeat((phi_el if phi_law is None else phi_law)[:, None], D.nq, axis=1)
        phi_dq = phi_q if phi_dilatancy is None else np.repeat(phi_dilatancy[:, None], D.nq, axis=1)
        u, p, q, lam = state["u"], state["p"], state["q"], state["lam"]
        lam_b, s_b, gd, py = state["lam_b"], state["s_b"], state["gd"], state["py"]
        pn = state.get("pn", np.zeros(lam_b.shape))
        fl = self.fluidity
        # g: the fluidity at the quadrature points (None until the first update: until then, or with
        # the local law, the projection uses the local yield stress)
        g_q = state.get("g") if fl is not None else None
        newton0 = fl.newton_iterations if fl is not None else 0
        # lag_pressure: yield pressure and wall normal stress held during the step (updated after it)
        om = 0.0 if self.lag_pressure else self.relax
        aa = Anderson(self.anderson) if self.anderson else None
        sw = np.sqrt(D.w)
        sr = np.sqrt(r)
        swb = np.sqrt(pb.plate_w)
        srb = np.sqrt(self.rb)
        nqp = D.nel * D.nq
        if self.inertia is not None:
            # the inertial force M_phi (u − uⁿ)/dt + C(uⁿ) acts like a body force: the factorised block
            # holds M_ref/dt, the rest is lagged by one iteration
            M_dt, load_n = self._inertia_terms(phi_el, u.copy())
            dM_dt = M_dt - self.inertia[2] / self.inertia[1]

            def f_eff(u_):
                return f_body - (M_dt @ u_ - load_n)
        else:
            def f_eff(u_):
                return f_body

        def pack(q_, lam_, py_, lb_, sb_):
            return np.concatenate([(lam_ * sw / sr).ravel(), (q_ * sw * sr).ravel(), (py_ * sw).ravel(),
                                   (lb_ * swb / srb).ravel(), (sb_ * swb * srb).ravel()])

        def unpack(x):
            lam_ = (x[:2 * nqp].reshape(2, D.nel, D.nq)) * sr / sw
            q_ = (x[2 * nqp:4 * nqp].reshape(2, D.nel, D.nq)) / (sw * sr)
            # the yield pressure stays >= 0, clipped in x itself: x is where the next iteration starts
            np.maximum(x[4 * nqp:5 * nqp], 0.0, out=x[4 * nqp:5 * nqp])
            py_ = x[4 * nqp:5 * nqp].reshape(D.nel, D.nq) / sw
            nb_ = lam_b.size
            lb_ = x[5 * nqp:5 * nqp + nb_].reshape(lam_b.shape) * srb / swb
            sb_ = x[5 * nqp + nb_:].reshape(lam_b.shape) / (swb * srb)
            return q_, lam_, py_, lb_, sb_

        hist, F_at = [], {}  # F_at: the plate force at each checked iteration
        x_acc = None
        t_solve = t_point = 0.0
        converged = False
        watch = StallWatch(self.stall_window or self.max_iter + 1, STALL_DROP)
        mu_w = pb.wall_friction
        for it in range(1, self.max_iter + 1):
            t0 = time.perf_counter()
            rhs = f_body + D.stress_load(r * q - lam)
            if self.inertia is not None:
                rhs = rhs + load_n - dM_dt @ u
            if mu_w > 0:
                rhs = rhs + pb.plate_uzT_w @ (self.rb * s_b - lam_b).ravel()
            if dilatancy and law.K > 0:
                g = dilatancy_rate(law, phi_dq, gd, py, dt, fl, g_q, self.creep_dilates, self.dilatancy_step)
            else:
                g = np.zeros_like(gd)
            G = D.divergence_load(g)
            u, p = self.solver.solve(rhs, G, pb.u_dir)
            t1 = time.perf_counter()
            if aa is not None:  # the iterate this iteration starts from: the last recombination, as unpacked
                x_old = pack(q, lam, py, lam_b, s_b) if x_acc is None else x_acc
            s_u = D.strain(u)
            # the yield pressure follows p with under-relaxation: the plain fixed point in p has a
            # period-2 cycle (rigid at p > 0 <-> fluid at p < 0) along the band
            py = (1.0 - om) * py + om * np.maximum(self._yield_pressure(p), self.p_floor)
            pq = py
            Lam = lam + r * s_u
            nL = np.sqrt((Lam**2).sum(0))
            if fl is not None and (g_q is None or it % self.fluidity_every == 1) and np.any(gd > 0):
                g_q = fl.update(gd, pq, phi_q[:, 0])
            if g_q is not None:  # nonlocal: a viscous projection, r|q| + 2 eta |q| = |Lambda|
                qn = nL / (r + 2.0 * fl.viscosity(g_q, pq))
            else:
                qn = project(nL, r, pq, phi_q, law, self.delta, s0=gd / SQ2)
            with np.errstate(invalid="ignore", divide="ignore"):
                q = np.where(nL > 0, qn / np.where(nL > 0, nL, 1.0), 0.0) * Lam
            lam = lam + r * (s_u - q)
            gd = SQ2 * np.sqrt((q**2).sum(0))
            if mu_w > 0:
                ut = (pb.plate_uz_op @ u).reshape(lam_b.shape)
                if not self.freeze_wall and om > 0:
                    # the body force (with inertia, a mass product) only where the reaction reads it
                    f_w = f_eff(u) if self.wall_normal == "reaction" else None
                    pn = (1.0 - om) * pn + om * self.wall_normal_stress(u, p, q, lam, py, f_w, s_u)
                Lb = lam_b + self.rb * ut
                nLb = np.abs(Lb)
                sb_n = np.maximum(nLb - mu_w * pn, 0.0) / self.rb
                s_b = np.sign(Lb) * sb_n
                lam_b = lam_b + self.rb * (ut - s_b)
            # the residual and force are those of the plain ALG2 iterate from the current one (with Anderson, the
            # iterate the recombination starts from), so that the criterion means the same with and without it
            q_plain, lam_plain, plain_b = q, lam, (lam_b, s_b)
            if aa is not None:
                x_acc = aa.step(x_old, pack(q, lam, py, lam_b, s_b))
                q, lam, py, lam_b, s_b = unpack(x_acc)
                gd = SQ2 * np.sqrt((q**2).sum(0))
            t_point += time.perf_counter() - t1
            t_solve += t1 - t0
            if it % self.check_every == 0 or it == self.max_iter:
                res = np.sqrt(np.sum(D.w * ((s_u - q_plain) ** 2).sum(0))) / max(
                    np.sqrt(np.sum(D.w * (s_u**2).sum(0))), 1e-30)
                Fx, Fz = self.force(u, p, q_plain, lam_plain, f_eff(u), s_u=s_u)
                # the drift over the last DRIFT_SPAN iterations (at an off-cadence max_iter: since the
                # oldest check within them)
                back = [k for k in F_at if it - DRIFT_SPAN <= k < it]
                F_at[it] = Fx
                dF = DRIFT_SCALE * abs(Fx - F_at[min(back)]) / max(abs(Fx), 1e-30) if back else np.inf
                for k in [k for k in F_at if k <= it - DRIFT_SPAN]:
                    del F_at[k]
                hist.append((it, res, dF, Fx))
                if callback is not None:
                    callback(it, res, dF, Fx)
                if not np.isfinite(res) or not np.isfinite(Fx):
                    break
                if res < self.tol and dF < self.tol:
                    converged = True
                    break
                if watch.update(it, res):
                    break
        if aa is not None:  # the state handed on is the plain iterate whose residual was measured
            q, lam, (lam_b, s_b) = q_plain, lam_plain, plain_b
            gd = SQ2 * np.sqrt((q**2).sum(0))
        lag = None
        if self.lag_pressure and converged:
            w_ = self.relax
            target = np.maximum(self._yield_pressure(p), self.p_floor)
            # how far the held yield pressure was from this solution's: ‖T(x) − x‖/‖T(x)‖, L2 over the quadrature
            lag = float(np.sqrt(np.sum(D.w * (target - py) ** 2) / max(np.sum(D.w * target**2), 1e-300)))
            py = (1.0 - w_) * py + w_ * target
            if mu_w > 0:
                pn = (1.0 - w_) * pn + w_ * self.wall_normal_stress(u, p, q, lam, py, f_eff(u))
        f_end = f_eff(u)
        state = {"u": u, "p": p, "q": q, "lam": lam, "lam_b": lam_b, "s_b": s_b, "gd": gd, "py": py, "pn": pn,
                 "g": g_q, "inertia_load": f_body - f_end}
        Fx, Fz = self.force(u, p, q, lam, f_end)
        info = {"converged": converged, "iterations": it, "history": hist, "F_x": Fx, "F_z": Fz,
                "stalled_at": watch.floor,
                "F_x_toe": self.force(u, p, q, lam, f_end, toe=True)[0],
                "t_solve": t_solve, "t_pointwise": t_point,
                "pressure_lag": lag,
                "fluidity_newton": (fl.newton_iterations - newton0) if fl is not None else 0,
                "anderson_restarts": aa.restarts if aa is not None else 0}
        return state, info

    def _yield_pressure(self, p):
        """Pressure at the quadrature points for the yield stress: P1DG values ('p1'), element means
        ('p0') or vertex averages of the element means ('smooth', three precomputed sparse factors:
        :class:`SmoothPressure`)."""
        D = self.pb.disc
        mode = self.pmode
        if mode == "smooth":
            if not hasattr(self, "_smooth_op"):
                self._smooth_op = SmoothPressure(D, self.pb.mesh)
            return (self._smooth_op @ p).reshape(D.nel, D.nq)
        pq = D.pressure(p)
        if mode == "p1":
            return pq
        pe = (pq * D.w).sum(1) / D.area
        return np.repeat(pe[:, None], D.nq, axis=1)

    def reaction(self, u, p, q, lam, f_body, s_u=None):
        """The consistent reaction R = int sigma':D'(v) - int p div v - int f.v on every velocity dof (zero on the
        free rows at convergence; on the plate's rows, the traction each dof carries)."""
        D = self.pb.disc
        sig = lam + self.r * ((D.strain(u) if s_u is None else s_u) - q)
        return D.stress_load(sig) - D.B.T @ p - f_body

    def _plate_reaction(self, u, p, q, lam, f_body, s_u=None):
        """The reaction on the plate's rows (the problem's ``force_dofs``; zero elsewhere), from the quadrature
        points of the elements that touch the plate: the same sums, row by row, as :meth:`reaction`'s."""
        D = self.pb.disc
        rows = getattr(self.pb, "force_dofs", None)
        if rows is None:  # a problem that does not say which rows it reads: the whole vector
            return self.reaction(u, p, q, lam, f_body, s_u)
        if self._force_ops is None:
            self._force_ops = _reaction_rows(D, rows)
        cols, S_c, SopTw_rc, BT_r = self._force_ops
        s_c = [S @ u for S in S_c] if s_u is None else [s_u[k].ravel()[cols] for k in range(2)]
        r_c = self.r.ravel()[cols]
        sig = [lam[k].ravel()[cols] + r_c * (s_c[k] - q[k].ravel()[cols]) for k in range(2)]
        R = np.zeros(D.nu)
        R[rows] = SopTw_rc[0] @ sig[0] + SopTw_rc[1] @ sig[1] - BT_r @ p - f_body[rows]
        return R

    def wall_normal_stress(self, u, p, q, lam, py, f_body, s_u=None):
        """The wall friction's normal stress sigma_n >= 0 at the plate's quadrature points, (nf, nq).

        ``f_body`` is read by 'reaction' alone.
        'element' (``wall_normal``): sigma_n = p - sigma'_xx from the adjacent element's means of the
        (smoothed, relaxed) yield pressure and of lam_0/sqrt2 -- constant per facet, read a third of an
        element off the wall; the raw P1DG trace makes this fixed point cycle.
        'reaction': the consistent normal traction, t_i = R_i / int phi_i ds on each of the plate's x-dofs
        (the reaction R_i = int sigma_n phi_i ds, row-sum lumped: exact for a linear traction), interpolated
        by the P2 trace. The toe's row also carries the floor side's reaction, so the toe takes its
        neighbour's value.
        """
        pb = self.pb
        if self.wall_normal == "element":
            pe = py[pb.plate_elem].mean(axis=1)[:, None]
            sxx = lam[0][pb.plate_elem].mean(axis=1)[:, None] / SQ2
            return np.maximum(pe - sxx, 0.0)
        if not hasattr(self, "_wall_ops"):
            self._wall_ops = _wall_traction_ops(pb)
        ux_op, rows, lumped, toe, toe_from = self._wall_ops
        R = self._plate_reaction(u, p, q, lam, f_body, s_u)
        t = np.zeros(pb.disc.nu)
        t[rows] = R[rows] / lumped
        t[toe] = t[toe_from]
        return np.maximum(ux_op @ t, 0.0).reshape(pb.plate_w.shape)

    def force(self, u, p, q, lam, f_body, toe=False, s_u=None):
        """Consistent reaction at the plate: R = int sigma':D'(v) - int p div v - int f.v.

        ``toe=True`` adds the toe vertex's x-reaction (whose basis function also spans the floor side).
        R is computed on the rows the forces read alone (the problem's ``force_dofs``), from the
        quadrature points of the elements that touch the plate: the same sums, row by row, as the full
        vector's, at a cost that does not grow with the mesh (so the convergence test may run every
        iteration). ``s_u``: D'(u) at the quadrature points, where the caller has it."""
        R = self._plate_reaction(u, p, q, lam, f_body, s_u)
        Fx, Fz = self.pb.forces(R)
        if toe:
            Fx += float(R[self.pb.toe_x].sum())
        return Fx, Fz
