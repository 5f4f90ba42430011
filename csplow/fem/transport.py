"""Conservative, bounded transport of the packing fraction: d phi/dt + div(phi u) = 0.

Finite volumes on the triangles (DG0) with upwind face values and the *exact* face fluxes
F = int_F u.n of the CCR velocity. Since int_K div u = int_K g holds per element (the discrete
divergence constraint is local), sum_F F = |K| g_K and the update

    phi_K^{n+1} = phi_K^n - dt/|K| sum_F F phi_upwind(F)

conserves sum_K phi_K |K| up to the boundary fluxes to round-off; under the CFL condition
dt sum_{F out} F <= cfl |K| it is a convex combination of the old values times the local volume
change, so with div u = 0 phi stays inside the range of its initial and inflow values.
Inflow faces carry the inflow value phi_in; outflow faces carry phi_K out of the domain.

``order=2`` (``fem.transport = "muscl"``) replaces the upwind cell value by the upwind cell's limited
linear reconstruction at the face midpoint (MUSCL; Barth & Jespersen 1989):

    phi_f = phi_K + alpha_K grad(phi)_K . (x_f - x_K),

grad(phi)_K by inverse-distance-weighted least squares over the face neighbours (and the inflow values
of inflow boundary faces), alpha_K in [0, 1] the largest factor that keeps every face value of K inside
[min, max] of phi over the elements sharing a vertex with K, and the step is Heun's (SSP-RK2), so the scheme stays
conservative and, with div u = 0, bounded, while its error on smooth fields falls like h^2 instead of h.
Why it matters here: upwinding's numerical diffusion, |u| h / 2, smears the dilated band's packing over
a length h / 2 at the plate's speed, comparable with a band a few elements wide.
"""

from __future__ import annotations

import numpy as np


