r"""Newton's method on the regularised viscosity: the DESIGN.md §4 probe's solver, on CCR x P1DG.

A selectable alternative to ALG2 (:mod:`csplow.fem.alg2`) for one quasi-static solve of a
:class:`~csplow.fem.problem.PlowProblem` with constant friction μ, incompressible (∇·u = 0, the
dilatancy off) and a yield pressure p_y. It is used by the tests and by
``validation/stability_map.py`` to find where the regularised law stops being solvable; the plow
(:mod:`csplow.fem.plow`) does not call it.

Law (units d, v, ρ_s g d; deviatoric 2-vectors s = (√2 D'_xx, √2 D'_xz) of
:meth:`Discretisation.strain`, so D':D' = |s|², γ̇ = √2 |s|):

    η(γ̇) = μ p_y / √(γ̇² + δ²),        τ(s) = 2 η s          (the deviatoric stress σ' = 2ηD'),

the regularisation δ (in v/d) turning the rigid-plastic law (|σ'| ≤ √2 μ p_y) into a viscous one;
η is the derivative of the convex potential W = μ p_y √(γ̇² + δ²), so with a held p_y the solve
minimises ∫ W − ∫ f·u over ∇·u = 0.

Residual (the consistent reaction of ALG2.force, Dirichlet rows included):

    R_u = ∫ τ(s(u))·s(v) − ∫ p ∇·v − ∫ f·v,      R_p = ∫ q ∇·u     (v, q the basis functions).

Exact Jacobian: dτ/ds = 2η (I + (dlnη/dlnγ̇) n⊗n), n = s/|s|, dlnη/dlnγ̇ = −γ̇²/(γ̇² + δ²), i.e.

    C = 2η I − 4η s⊗s/(γ̇² + δ²)      (positive definite: 2η δ²/(γ̇² + δ²) along n),

element matrices K_e[i, j] = Σ_q w C:(S_i ⊗ S_j) by einsum over the precomputed basis strains
``S`` of :class:`~csplow.fem.discrete.Discretisation`, scattered into its fixed CSR pattern as in
``viscous_matrix``. The Newton correction solves the saddle system

    [J  −Bᵀ + P] [du]   [−R_u]
    [−B    0   ] [dp] = [ R_p ]      (du = 0 on the Dirichlet dofs; PARDISO, csplow.fem.linalg),

with P = 0 for a held p_y (``pressure="held"``, the default). ``pressure="coupled"`` is the
probe's own formulation: p_y = max(p, p_floor) is the P1DG pressure itself, and
P[i, k] = ∫ (2μ/√(γ̇² + δ²)) (s·S_i) ψ_k where p > p_floor (the ∂η/∂p term); that problem is not
convex.

Line search (backtracking, Armijo, α ∈ {1, ½, ¼, …, ``ls_min``}): for a held p_y the merit is the
convex potential Π(u) = ∫ μ p_y √(γ̇² + δ²) − ∫ f·u, accepted when Π(u + α du) ≤ Π(u) + 10⁻⁴ α dΠ
(the Newton direction is a descent direction of Π on ∇·u = 0: B du = 0 once the initial guess, the
Stokes flow with η = μ p_y/δ, satisfies the constraint); for the coupled pressure, and where dΠ is at
round-off, it is the residual norm r = √(|R_u|²_free + |R_p|²)/|f|_free, accepted when
r(α) ≤ (1 − 10⁻⁴ α) r(0). ``line_search=False`` takes full steps. A level δ has converged when
r < ``tol``.

δ-continuation (:meth:`RegularisedNewton.continuation`): from ``delta_start`` the level is divided
by ``factor`` each time Newton converges, warm-started from the last converged solution. When a
level fails (``max_iter`` iterations, no acceptable step, or a non-finite residual) the step is
retried from the last converged level with the square root of the factor (kept for the later
levels), until the factor falls below ``min_factor``; then :class:`NewtonFailure` (a
:class:`csplow.errors.SimulationError`: exit code 2 from the command line) is raised with the residual
history, the δ that failed, the smallest δ reached and the cause.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from csplow.errors import SimulationError

from .linalg import Factorised

SQ2 = np.sqrt(2.0)


class NewtonFailure(SimulationError):
    """Newton could not reach the requested regularisation; ``delta_failed``, ``delta_reached``
    (None if no level converged), ``history`` (residuals of the failed level) and ``levels``
    (every level tried: delta, converged, iterations, residuals) carry the evidence."""

    def __init__(self, message, delta_failed, delta_reached, history, levels):
        super().__init__(message)
        self.delta_failed, self.delta_reached = delta_failed, delta_reached
        self.history, self.levels = history, levels


@dataclass
class LevelResult:
    """One Newton solve at one δ."""

    delta: float
    converged: bool
    iterations: int
    history: list            # merit r after each iteration (history[0]: at the start)
    steps: list              # accepted step lengths α
    reason: str = ""
    seconds: float = 0.0
    contrast: float = float("nan")   # largest over smallest eigenvalue of the tangent C at the last iterate
    u: np.ndarray | None = field(default=None, repr=False)
    p: np.ndarray | None = field(default=None, repr=False)

    @property
    def ratios(self):
        """r_{k+1} / r_k² (bounded near the solution when the convergence is quadratic)."""
        h = np.asarray(self.history)
        return h[1:] / h[:-1] ** 2


def rankine_yield_pressure(problem, mu, phi, p_floor=1e-3):
    """p_y = φ|z|/(1 − μ) at the quadrature points: the pressure of Rankine's passive state
    (σ_zz = φ|z|, σ_xx = K_p φ|z|, K_p = (1 + μ)/(1 − μ), μ = sin φ'), floored at ``p_floor``."""
    return np.maximum(phi * np.maximum(-problem.zq, 0.0) / (1.0 - mu), p_floor)


class RegularisedNewton:
    """Newton with line search and δ-continuation for η = μ p_y/√(γ̇² + δ²) on ``problem``.

    ``mu``: the constant friction (continuum convention, μ = sin φ'); ``phi``: the packing (scalar or
    per element) in the body force −φ e_z; ``p_y``: the held yield pressure at the quadrature points
    (nel, nq), by default :func:`rankine_yield_pressure`; ``pressure``: "held" or "coupled" (see the
    module docstring); ``p_floor``: the tension cut-off of the coupled pressure.
    """

    def __init__(self, problem, mu, phi=0.6, p_y=None, pressure="held", p_floor=1e-3, tol=1e-8, max_iter=40,
                 line_search=True, ls_min=2.0**-12):
        if pressure not in ("held", "coupled"):
            raise ValueError(f"pressure must be 'held' or 'coupled', not {pressure!r}")
        self.pb, self.mu, self.pressure = problem, float(mu), pressure
        D = problem.disc
        self.D = D
        self.phi_el = np.broadcast_to(np.asarray(phi, dtype=float), (D.nel,)).copy()
        self.f = problem.body_force(self.phi_el)
        self.p_floor = float(p_floor)
        self.p_y = rankine_yield_pressure(problem, mu, self.phi_el[:, None], p_floor) if p_y is None else p_y
        self.tol, self.max_iter, self.line_search, self.ls_min = float(tol), int(max_iter), bool(line_search), ls_min
        # the line search's merit: the convex potential for a held p_y, the residual norm otherwise
        self.merit = "energy" if pressure == "held" else "residual"
        nu = D.nu
        mask = np.ones(nu, dtype=bool)
        mask[problem.dirichlet] = False
        self.free = np.flatnonzero(mask)
        self.f_scale = max(float(np.linalg.norm(self.f[self.free])), 1e-30)
        self.Bf = D.B[:, self.free].tocsr()
        self.factorisations = 0
        self.factor_seconds = 0.0
        self._fact = None
        if pressure == "coupled":
            nb = D.S.shape[-1]
            self._Prows = np.repeat(D.udofs, 3, axis=1).ravel()
            self._Pcols = np.tile(D.pdofs, (1, nb)).ravel()

    # -- the law ---------------------------------------------------------------------------------
    def yield_pressure(self, p):
        if self.pressure == "held":
            return self.p_y
        return np.maximum(self.D.pressure(p), self.p_floor)

    def stress(self, u, p, delta):
        """(s, η, τ = 2ηs, γ̇² + δ², p_y) at the quadrature points."""
        s = self.D.strain(u)
        py = self.yield_pressure(p)
        g2 = 2.0 * (s**2).sum(0) + delta**2
        eta = self.mu * py / np.sqrt(g2)
        return s, eta, 2.0 * eta * s, g2, py

    def residual(self, u, p, delta):
        """(R_u over all velocity dofs, R_p, merit r)."""
        D = self.D
        _, _, tau, _, _ = self.stress(u, p, delta)
        Ru = D.stress_load(tau) - D.B.T @ p - self.f
        Rp = D.B @ u
        r = np.sqrt(np.sum(Ru[self.free] ** 2) + np.sum(Rp**2)) / self.f_scale
        return Ru, Rp, float(r)

    def jacobian(self, u, p, delta):
        """dR_u/du (nu x nu, CSR) and, for the coupled pressure, dR_u/dp from the yield pressure."""
        D = self.D
        s, eta, _, g2, py = self.stress(u, p, delta)
        w = D.w
        a = np.einsum("ceq,ceqi->eqi", s, D.S, optimize=True)  # s . S_i
        Ke = np.einsum("eq,ceqi,ceqj->eij", 2.0 * eta * w, D.S, D.S, optimize=True)
        Ke -= np.einsum("eq,eqi,eqj->eij", 4.0 * eta / g2 * w, a, a, optimize=True)
        J = D._Kpat.copy()
        J.data = np.bincount(D._Kmap, weights=Ke.ravel(), minlength=J.nnz)
        Pm = None
        if self.pressure == "coupled":
            active = (D.pressure(p) > self.p_floor).astype(float)
            # d tau / d p_y = 2 mu s / sqrt(g2);  P[i, k] = int (2 mu / sqrt(g2)) (s . S_i) psi_k
            c = 2.0 * self.mu / np.sqrt(g2) * active * w
            Pe = np.einsum("eq,eqi,eqk->eik", c, a, D.P, optimize=True)
            Pm = sp.csr_matrix((Pe.ravel(), (self._Prows, self._Pcols)), shape=(D.nu, D.np_))
        return J, Pm

    def energy(self, u, delta):
        """∫ μ p_y √(γ̇² + δ²) − ∫ f·u (held pressure: the functional Newton minimises)."""
        s = self.D.strain(u)
        return float(np.sum(self.D.w * self.mu * self.p_y * np.sqrt(2.0 * (s**2).sum(0) + delta**2))
                     - self.f @ u)

    def forces(self, u, p, delta):
        """(F_x, F_z) on the plate per unit width (units ρ_s g d²) from the consistent reaction."""
        Ru, _, _ = self.residual(u, p, delta)
        return self.pb.forces(Ru)

    # -- Newton at one level ---------------------------------------------------------------------
    def initial_guess(self, delta):
        """The linear Stokes flow with η = μ p_y/δ (the law's limit γ̇ ≪ δ; for the coupled pressure
        p_y of :func:`rankine_yield_pressure`) and the Dirichlet data. It satisfies ∇·u = 0, so every
        later Newton correction keeps it (B du = 0)."""
        D, pb, fr = self.D, self.pb, self.free
        py = self.p_y
        A = D.viscous_matrix(self.mu * py / delta)
        ud = pb.u_dir_full
        K = sp.bmat([[A[fr][:, fr], -self.Bf.T], [-self.Bf, None]], format="csr")
        x = self._factorise(K).solve(np.concatenate([(self.f - A @ ud)[fr], D.B @ ud]))
        u = ud.copy()
        u[fr] = x[: fr.size]
        return u, x[fr.size:]

    def _factorise(self, K):
        """A Factorised of K; after the first, the same one re-factorises (keeping its PARDISO handle)."""
        self._fact = Factorised(K) if self._fact is None else self._fact.refactorise(K)
        return self._fact

    def _direction(self, u, p, delta, Ru, Rp):
        J, Pm = self.jacobian(u, p, delta)
        fr = self.free
        Jff = J[fr][:, fr]
        G = -self.Bf.T
        if Pm is not None:
            G = G + Pm[fr]
        K = sp.bmat([[Jff, G], [-self.Bf, None]], format="csr")
        t0 = time.perf_counter()
        fact = self._factorise(K)
        x = fact.solve(np.concatenate([-Ru[fr], Rp]))
        self.factorisations += 1
        self.factor_seconds += time.perf_counter() - t0
        du = np.zeros_like(u)
        du[fr] = x[: fr.size]
        return du, x[fr.size:]

    def solve(self, delta, u=None, p=None, max_iter=None):
        """Newton at one δ from (u, p) (default: the Dirichlet data, p = 0). Returns a LevelResult;
        raises nothing."""
        t0 = time.perf_counter()
        D = self.D
        if u is None:
            u, p = self.initial_guess(delta)
        u, p = u.copy(), (np.zeros(D.np_) if p is None else p.copy())
        max_iter = self.max_iter if max_iter is None else max_iter
        Ru, Rp, r = self.residual(u, p, delta)
        hist, steps = [r], []
        reason = ""
        converged = r < self.tol
        it = 0
        while not converged and it < max_iter:
            it += 1
            try:
                du, dp = self._direction(u, p, delta, Ru, Rp)
            except Exception as exc:  # PARDISO failure on a degenerate Jacobian
                reason = f"linear solve failed ({exc})"
                break
            if not (np.all(np.isfinite(du)) and np.all(np.isfinite(dp))):
                reason = "the Newton correction is not finite (singular Jacobian)"
                break
            alpha, accepted = 1.0, False
            if self.merit == "energy":
                E0 = self.energy(u, delta)
                slope = float(Ru[self.free] @ du[self.free])  # dΠ/dα at α = 0 (B du = 0)
            while True:
                un, pn = u + alpha * du, p + alpha * dp
                Run, Rpn, rn = self.residual(un, pn, delta)
                if not self.line_search:
                    accepted = True
                elif self.merit == "energy" and slope < 0 and -slope > 1e-13 * max(abs(E0), 1.0):
                    En = self.energy(un, delta)
                    accepted = bool(np.isfinite(En) and En <= E0 + 1e-4 * alpha * slope)
                else:  # the residual as merit (coupled pressure; or the energy at round-off level)
                    accepted = bool(np.isfinite(rn) and rn <= (1.0 - 1e-4 * alpha) * r)
                if accepted or 0.5 * alpha < self.ls_min:
                    break
                alpha *= 0.5
            if not accepted:
                what = "energy" if self.merit == "energy" and slope < 0 and -slope > 1e-13 * max(abs(E0), 1.0) \
                    else "residual"
                reason = (f"line search found no decrease of the {what} down to step {alpha:.2g} "
                          f"(residual {rn:.3e} there, {r:.3e} before)")
                break
            u, p, Ru, Rp, r = un, pn, Run, Rpn, rn
            hist.append(r)
            steps.append(alpha)
            if not np.isfinite(r):
                reason = "the residual is not finite (divergence)"
                break
            if r > 1e8 * hist[0]:
                reason = f"the residual grew from {hist[0]:.3e} to {r:.3e} (divergence)"
                break
            converged = r < self.tol
        if not converged and not reason:
            reason = f"not converged in {max_iter} iterations (residual {r:.3e} against {self.tol:g})"
        _, eta, _, g2, _ = self.stress(u, p, delta)
        with np.errstate(all="ignore"):
            contrast = float(np.max(2.0 * eta) / np.min(2.0 * eta * delta**2 / g2))
        return LevelResult(delta, bool(converged), it, hist, steps, reason, time.perf_counter() - t0, contrast, u, p)

    # -- δ-continuation --------------------------------------------------------------------------
    def continuation(self, delta_start=1.0, delta_target=1e-6, factor=10.0, min_factor=1.5, raise_on_failure=True,
                     callback=None):
        """Solve at δ = delta_start, delta_start/factor, … down to ``delta_target``.

        Returns a dict: ``u``, ``p`` and ``delta`` of the smallest level reached, ``levels`` (list of
        LevelResult, solution arrays dropped except for the last converged), ``F_x``, ``F_z``,
        ``reached_target``. On failure raises :class:`NewtonFailure` (``raise_on_failure``) or
        returns with ``failure`` set to the exception.
        """
        levels = []
        last = None
        self._factor0 = float(factor)
        delta, fac = float(delta_start), float(factor)
        failure = None
        while True:
            res = self.solve(delta, None if last is None else last.u, None if last is None else last.p)
            if callback is not None:
                callback(res)
            levels.append(res)
            if res.converged:
                if last is not None:
                    last.u = last.p = None
                last = res
                if delta <= delta_target * (1 + 1e-12):
                    break
                delta = max(delta / fac, delta_target)
                continue
            res.u = res.p = None
            if last is None or np.sqrt(fac) < min_factor:
                failure = self._failure(res, last, delta_target, levels, fac)
                break
            fac = np.sqrt(fac)
            delta = max(last.delta / fac, delta_target)
        if failure is not None and raise_on_failure:
            raise failure
        out = {"levels": levels, "failure": failure, "reached_target": failure is None,
               "delta": None if last is None else last.delta,
               "u": None if last is None else last.u, "p": None if last is None else last.p,
               "factorisations": self.factorisations}
        if last is not None:
            out["F_x"], out["F_z"] = self.forces(last.u, last.p, last.delta)
        return out

    def _failure(self, res, last, delta_target, levels, fac):
        hist = ", ".join(f"{h:.2e}" for h in res.history[-12:])
        reached = "none (the first level failed)" if last is None else f"{last.delta:.3g}"
        nel = self.D.nel
        diverged = "divergence" in res.reason or "not finite" in res.reason
        if last is None:
            cause = (f"the first level failed from the Stokes guess; start the continuation from a larger "
                     f"delta than {res.delta:.3g}")
        elif not self.line_search and diverged:
            cause = ("full Newton steps (no line search) diverged: the step is too large for the nonlinearity "
                     "of eta, whose tangent along the flow direction, 2 eta delta^2/(gamma_dot^2 + delta^2), "
                     "collapses where gamma_dot >> delta; use the line search or a smaller continuation step")
        elif fac >= self._factor0 * (1 - 1e-12):
            cause = (f"the continuation step (delta divided by {fac:.3g}) was too large for Newton's region of "
                     f"convergence and no smaller step was allowed (min_factor); allow smaller steps")
        else:
            floor = min(res.history)
            cause = (f"the regularisation below {last.delta:.3g} is not resolvable on this mesh ({nel} elements): "
                     f"continuation steps down to a factor {fac:.3g} failed; the viscosity contrast "
                     f"mu p/delta (rigid) against the tangent 2 eta delta^2/gamma_dot^2 (band, gamma_dot ~ 1/h) "
                     f"is {res.contrast:.2g}")
            if floor < 1e3 * self.tol:
                cause += (f", and the residual stalls at {floor:.1e}, just above the tolerance {self.tol:g}: the "
                          f"accuracy of the Newton correction, not the iteration, limits it")
            cause += "; use a larger delta, a coarser mesh or the ALG2 solver (no regularisation)"
        msg = (f"fem newton: Newton stalled at delta = {res.delta:.3g} v/d (smallest delta reached {reached}, "
               f"target {delta_target:.3g}) after {res.iterations} iterations: {res.reason}; residual history "
               f"[{hist}]. Cause: {cause}")
        return NewtonFailure(msg, res.delta, None if last is None else last.delta, res.history, levels)
