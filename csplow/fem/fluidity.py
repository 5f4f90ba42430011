r"""Nonlocal granular fluidity (Kamrin & Koval 2012; Henann & Kamrin 2013) for the FEM flow rule.

The local law ties the stress ratio to the local rate, μ = μ_eff(φ, I). The nonlocal law writes the
flow rule through the fluidity g = γ̇/μ and lets g diffuse over the cooperativity length ξ::

    γ̇ = μ g,        ∇·(∇g) = (g − g_loc(μ, p, φ)) / ξ(μ, φ)²,        ∂g/∂n = 0 on the boundary,
    ξ = A d_g / sqrt(|μ − μ_qs(φ)|),   μ_qs(φ) = μ_s + K (φ − φ_c),
    g_loc = I_loc(μ, φ) sqrt(p/ρ_s) / (d_g μ),   I_loc = the inverse of μ_eff(φ, ·)  (0 for μ ≤ μ_qs),

so that ξ → 0 gives back the local law exactly (g = g_loc ⇔ μ = μ_eff(φ, I)), and material below
its yield threshold creeps where fluidity diffuses in from a flowing neighbour: a band cannot be
narrower than a few ξ whatever the mesh. The threshold is the density-dependent one, μ_qs(φ): the
extension of Henann & Kamrin's ξ(μ) to a critical-state material, with the published A.

Discretisation (units d, v/d, ρ_s g d as in the rest of the FEM): continuous P1 g with the mass
lumped at the vertices, so that the discrete operator K + diag(m c) is an M-matrix and g stays
positive. For a given shear-rate field γ̇ the stress ratio follows from the flow rule itself,
μ = γ̇ / (g + g_min), and the nodal equations

    (K g)_i + m_i c_i (g_i − g_loc(γ̇_i / (g_i + g_min), p_i, φ_i)) = 0,    c_i = 1/ξ_i²

are monotone in g (g_loc decreases as g grows) and are solved by Newton (full Jacobian, including c's
dependence on g) with a backtracking line search.
The flow then sees the viscosity η = p / (g + g_min): g_min = δ/μ_s is the same regularisation δ as
the local law's (``fem.regularisation``), it caps the viscosity of material the fluidity has not
reached (its effect on force and band width is measured in docs/fem.md "Nonlocal flow rule").
Invariance that makes the outer fixed point well behaved: scaling g by a constant leaves the
velocity of the viscous solve, hence γ̇, unchanged; g's magnitude is fixed by the Newton solve.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from csplow import rheology

from .linalg import SymmetricSolver


class Fluidity:
    """The nodal nonlocal-fluidity problem on the mesh of ``disc`` for one :class:`csplow.fem.law.Law`.

    ``A`` is the nonlocal amplitude, ``grain_ratio`` = d_g / d (lengths in plate depths),
    ``g_min`` the fluidity floor (units v/d). ``update(gd_q, p_q, phi_q)`` takes quadrature-point fields
    of the discretisation ``disc`` and returns g at its quadrature points.

    >>> from skfem import MeshTri
    >>> from csplow.fem.discrete import Discretisation
    >>> from csplow.fem.law import Law
    >>> m = MeshTri.init_tensor(np.linspace(0, 1, 9), np.linspace(0, 1, 9))
    >>> D = Discretisation(m)
    >>> law = Law(0.4, 0.7, 0.3, 0.6, 0.0, 0.0, c_I=0.01)
    >>> fl = Fluidity(D, law, A=0.5, grain_ratio=0.05, g_min=1e-6)
    >>> g = fl.update(np.full((D.nel, D.nq), 2.0), np.ones((D.nel, D.nq)), np.full(D.nel, 0.6))
    >>> mu = 2.0 / (g + fl.g_min)                  # uniform shear: g = g_loc, i.e. mu = mu(I) with I = c_I gd / sqrt(p)
    >>> bool(np.allclose(mu, law.mu_eff(0.6, 0.02), rtol=1e-8))
    True
    """

    def __init__(self, disc, law, A, grain_ratio, g_min, tol=1e-6, max_newton=50):
        from skfem import Basis, BilinearForm, ElementTriP1
        from skfem.helpers import dot, grad

        self._set_problem(disc, law, A, grain_ratio, g_min, tol, max_newton)
        mesh = disc.mesh
        self.basis = Basis(mesh, ElementTriP1(), quadrature=disc.ub.quadrature)

        @BilinearForm
        def laplace(u, v, w):
            return dot(grad(u), grad(v))

        self.K = laplace.assemble(self.basis).tocsr()
        t = mesh.t
        self.t = t
        # lumped P1 mass and the vertex-averaging of element means (area-weighted)
        self.m = np.bincount(t.ravel(), weights=np.repeat(disc.area[None, :] / 3.0, 3, axis=0).ravel(),
                             minlength=mesh.p.shape[1])
        self.nv = mesh.p.shape[1]

    def _set_problem(self, disc, law, A, grain_ratio, g_min, tol, max_newton):
        """What both discretisations of g hold: the law, A, d_g/d, the floor, Newton's settings and state."""
        self.disc, self.law = disc, law
        self.A, self.eps, self.g_min = float(A), float(grain_ratio), float(g_min)
        self.tol, self.max_newton = tol, max_newton
        self.g = None  # the last fluidity (dofs), kept as the next warm start
        self.newton_iterations = 0
        self._direct = SymmetricSolver()  # the Jacobians are symmetric, on one pattern

    # -- nodal helpers --------------------------------------------------------------------------
    def checkpoint_state(self) -> dict:
        """The arrays a resumed plow needs for the same fluidity solves: the last fluidity (the next warm
        start) and the Jacobian its linear solver was analysed with (:class:`SymmetricSolver`)."""
        out = {} if self.g is None else {"g": self.g}
        J = self._direct.analysed
        if J is not None:
            out.update(J_data=J.data, J_indices=J.indices, J_indptr=J.indptr)
        return out

    def restore(self, arrays: dict):
        """Undo :meth:`checkpoint_state` (its arrays, by name)."""
        import scipy.sparse as sp

        self.g = arrays.get("g")
        if "J_data" in arrays:
            n = len(arrays["J_indptr"]) - 1
            self._direct.analyse(sp.csr_matrix((arrays["J_data"], arrays["J_indices"], arrays["J_indptr"]),
                                               shape=(n, n)))

    def to_nodes(self, f_q):
        """Area-weighted vertex average of the element means of a quadrature field (nel, nq)."""
        D = self.disc
        fe = (f_q * D.w).sum(1) / D.area
        w = np.repeat((fe * D.area / 3.0)[None, :], 3, axis=0).ravel()
        return np.bincount(self.t.ravel(), weights=w, minlength=self.nv) / self.m

    def to_quadrature(self, g_nodal):
        return np.asarray(self.basis.interpolate(g_nodal))

    def local(self, mu, p, phi, derivative=False):
        """g_loc(μ, p, φ) in units v/d (and dg_loc/dμ with ``derivative``, for the Jacobian only)."""
        law = self.law
        args = (law.mu_s, law.mu_2, law.I0, law.phi_c, law.K, law.a)
        I = rheology.I_from_mu_eff(mu, phi, *args)
        rate = np.sqrt(np.maximum(p, 0.0)) / law.c_I
        # g_loc = 0 for mu <= mu_qs (I = 0): mu > 0 wherever I > 0, the guard only avoids 0/0
        mu_ = np.where(I > 0, mu, 1.0)
        gl = I * rate / mu_
        if not derivative:
            return gl
        h = 1e-7 * np.maximum(mu, 1e-3)
        dI = (rheology.I_from_mu_eff(mu + h, phi, *args) - rheology.I_from_mu_eff(mu - h, phi, *args)) / (2 * h)
        return gl, rate * (dI / mu_ - I / mu_**2)

    def threshold(self, phi):
        """The density-dependent yield threshold μ_qs(φ) = μ_s + K (φ − φ_c)."""
        law = self.law
        return rheology.mu_quasistatic(phi, law.mu_s, law.phi_c, law.K)

    def coupling(self, mu, phi):
        """c = 1/ξ² = |μ − μ_qs(φ)| / (A d_g/d)²."""
        return np.abs(mu - self.threshold(phi)) / (self.A * self.eps) ** 2

    def local_guess(self, gd, p, phi):
        """The local law's fluidity g = γ̇/μ_eff(φ, I(γ̇, p)) (the ξ → 0 solution)."""
        law = self.law
        I = law.inertial(gd, np.maximum(p, 1e-12))
        mu = np.maximum(law.mu_eff(phi, I), 1e-3)
        return np.maximum(gd / mu - self.g_min, 0.0)

    def residual(self, g, gd, p, phi):
        """F(g) = K g + m c (g − g_loc) with μ = γ̇/(g + g_min); also returns (μ, c, g_loc)."""
        mu = gd / (g + self.g_min)
        gl = self.local(mu, p, phi)
        c = self.coupling(mu, phi)
        return self.K @ g + self.m * c * (g - gl), (mu, c, gl)

    def solve_nodal(self, gd, p, phi, g0=None):
        """Newton with a backtracking line search on the nodal equations for given nodal γ̇, p, φ.

        The full Jacobian (with dc/dg: c depends on g through μ; lagging c stalls Newton at a few
        per cent, the kinks of |μ − μ_qs| and of g_loc at μ_qs make the plain iteration cycle).
        """
        g = self.local_guess(gd, p, phi) if g0 is None else g0.copy()
        Ae2 = (self.A * self.eps) ** 2
        mu_qs = self.threshold(phi)

        def residual(g):
            return self.residual(g, gd, p, phi)

        def scale(g, aux):
            _, c, gl = aux
            return np.linalg.norm(self.K @ g) + np.linalg.norm(self.m * c * g) + np.linalg.norm(self.m * c * gl)

        def jacobian(g, aux):
            mu, c, gl = aux
            dmu = -gd / (g + self.g_min) ** 2
            _, dgl = self.local(mu, p, phi, derivative=True)
            diag = self.m * (c * (1.0 - dgl * dmu) + (g - gl) * np.sign(mu - mu_qs) / Ae2 * dmu)
            return self.K + sp.diags(diag)

        return self._newton(g, residual, scale, jacobian)

    def _linear_solve(self, J, b):
        return self._direct.solve(J, b)

    def _newton(self, g, residual, scale, jacobian):
        """Newton on F(g) = 0 from ``g`` with g ≥ 0 kept by clipping and a backtracking line search;
        ``residual(g)`` returns (F, aux), ``scale(g, aux)`` the size of the balancing terms (the test is
        scale-free: g and g_loc may be tiny), ``jacobian(g, aux)`` dF/dg."""
        F, aux = residual(g)
        for it in range(1, self.max_newton + 1):
            nF = np.linalg.norm(F)
            if nF <= self.tol * scale(g, aux) + 1e-300:
                break
            dg = self._linear_solve(jacobian(g, aux), -F)
            lam = 1.0
            while True:
                g_new = np.maximum(g + lam * dg, 0.0)
                F_new, aux_new = residual(g_new)
                if np.linalg.norm(F_new) < (1.0 - 1e-4 * lam) * nF:
                    break
                lam *= 0.5
                if lam < 1e-4:  # stalled on a kink at round-off level of the outer iteration: keep g
                    self.newton_iterations += it
                    return g
            g, F, aux = g_new, F_new, aux_new
        self.newton_iterations += it
        return g

    def update(self, gd_q, p_q, phi_el):
        """g at the quadrature points for the shear rate gd_q and yield pressure p_q (nel, nq)."""
        gd = self.to_nodes(gd_q)
        p = self.to_nodes(p_q)
        phi = self.to_nodes(np.repeat(np.asarray(phi_el)[:, None], self.disc.nq, axis=1))
        self.g = self.solve_nodal(gd, p, phi, self.g)
        return self.to_quadrature(self.g)

    def vertex_values(self, g):
        """g at the mesh vertices (for the fields written for ParaView)."""
        return g

    def viscosity(self, g_q, p_q):
        """η = p / (g + g_min) at the quadrature points."""
        return np.maximum(p_q, 0.0) / (g_q + self.g_min)

    def length(self, mu, phi):
        """ξ/d at given μ, φ (for reporting)."""
        return 1.0 / np.sqrt(np.maximum(self.coupling(mu, phi), 1e-300))


