"""The plow boundary-value problem in the plate frame, in units of d, v and rho_s g d.

Domain 0 < x < L, -H < z < 0 ahead of the plate (the plate is the segment x = 0, -1 < z < 0):
- plate (x = 0, z > -1): no penetration u_x = 0; tangential traction by the wall friction
  |tau| <= mu_w sigma_n (smooth wall: free slip);
- below the tip (x = 0, z < -1), floor (z = -H), upstream (x = L): u = (-1, 0), the rigid bed
  moving past the plate; material below the tip leaves through the plate's plane at the floor's
  speed (the region behind the plate is not modelled, see docs/fem.md);
- top z = 0: traction free; material lifted there leaves the plane (spill rule with a fixed top).
The toe vertex (0, -1) is given u = (0, 0): no penetration into the plate, and no slip on the floor
side within the first element (the velocity jump of the exact solution sits in that element).
"""

from __future__ import annotations

import numpy as np

from .discrete import Discretisation
from .mesh import FINE_LENGTH, plow_mesh


class PlowProblem:
    """Mesh, spaces, boundary dofs and loads of the plow (or retaining-wall) problem."""

    def __init__(self, h=0.05, grading=4.0, length=3.0, depth=1.5, wall_friction=0.0, mesh=None, toe_rule="plate",
                 tip_ratio=8.0, fine_length=FINE_LENGTH):
        self.mesh = mesh if mesh is not None else plow_mesh(h, grading, length, depth, tip_ratio=tip_ratio,
                                                            fine_length=fine_length)
        self.h, self.length, self.depth = h, float(self.mesh.p[0].max()), float(-self.mesh.p[1].min())
        self.disc = D = Discretisation(self.mesh, intorder=4)
        self.wall_friction = float(wall_friction)
        L, H = self.length, self.depth
        eps = 1e-9
        on_plate = lambda x: (np.abs(x[0]) < eps) & (x[1] > -1.0 + eps)
        rigid = lambda x: ((np.abs(x[0]) < eps) & (x[1] < -1.0 - eps)) | (np.abs(x[1] + H) < eps) | (
            np.abs(x[0] - L) < eps)
        self.plate_x = D.dofs_where(on_plate, 0)
        self.plate_z = D.dofs_where(on_plate, 1)
        rig_x = D.dofs_where(rigid, 0)
        rig_z = D.dofs_where(rigid, 1)
        # the toe's dofs belong to both sets: u_x = 0 from the plate, u_z = 0 from the rigid bed
        toe = np.flatnonzero((np.abs(D.ub.doflocs[0]) < eps) & (np.abs(D.ub.doflocs[1] + 1.0) < eps))
        self.toe_x = np.intersect1d(toe, self.plate_x)
        self.toe_z = np.intersect1d(toe, self.plate_z)
        self.toe_rule = toe_rule
        if toe_rule == "plate":
            rig_x = np.setdiff1d(rig_x, self.toe_x)
        else:  # the toe moves with the rigid bed: u = (-1, 0)
            self.plate_x = np.setdiff1d(self.plate_x, self.toe_x)
        self.dirichlet = np.unique(np.concatenate([self.plate_x, rig_x, rig_z, self.toe_z]))
        self.u_dir_full = np.zeros(D.nu)
        self.u_dir_full[rig_x] = -1.0
        self.u_dir = self.u_dir_full[self.dirichlet]
        self.free_plate_z = np.setdiff1d(self.plate_z, self.dirichlet)
        # reaction dofs: the plate's x-dofs without the toe (its support reaches the floor side)
        self.react_x = np.setdiff1d(self.plate_x, self.toe_x)
        self.react_z = np.setdiff1d(self.plate_z, self.toe_z)
        # every row of the reaction that forces() and the toe's force read: ALG2 computes R on these alone
        self.force_dofs = np.unique(np.concatenate([self.react_x, self.react_z, self.toe_x]))
        X, Z = D.xq
        self.zq = Z
        self.xq = X
        self.zc = self.mesh.p[1, self.mesh.t].mean(axis=0)
        self.xc = self.mesh.p[0, self.mesh.t].mean(axis=0)
        self._plate_facets()

    def _plate_facets(self):
        """Quadrature on the plate for the wall-friction multiplier: u_z and the adjacent element."""
        from skfem import FacetBasis

        m = self.mesh
        facets = m.facets_satisfying(lambda x: (np.abs(x[0]) < 1e-9) & (x[1] > -1.0))
        fb = FacetBasis(m, self.disc.ub.elem, facets=facets, intorder=4)
        self.plate_fb = fb
        import scipy.sparse as sp

        self.plate_uz_op = self.plate_trace(1)
        nf, nq = fb.dx.shape
        self.plate_w = fb.dx  # (nf, nq)
        self.plate_elem = m.f2t[0, facets]
        self.plate_uzT_w = (sp.diags(self.plate_w.ravel()) @ self.plate_uz_op).T.tocsr()
        from skfem import ElementTriP1DG

        pfb = FacetBasis(m, ElementTriP1DG(), facets=facets, intorder=4)
        pv = np.stack([np.asarray(pfb.basis[k][0]) for k in range(3)], axis=-1)
        pd = pfb.element_dofs.T
        r3 = np.repeat(np.arange(nf * nq).reshape(nf, nq), 3, axis=1).ravel()
        c3 = np.repeat(pd, nq, axis=0).ravel()
        self.plate_p_op = sp.csr_matrix((pv.ravel(), (r3, c3)), shape=(nf * nq, self.disc.np_))
        self.plate_zq = np.asarray(fb.global_coordinates())[1]

    def plate_trace(self, component):
        """The sparse map (nf nq x nu) from the velocity dofs to u_x (``component`` 0) or u_z (1) at the plate's
        friction quadrature points (the P2 trace: the bubble vanishes on the edges)."""
        import scipy.sparse as sp

        fb = self.plate_fb
        nb = fb.Nbfun
        vals = np.stack([np.asarray(fb.basis[i][0])[component] for i in range(nb)], axis=-1)  # (nf, nq, nb)
        dofs = fb.element_dofs.T  # (nf, nb)
        nf, nq = vals.shape[:2]
        r = np.repeat(np.arange(nf * nq).reshape(nf, nq), nb, axis=1).ravel()
        c = np.repeat(dofs, nq, axis=0).ravel()
        return sp.csr_matrix((vals.ravel(), (r, c)), shape=(nf * nq, self.disc.nu))

    def body_force(self, phi_el):
        """int f . v with f = -phi e_z (units rho_s g)."""
        return self.disc.body_force(np.zeros_like(phi_el), -phi_el)

    def forces(self, R):
        """Per-width force on the plate from the consistent reaction R (residual of the momentum rows).

        F_x (resisting the motion) = sum of R over the plate's x-dofs; F_z (on the plate, up)
        = -sum over its z-dofs. Units rho_s g d^2.
        """
        return float(R[self.react_x].sum()), float(-R[self.react_z].sum())