class Transport:
    """Upwind FV transport on ``mesh`` (a scikit-fem MeshTri); ``order`` 1 (upwind cell values) or 2
    (limited linear reconstruction with Heun's step, see the module docstring)."""

    def __init__(self, mesh, order: int = 1):
        if order not in (1, 2):
            raise ValueError(f"transport order {order}; allowed: 1, 2")
        self.mesh = mesh
        self.order = order
        f2t = mesh.f2t
        self.left = f2t[0]
        self.right = f2t[1]  # -1 on the boundary
        self.interior = self.right >= 0
        p = mesh.p
        t = mesh.t
        self.area = 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                                 - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))
        if order == 2:
            nel = t.shape[1]
            xc = p[:, t].mean(1)
            self._t2f = mesh.t2f  # (3, nel)
            own = np.arange(nel)
            L, R = self.left[self._t2f], self.right[self._t2f]
            self._nb = np.where(L == own, R, L)  # the neighbour across each face, -1 on the boundary
            xf = 0.5 * (p[:, mesh.facets[0]] + p[:, mesh.facets[1]])
            self._rf = xf[:, self._t2f] - xc[:, None, :]  # (2, 3, nel): centroid to face midpoints
            nbc = np.where(self._nb >= 0, self._nb, 0)
            # data points of the least squares: neighbour centroids, or the face midpoint (inflow value)
            self._dx_nb = np.where(self._nb >= 0, xc[:, nbc] - xc[:, None, :], self._rf)
            self._w = 1.0 / np.sum(self._dx_nb**2, axis=0)
            # where each facet's value sits in an element's (3, nel) face values, seen from f2t[0] and f2t[1]
            self._face_of = []
            for cells in (self.left, self.right):
                match = cells[self._t2f] == own
                self._face_of.append((self._t2f[match], np.flatnonzero(match)))

    def outflow_rate(self, F: np.ndarray) -> np.ndarray:
        """sum of outgoing fluxes per element (for the CFL number)."""
        nel = self.area.size
        out = np.bincount(self.left, weights=np.maximum(F, 0.0), minlength=nel)
        r = self.right[self.interior]
        out += np.bincount(r, weights=np.maximum(-F[self.interior], 0.0), minlength=nel)
        return out

    def divergence(self, F: np.ndarray) -> np.ndarray:
        """div u per element from its facet fluxes: the net outflow over the area (the discrete divergence
        constraint makes it the element's mean dilatancy rate g_K)."""
        nel = self.area.size
        net = np.bincount(self.left, weights=F, minlength=nel)
        net -= np.bincount(self.right[self.interior], weights=F[self.interior], minlength=nel)
        return net / self.area

    def max_dt(self, F: np.ndarray, cfl: float) -> float:
        rate = self.outflow_rate(F) / self.area
        m = rate.max()
        return np.inf if m <= 0 else cfl / m

    def face_values(self, phi: np.ndarray, F: np.ndarray, phi_in) -> np.ndarray:
        """The upwind value carried through each facet: the upwind cell's value (order 1) or its limited
        reconstruction at the facet midpoint (order 2); inflow boundary facets carry ``phi_in``."""
        L, R, I = self.left, self.right, self.interior
        inflow = np.broadcast_to(np.asarray(phi_in, dtype=float), F.shape)
        if self.order == 1:
            return np.where(F >= 0, phi[L], np.where(I, phi[np.maximum(R, 0)], inflow))
        inflow_face = ~I & (F < 0)
        gx, gz = self._gradient(phi, inflow, inflow_face)
        delta = gx[None, :] * self._rf[0] + gz[None, :] * self._rf[1]  # (3, nel): unlimited face increments
        alpha = self._limiter(phi, delta, inflow, inflow_face)
        at_face = phi[None, :] + alpha[None, :] * delta  # (3, nel): each element's value at its faces
        # the value of the upwind element at facet f: element L's or R's local face holding f
        fv = np.empty((2, F.size))
        for side, (facets, slots) in enumerate(self._face_of):
            fv[side, facets] = at_face.ravel()[slots]
        return np.where(F >= 0, fv[0], np.where(I, fv[1], inflow))

    def _gradient(self, phi, inflow, inflow_face):
        """grad(phi) per element by inverse-distance-weighted least squares over the face neighbours'
        centroids and the inflow facets' midpoints; 0 where fewer than two independent points exist."""
        nb, t2f = self._nb, self._t2f
        val = np.where(nb >= 0, phi[np.maximum(nb, 0)], inflow[t2f])
        w = np.where((nb >= 0) | inflow_face[t2f], self._w, 0.0)
        dx, dphi = self._dx_nb, val - phi[None, :]
        a = np.sum(w * dx[0] * dx[0], 0)
        b = np.sum(w * dx[0] * dx[1], 0)
        c = np.sum(w * dx[1] * dx[1], 0)
        r0, r1 = np.sum(w * dx[0] * dphi, 0), np.sum(w * dx[1] * dphi, 0)
        det = a * c - b * b
        ok = det > 1e-8 * (a + c) ** 2
        safe = np.where(ok, det, 1.0)
        return np.where(ok, (c * r0 - b * r1) / safe, 0.0), np.where(ok, (a * r1 - b * r0) / safe, 0.0)

    def _limiter(self, phi, delta, inflow, inflow_face):
        """Barth-Jespersen's alpha_K: the largest factor in [0, 1] on the face increments ``delta`` that keeps
        every face value inside the range of phi over the elements sharing a vertex with K (and the inflow
        values on its vertices); bounds from the face neighbours alone clip smooth fields and cost the
        second order."""
        t = self.mesh.t
        nv = self.mesh.p.shape[1]
        node_hi, node_lo = np.full(nv, -np.inf), np.full(nv, np.inf)
        for k in range(3):
            np.maximum.at(node_hi, t[k], phi)
            np.minimum.at(node_lo, t[k], phi)
        if inflow_face.any():
            fi = self.mesh.facets[:, inflow_face]
            for k in range(2):
                np.maximum.at(node_hi, fi[k], inflow[inflow_face])
                np.minimum.at(node_lo, fi[k], inflow[inflow_face])
        hi, lo = node_hi[t].max(0), node_lo[t].min(0)
        with np.errstate(divide="ignore", invalid="ignore"):
            lim = np.where(delta > 0, (hi - phi)[None, :] / delta,
                           np.where(delta < 0, (lo - phi)[None, :] / delta, 1.0))
        return np.clip(np.min(lim, 0), 0.0, 1.0)

    def _rate(self, phi, F, phi_in):
        """-div(phi u) per unit area and the solid flux through each facet."""
        nel = self.area.size
        L, R, I = self.left, self.right, self.interior
        flux = F * self.face_values(phi, F, phi_in)  # solid flux from L to R (or out of the domain)
        div = np.bincount(L, weights=flux, minlength=nel)
        div -= np.bincount(R[I], weights=flux[I], minlength=nel)
        return -div / self.area, flux

    def step(self, phi: np.ndarray, F: np.ndarray, dt: float, phi_in: float, source=None):
        """One explicit step (forward Euler for order 1, Heun for order 2). F: facet fluxes oriented from
        ``f2t[0]`` outwards. ``phi_in``: scalar or per facet.

        Returns (phi_new, boundary_out, boundary_in): the solid volume (phi times flux times dt) that
        left and entered through the boundary in this step.
        """
        bnd = ~self.interior
        src = 0.0 if source is None else source
        rate, flux = self._rate(phi, F, phi_in)
        new = phi + dt * (rate + src)
        bflux = flux[bnd]
        if self.order == 2:
            rate2, flux2 = self._rate(new, F, phi_in)
            new = 0.5 * (phi + new + dt * (rate2 + src))
            bflux = 0.5 * (bflux + flux2[bnd])
        out = dt * np.sum(np.maximum(bflux, 0.0))
        inn = dt * np.sum(np.maximum(-bflux, 0.0))
        return new, out, inn

    def advance(self, phi, F, dt, phi_in, cfl, source=None):
        """Advance by dt in equal sub-steps that respect the CFL number; returns (phi, out, in, nsub)."""
        dtmax = self.max_dt(F, cfl)
        n = max(1, int(np.ceil(dt / dtmax - 1e-12)))
        h = dt / n
        tot_out = tot_in = 0.0
        for _ in range(n):
            phi, o, i = self.step(phi, F, h, phi_in, source)
            tot_out += o
            tot_in += i
        return phi, tot_out, tot_in, n