class FluidityDG(Fluidity):
    r"""The same fluidity problem with g discontinuous P1 (``fem.fluidity_element = "P1DG"``) and the
    symmetric interior-penalty Laplacian, so that its ξ → 0 limit is the local law *element by element*.

    The vertex fluidity of :class:`Fluidity` sees vertex averages of γ̇ and φ and is continuous, so where
    ξ < h it still spreads a band over about three elements (docs/localisation.md, "The vertex
    fluidity's own width"): it is a smoothed local law there, not the local law. Here g lives on each
    element, the coupling is evaluated at the quadrature points of the flow (γ̇, p, φ as ALG2 has them)::

        a_IP(g, v) + Σ_K ∫_K c(μ) (g − g_loc(μ, p, φ)) v = 0   for all v in P1-DG,   μ = γ̇/(g + g_min),
        a_IP(g, v) = Σ_K ∫_K ∇g·∇v − Σ_F ∫_F ({∇g}·n [v] + {∇v}·n [g] − σ_F [g][v]),

    with natural (no-flux) boundaries and σ_F = ``penalty`` |F|/min|K±| on each interior facet F. As
    c = 1/ξ² → ∞ the element's g is the c-weighted projection of g_loc onto its own linear functions: no
    neighbour enters. Where ξ is resolved
    it converges to the same solution as the vertex fluidity (second order in the strip test,
    tests/fem/test_fluidity.py). g ≥ 0 is kept by clipping the element-vertex values (a linear function
    with non-negative vertex values is non-negative), not by an M-matrix. Each update takes at most
    ``max_newton`` = 15 Newton steps from the last g (ALG2 updates g every 10 of its iterations, so the
    Newton solve continues across updates): on the plow's initial state at A/100 that changes the band
    width by 0.3 % and the force by 0.2 % against 50 steps.

    >>> from skfem import MeshTri
    >>> from csplow.fem.discrete import Discretisation
    >>> from csplow.fem.law import Law
    >>> m = MeshTri.init_tensor(np.linspace(0, 1, 9), np.linspace(0, 1, 9))
    >>> D = Discretisation(m)
    >>> law = Law(0.4, 0.7, 0.3, 0.6, 0.0, 0.0, c_I=0.01)
    >>> gd = np.zeros((D.nel, D.nq)); gd[37] = 2.0     # one element sheared, ξ = 10⁻⁵ d ≪ h
    >>> fl = FluidityDG(D, law, A=1e-4, grain_ratio=0.05, g_min=1e-6)
    >>> g = fl.update(gd, np.ones_like(gd), np.full(D.nel, 0.6))
    >>> bool(np.allclose(2.0 / (g[37] + fl.g_min), law.mu_eff(0.6, 0.02), rtol=1e-6))   # its own local law
    True
    >>> bool(np.delete(g, 37, axis=0).max() < 1e-3 * g[37].mean())                     # and no neighbour's
    True
    """

    def __init__(self, disc, law, A, grain_ratio, g_min, tol=1e-6, max_newton=15, penalty=3.0):
        from skfem import Basis, BilinearForm, ElementTriP1DG, InteriorFacetBasis, asm
        from skfem.helpers import dot, grad, jump

        self._set_problem(disc, law, A, grain_ratio, g_min, tol, max_newton)
        mesh = disc.mesh
        e = ElementTriP1DG()
        self.basis = Basis(mesh, e, quadrature=disc.ub.quadrature)
        fb = [InteriorFacetBasis(mesh, e, side=i) for i in (0, 1)]

        @BilinearForm
        def laplace(u, v, w):
            return dot(grad(u), grad(v))

        @BilinearForm
        def interior_penalty(u, v, w):
            # summed over the four (side of u, side of v) pairs: grad(u).n / 2 on each side is {grad u}.n
            ju, jv = jump(w, u, v)
            return w.sigma * ju * jv - 0.5 * dot(grad(u), w.n) * jv - 0.5 * dot(grad(v), w.n) * ju

        # σ_F = penalty |F| / min |K±|: the inverse of the height normal to the facet, which 1/|F| is
        # not on stretched elements (with 1/|F| the strip test's 5:1 elements lose coercivity)
        area = disc.area
        facet_len = np.linalg.norm(mesh.p[:, mesh.facets[1, fb[0].find]] - mesh.p[:, mesh.facets[0, fb[0].find]], axis=0)
        sigma = penalty * facet_len / np.minimum(area[fb[0].tind], area[fb[1].tind])
        nqf = fb[0].X.shape[-1]
        self.K = (laplace.assemble(self.basis)
                  + asm(interior_penalty, fb, fb, sigma=np.repeat(sigma[:, None], nqf, axis=1))).tocsr()
        self.dofs = self.basis.element_dofs.T.copy()  # (nel, 3)
        self.P = np.stack([np.asarray(self.basis.basis[k][0]) for k in range(3)], axis=-1)  # (nel, nq, 3)
        self.w = disc.w
        Me = np.einsum("eq,eqj,eqk->ejk", self.w, self.P, self.P)
        self.Me_inv = np.linalg.inv(Me)
        rows = np.repeat(self.dofs, 3, axis=1).ravel()
        cols = np.tile(self.dofs, (1, 3)).ravel()
        self._rc = (rows, cols)
        self._K_blocks = np.asarray(self.K[rows, cols]).reshape(-1, 3, 3)
        self.N = self.basis.N
        self.t = mesh.t

    def _linear_solve(self, J, b):
        # GMRES preconditioned by J's own 3x3 element blocks: where ξ < h the coupling c = 1/ξ² makes the
        # blocks dominate and a few iterations do; a direct LDLᵀ solve (J is symmetric) where they do not
        from scipy.sparse.linalg import LinearOperator, gmres

        e = self.dofs
        inv = np.linalg.inv(self._blocks)  # J's element blocks, from jacobian()

        def prec(r):
            out = np.empty_like(r)
            out[e] = np.einsum("ejk,ek->ej", inv, r[e])
            return out

        x, info = gmres(J, b, rtol=1e-10, atol=0.0, restart=60, maxiter=3,
                        M=LinearOperator(J.shape, prec, dtype=float))
        if info == 0:
            return x
        return self._direct.solve(J, b)

    def to_quadrature(self, g):
        return np.maximum(np.einsum("eqk,ek->eq", self.P, g[self.dofs]), 0.0)

    def vertex_values(self, g):
        """Area-weighted average over the elements at each vertex of their vertex values."""
        nv = self.disc.mesh.p.shape[1]
        # P1-DG's element dofs are the values at the element's vertices t[0], t[1], t[2]
        wv = np.repeat(self.disc.area[None, :], 3, axis=0).ravel()
        num = np.bincount(self.t.ravel(), weights=(g[self.dofs].T.ravel() * wv), minlength=nv)
        return num / np.bincount(self.t.ravel(), weights=wv, minlength=nv)

    def _load(self, f_q):
        """(∫ f v_k)_k for a quadrature field f."""
        b = np.zeros(self.N)
        np.add.at(b, self.dofs, np.einsum("eq,eq,eqk->ek", self.w, f_q, self.P))
        return b

    def _project(self, f_q):
        """L2 projection of a quadrature field onto P1-DG, element by element."""
        b = np.einsum("eq,eq,eqk->ek", self.w, f_q, self.P)
        ge = np.einsum("ejk,ek->ej", self.Me_inv, b)
        g = np.zeros(self.N)
        g[self.dofs] = ge
        return g

    def solve_quadrature(self, gd, p, phi, g0=None):
        """Newton on the P1-DG equations for quadrature-point γ̇, p, φ (nel, nq); returns the dofs."""
        g = np.maximum(self._project(self.local_guess(gd, p, phi)), 0.0) if g0 is None else g0.copy()
        Ae2 = (self.A * self.eps) ** 2
        mu_qs = self.threshold(phi)

        def residual(g):
            gq = self.to_quadrature(g)
            mu = gd / (gq + self.g_min)
            gl = self.local(mu, p, phi)
            c = self.coupling(mu, phi)
            return self.K @ g + self._load(c * (gq - gl)), (gq, mu, c, gl)

        def scale(g, aux):
            gq, _, c, gl = aux
            return (np.linalg.norm(self.K @ g) + np.linalg.norm(self._load(c * gq))
                    + np.linalg.norm(self._load(c * gl)))

        def jacobian(g, aux):
            gq, mu, c, gl = aux
            dmu = -gd / (gq + self.g_min) ** 2
            _, dgl = self.local(mu, p, phi, derivative=True)
            d = c * (1.0 - dgl * dmu) + (gq - gl) * np.sign(mu - mu_qs) / Ae2 * dmu
            Je = np.einsum("eq,eq,eqj,eqk->ejk", self.w, d, self.P, self.P)
            self._blocks = self._K_blocks + Je
            return self.K + sp.csr_matrix((Je.ravel(), self._rc), shape=(self.N, self.N))

        return self._newton(g, residual, scale, jacobian)

    def update(self, gd_q, p_q, phi_el):
        phi = np.repeat(np.asarray(phi_el)[:, None], self.disc.nq, axis=1)
        self.g = self.solve_quadrature(gd_q, np.maximum(p_q, 0.0), phi, self.g)
        return self.to_quadrature(self.g)
