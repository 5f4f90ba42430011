"""The velocity-pressure discretisation and its precomputed operators.

Velocity: P2 + cubic bubble (scikit-fem ``ElementTriCCR``), pressure: discontinuous P1
(``ElementTriP1DG``): an inf-sup stable pair whose discrete divergence constraint
int_K (div u - g) s = 0 for all s in P1(K) holds element by element, so the face fluxes of u
balance the imposed dilatancy on every triangle (what a conservative phi transport needs).

Deviatoric tensors are carried at quadrature points as 2-vectors s = (sqrt2 D'_xx, sqrt2 D'_xz),
so that D':D' = |s|^2 and gamma_dot = sqrt(2 D':D') = sqrt2 |s|; a deviatoric stress tau in the
same representation gives tau:D'(v) = tau . s(v).

Everything that depends only on the mesh (basis gradients, quadrature weights, the sparse
evaluation operators and the CSR pattern of the element matrices) is computed once here.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

SQ2 = np.sqrt(2.0)


class Discretisation:
    """CCR x P1DG spaces on ``mesh`` with quadrature of order ``intorder``.

    Attributes (nel elements, nq quadrature points each, nb = 14 local velocity dofs):
    ``S`` (2, nel, nq, nb) deviatoric strain of each local basis function;
    ``Dv`` (nel, nq, nb) its divergence; ``P`` (nel, nq, 3) pressure basis values;
    ``w`` (nel, nq) quadrature weights times Jacobians; ``Vz``, ``Vx`` (nel, nb) int_K v_z, int_K v_x.
    """

    def __init__(self, mesh, intorder: int = 4):
        from skfem import Basis, ElementTriCCR, ElementTriP1DG, ElementVector, ElementTriP0

        self.mesh = mesh
        self.ub = Basis(mesh, ElementVector(ElementTriCCR()), intorder=intorder)
        self.pb = Basis(mesh, ElementTriP1DG(), quadrature=self.ub.quadrature)
        self.b0 = Basis(mesh, ElementTriP0(), quadrature=self.ub.quadrature)
        ub, pb = self.ub, self.pb
        self.nu, self.np_, self.nel = ub.N, pb.N, mesh.t.shape[1]
        nb = ub.Nbfun
        G = np.stack([ub.basis[i][0].grad for i in range(nb)], axis=-1)  # (2 comp, 2 dir, nel, nq, nb)
        V = np.stack([np.asarray(ub.basis[i][0]) for i in range(nb)], axis=-1)  # (2, nel, nq, nb)
        dxx, dxz, dzx, dzz = G[0, 0], G[0, 1], G[1, 0], G[1, 1]
        self.S = np.stack([SQ2 * 0.5 * (dxx - dzz), SQ2 * 0.5 * (dxz + dzx)])
        self.V, self.G = V, G  # basis values and gradients: the inertia's mass and convection
        self.Dv = dxx + dzz
        self.P = np.stack([np.asarray(pb.basis[k][0]) for k in range(pb.Nbfun)], axis=-1)
        self.w = ub.dx
        self.Vx = np.einsum("eq,eqi->ei", self.w, V[0])
        self.Vz = np.einsum("eq,eqi->ei", self.w, V[1])
        self.area = self.w.sum(axis=1)
        self.udofs = ub.element_dofs.T.copy()  # (nel, nb)
        self.pdofs = pb.element_dofs.T.copy()  # (nel, 3)
        self.nq = self.w.shape[1]
        self.xq = ub.mapping.F(ub.quadrature[0])  # (2, nel, nq) quadrature points
        # CSR pattern of the velocity block and its scatter map
        rows = np.repeat(self.udofs, nb, axis=1).ravel()
        cols = np.tile(self.udofs, (1, nb)).ravel()
        self._Kpat, self._Kmap = _pattern(rows, cols, self.nu, self.nu)
        # evaluation operators (quadrature-point values from dofs)
        nqp = self.nel * self.nq
        r = np.repeat(np.arange(nqp).reshape(self.nel, self.nq), nb, axis=1).ravel()
        c = np.repeat(self.udofs, self.nq, axis=0).ravel()
        self.Sop = [sp.csr_matrix((self.S[k].reshape(-1), (r, c)), shape=(nqp, self.nu)) for k in range(2)]
        self.Divop = sp.csr_matrix((self.Dv.reshape(-1), (r, c)), shape=(nqp, self.nu))
        r3 = np.repeat(np.arange(nqp).reshape(self.nel, self.nq), 3, axis=1).ravel()
        c3 = np.repeat(self.pdofs, self.nq, axis=0).ravel()
        self.Pop = sp.csr_matrix((self.P.reshape(-1), (r3, c3)), shape=(nqp, self.np_))
        # weighted transposes: int tau . s(v) = SopT_w[0] @ tau0 + SopT_w[1] @ tau1
        W = sp.diags(self.w.ravel())
        self.SopTw = [(W @ S).T.tocsr() for S in self.Sop]
        # pressure-divergence block B[k, i] = int s_k div v_i   (np_ x nu), constant
        Be = np.einsum("eq,eqk,eqi->eki", self.w, self.P, self.Dv)
        rb = np.repeat(self.pdofs, nb, axis=1).ravel()
        cb = np.tile(self.udofs, (1, 3)).ravel()
        self.B = sp.csr_matrix((Be.ravel(), (rb, cb)), shape=(self.np_, self.nu))
        Me = np.einsum("eq,eqk,eql->ekl", self.w, self.P, self.P)
        self.Mp = sp.csr_matrix((Me.ravel(), (np.repeat(self.pdofs, 3, axis=1).ravel(),
                                              np.tile(self.pdofs, (1, 3)).ravel())), shape=(self.np_,) * 2)
        self.Mp_el = Me  # element pressure mass matrices (nel, 3, 3)

    # -- assembly --------------------------------------------------------------------------------
    def viscous_matrix(self, eta_q: np.ndarray) -> sp.csr_matrix:
        """K[i, j] = int 2 eta D'(v_i):D'(v_j), eta given at quadrature points (nel, nq).

        Element matrices by one einsum, scattered into the fixed CSR pattern.
        """
        we = 2.0 * eta_q * self.w
        Ke = np.einsum("eq,ceqi,ceqj->eij", we, self.S, self.S, optimize=True)
        K = self._Kpat.copy()
        K.data = np.bincount(self._Kmap, weights=Ke.ravel(), minlength=K.nnz)
        return K

    def uniform(self, ux: float, uz: float) -> np.ndarray:
        """The dofs of the uniform velocity (ux, uz): its P2 values, bubble amplitudes 0."""
        u = np.zeros(self.nu)
        for comp, value in enumerate((ux, uz)):
            u[self.ub.nodal_dofs[comp]] = value
            u[self.ub.facet_dofs[comp]] = value
        return u

    def mass_matrix(self, m_q: np.ndarray) -> sp.csr_matrix:
        """M[i, j] = int m v_i . v_j, the density m given at quadrature points (nel, nq).

        With the default 6-point rule (exact to degree 4) the bubble-bubble entries (degree 6) are
        under-integrated; the inertia only ever adds M to the augmented viscous block, which is definite.

        >>> from csplow.fem.mesh import rectangle_mesh
        >>> D = Discretisation(rectangle_mesh(3, 2))
        >>> u = D.uniform(1.0, 0.0)  # u = e_x
        >>> bool(np.isclose(u @ D.mass_matrix(np.ones((D.nel, D.nq))) @ u, D.area.sum()))
        True
        """
        Me = np.einsum("eq,ceqi,ceqj->eij", m_q * self.w, self.V, self.V, optimize=True)
        M = self._Kpat.copy()
        M.data = np.bincount(self._Kmap, weights=Me.ravel(), minlength=M.nnz)
        return M

    def convection_load(self, u: np.ndarray, m_q: np.ndarray) -> np.ndarray:
        """Vector int m ((u . grad) u) . v_i: the convective acceleration of the velocity ``u``."""
        ue = u[self.udofs]  # (nel, nb)
        uq = np.einsum("ceqi,ei->ceq", self.V, ue)
        gq = np.einsum("cdeqi,ei->cdeq", self.G, ue)  # d u_c / d x_d
        acc = np.einsum("deq,cdeq->ceq", uq, gq) * (m_q * self.w)
        le = np.einsum("ceq,ceqi->ei", acc, self.V)
        return np.bincount(self.udofs.ravel(), weights=le.ravel(), minlength=self.nu)

    def body_force(self, fx_el: np.ndarray, fz_el: np.ndarray) -> np.ndarray:
        """Load vector int f . v for f piecewise constant per element."""
        out = np.bincount(self.udofs.ravel(), weights=(fx_el[:, None] * self.Vx + fz_el[:, None] * self.Vz).ravel(),
                          minlength=self.nu)
        return out

    def strain(self, u: np.ndarray) -> np.ndarray:
        """Deviatoric strain s(u) at quadrature points, shape (2, nel, nq)."""
        return np.stack([(S @ u).reshape(self.nel, self.nq) for S in self.Sop])

    def divergence(self, u: np.ndarray) -> np.ndarray:
        return (self.Divop @ u).reshape(self.nel, self.nq)

    def pressure(self, p: np.ndarray) -> np.ndarray:
        return (self.Pop @ p).reshape(self.nel, self.nq)

    def stress_load(self, tau: np.ndarray) -> np.ndarray:
        """Vector int tau . s(v_i) for a deviatoric stress tau (2, nel, nq)."""
        return self.SopTw[0] @ tau[0].ravel() + self.SopTw[1] @ tau[1].ravel()

    def divergence_load(self, g_q: np.ndarray) -> np.ndarray:
        """Vector int g s_k over the pressure basis (for div u = g)."""
        return self.Pop.T @ (self.w * g_q).ravel()

    # -- dofs -------------------------------------------------------------------------------------
    def dofs_where(self, test, component: int | None = None) -> np.ndarray:
        """Velocity dofs on boundary facets whose midpoints satisfy ``test(x)``; component 0 (x),
        1 (z) or None (both). Includes the facets' vertex dofs."""
        d = self.ub.get_dofs(test)
        names = ["u^1", "u^2"] if component is None else [["u^1", "u^2"][component]]
        out = [d.nodal[n] for n in names if n in d.nodal] + [d.facet[n] for n in names if n in d.facet]
        return np.unique(np.concatenate(out)) if out else np.zeros(0, dtype=int)

    def dof_locations(self) -> np.ndarray:
        return self.ub.doflocs

    def velocity_dofs(self, fun) -> np.ndarray:
        """The P2 (+bubble) velocity closest in L2 to ``fun(x) -> (2, ...)`` (verification data).

        Projected with a quadrature exact for the element's mass matrix (degree 6): at this basis's
        quadrature order (4 by default) the cubic bubble makes the projection singular, and
        ``self.ub.project`` returns dofs that match ``fun`` at the quadrature points but not on the
        facets, so their fluxes would be wrong."""
        from skfem import Basis

        return Basis(self.mesh, self.ub.elem, intorder=6).project(fun)

    def face_fluxes(self, u: np.ndarray):
        """Exact outward normal fluxes int_F u.n of the P2 (+bubble) velocity through every facet.

        Returns (flux per facet, oriented from facet's element t2f-side convention): an array
        (nfacets,) of int_F u . n_F with n_F the unit normal pointing from ``f2t[0]`` to ``f2t[1]``.
        """
        if not hasattr(self, "_facet_op"):
            self._facet_op = self._build_facet_flux_operator()
        return self._facet_op @ u

    def _build_facet_flux_operator(self):
        """Sparse operator u -> int_F u . n_F (3-point Gauss-Lobatto (Simpson) is exact for P2 traces;
        the bubble vanishes on facets)."""
        m = self.mesh
        f = m.facets  # (2, nf)
        f2t = m.f2t
        pa, pb_ = m.p[:, f[0]], m.p[:, f[1]]
        t = pb_ - pa
        L = np.sqrt((t**2).sum(0))
        n = np.vstack([t[1], -t[0]]) / L
        # orient n from f2t[0] outward
        c0 = m.p[:, m.t[:, f2t[0]]].mean(axis=1)
        mid = 0.5 * (pa + pb_)
        s = np.sign(((mid - c0) * n).sum(0))
        n = n * s
        self.facet_normal, self.facet_length = n, L
        # nodal dofs of vertices and facet dofs: find via the dofs of the element basis
        # vertex dof indices: ub.nodal_dofs (2, nverts); facet dofs: ub.facet_dofs (2, nf)
        nd, fd = self.ub.nodal_dofs, self.ub.facet_dofs
        rows, cols, vals = [], [], []
        nf = f.shape[1]
        ar = np.arange(nf)
        for comp in range(2):
            # Simpson: (L/6) (u_a + 4 u_mid + u_b) . n ; P2 facet dof = midpoint value in skfem's P2
            for dofs, wgt in ((nd[comp, f[0]], 1.0 / 6.0), (nd[comp, f[1]], 1.0 / 6.0), (fd[comp], 4.0 / 6.0)):
                rows.append(ar)
                cols.append(dofs)
                vals.append(wgt * L * n[comp])
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(nf, self.nu))


def _pattern(rows, cols, n, m):
    """CSR matrix with the sparsity of (rows, cols) and the map from COO entries to CSR data slots."""
    key = rows.astype(np.int64) * m + cols
    uniq, inv = np.unique(key, return_inverse=True)
    A = sp.csr_matrix((np.zeros(len(uniq)), (uniq // m, uniq % m)), shape=(n, m))
    A.sum_duplicates()
    A.sort_indices()
    # CSR data order equals sorted key order (row-major, sorted columns)
    return A, inv
