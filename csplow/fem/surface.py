"""The moving top (``fem.top = "moving"``): ALE motion of the plow mesh with a kinematic free surface.

Units of d, v and d/v, as in the rest of :mod:`csplow.fem`. The plow mesh is the criss-cross split of a
tensor grid xs × zs (:func:`csplow.fem.mesh.plow_grid`); the surface is a height h_i above the
undisturbed level z = 0 at every grid column x = xs[i], and the mesh follows it column by column:

**Node motion.** A grid node (x_i, z_j) moves vertically to z_j + h_i s(z_j) with the hinge
s(z) = clip((z - z_h)/(0 - z_h), 0, 1), z_h = -1 (the plate tip): everything at and below the tip is
fixed (the tip, the rigid region below it, the floor), the nodes above are stretched linearly between
the tip level and the surface. A cell-centre node moves by the mean of its four corners' displacements
(it stays the mean of its corners, so every triangle keeps its orientation while h > z_h). The
connectivity never changes, so dof numbers, element-wise arrays (ALG2's multiplier, its held yield
pressure, the packing) and facet numbers carry over to the moved mesh unchanged.

**Kinematic condition** at the top nodes, with the velocity u of the step's quasi-static solve (its
vertex values):  dh/dt + u_x dh/dx = u_z,  first-order upwind in x (the slope is taken on the side
the surface material comes from: (h_{i+1} - h_i)/dx for u_x < 0, (h_i - h_{i-1})/dx for u_x > 0),
explicit, in sub-steps with |u_x| dt_sub / dx <= ``cfl``. At the inflow end x = L the surface is
undisturbed: h = 0. At the plate u_x = 0, so the surface there rises at the material's u_z.

**Spill cap** (the same rule as the DEM's ``bed.spill_height`` h_sp): after every sub-step
h_i <- min(h_i, h_sp / d). The material that the flow lifts above h_sp crosses the capped surface and
leaves the plane (it stands for the lateral spill round the real, narrow plate); it is counted as the
spilled solid. A floor h_i >= ``h_min`` (default -0.5) only keeps the mesh valid (not reached in the
runs recorded in docs/fem.md).

**ALE transport with a geometric conservation law (GCL).** Over a step the nodes move linearly in
time from p^n to p^{n+1}. The area swept by a straight facet whose ends move from (a0, b0) to
(a1, b1) is the signed area of the quadrilateral a0 b0 b1 a1 (exact for linear motion, additive
over sub-steps), counted positive when the facet moves along its normal out of ``f2t[0]``:

    S_F = - s_F * shoelace(a0, b0, b1, a1)   (s_F: the facet's orientation sign, as in the fluxes)

and for every triangle |K^{n+1}| - |K^n| = sum_F S_F exactly (the GCL, to round-off). The finite-volume
update with the velocity fluxes F_F = int_F u.n of the step (exact CCR fluxes on the mesh at t^n,
:meth:`Discretisation.face_fluxes`) uses the relative volume G_F = F_F dt - S_F through each facet:

    phi_K^{n+1} |K^{n+1}| = phi_K^n |K^n| - sum_F G_F phi_upwind(F)

so the solid sum_K phi_K |K| changes only by the boundary terms (to round-off), and a uniform phi in a
divergence-free flow stays uniform whatever the mesh does (sum_F F_F = 0 and sum_F S_F = |K^{n+1}| -
|K^n|). The facets at x = 0, x = L and the floor move along themselves (S_F = 0); only interior and
top facets sweep area. Through the top, G_F is the material that crosses the discrete surface: the
spill where an end node was capped, elsewhere the O(dx dt) residual of the upwind kinematic update;
it leaves with, or enters with, the top cell's own phi (no other packing exists there), and both are
counted (``top_out``, ``top_in``). Inflow through the other boundaries carries ``phi_in``. Sub-steps
keep the relative outflow of every element below ``cfl`` times its smallest area over the step.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .mesh import criss_cross


def shoelace(*pts):
    """Signed area of the polygon with vertices ``pts`` (each (2, n) arrays), counter-clockwise > 0."""
    a = 0.0
    k = len(pts)
    for i in range(k):
        p, q = pts[i], pts[(i + 1) % k]
        a = a + p[0] * q[1] - q[0] * p[1]
    return 0.5 * a


def triangle_areas(p, t):
    """Unsigned areas of the triangles t (3, nel) of points p (2, N)."""
    return 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                        - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))


def facet_orientation(mesh):
    """Sign s_F that turns the facet normal (t_z, -t_x) (t = b - a) into the normal pointing out of
    ``f2t[0]`` (the convention of :meth:`Discretisation.face_fluxes`)."""
    p, f, f2t = mesh.p, mesh.facets, mesh.f2t
    pa, pb = p[:, f[0]], p[:, f[1]]
    n = np.vstack([pb[1] - pa[1], -(pb[0] - pa[0])])
    c0 = p[:, mesh.t[:, f2t[0]]].mean(axis=1)
    s = np.sign(((0.5 * (pa + pb) - c0) * n).sum(0))
    return s


def swept_areas(facets, sign, p0, p1):
    """Area swept by every facet when the points move linearly from p0 to p1, positive along the
    normal out of ``f2t[0]`` (see the module docstring). Exact for straight facets."""
    a0, b0 = p0[:, facets[0]], p0[:, facets[1]]
    a1, b1 = p1[:, facets[0]], p1[:, facets[1]]
    return -sign * shoelace(a0, b0, b1, a1)


def kinematic_update(x, h, ux, uz, dt, h_max=np.inf, h_min=-0.5, inflow=True, cfl=0.9):
    """Advance the surface heights h (at the columns x, ascending) by dt with dh/dt + u_x dh/dx = u_z.

    First-order upwind, explicit, in equal sub-steps with max |u_x| dt_sub / dx <= cfl; after each
    sub-step h is capped at ``h_max`` (the spill height) and floored at ``h_min``; ``inflow``: h = 0 at
    the last column (x = L, undisturbed surface of the incoming bed). Returns (h_new, n_sub, capped),
    ``capped`` a boolean per column: the cap was active there during the step.
    """
    x = np.asarray(x, float)
    h = np.array(h, float)
    ux = np.asarray(ux, float)
    uz = np.asarray(uz, float)
    dx = np.diff(x)
    # the upwind cell of each node
    dx_up = np.where(ux < 0, np.append(dx, np.inf), np.insert(dx, 0, np.inf))
    rate = np.abs(ux) / dx_up
    m = float(rate.max()) if rate.size else 0.0
    n = max(1, int(np.ceil(m * dt / cfl - 1e-12)))
    hs = dt / n
    capped = np.zeros(h.size, dtype=bool)
    for _ in range(n):
        right = np.append((h[1:] - h[:-1]) / dx, 0.0)  # forward difference (none at the last node)
        left = np.insert((h[1:] - h[:-1]) / dx, 0, 0.0)  # backward difference (none at the first node)
        slope = np.where(ux < 0, right, left)
        h = h + hs * (uz - ux * slope)
        over = h > h_max
        capped |= over
        h = np.clip(h, h_min, h_max)
        if inflow:
            h[-1] = 0.0
    return h, n, capped


class MovingTop:
    """Column-wise vertical motion of a criss-cross tensor-grid mesh (see the module docstring).

    ``xs``, ``zs``: the grid lines (:func:`csplow.fem.mesh.plow_grid`); ``hinge``: the level below
    which nodes do not move (the plate tip, z = -1); ``h_max``: the spill cap (bed.spill_height / d).
    """

    def __init__(self, xs, zs, hinge=-1.0, h_max=np.inf, h_min=-0.5, cfl=0.9):
        self.xs, self.zs = np.asarray(xs, float), np.asarray(zs, float)
        if not (self.zs[0] <= hinge < self.zs[-1]):
            raise ValueError(f"hinge {hinge} outside the grid {self.zs[0]}..{self.zs[-1]}")
        if h_min <= hinge - self.zs[-1]:
            raise ValueError("h_min must lie above the hinge (the columns would fold)")
        self.hinge, self.h_max, self.h_min, self.cfl = float(hinge), float(h_max), float(h_min), float(cfl)
        self.p_ref, self.t = criss_cross(self.xs, self.zs)
        nx, nz = self.xs.size - 1, self.zs.size - 1
        self.nx, self.nz = nx, nz
        top = self.zs[-1]
        s = np.clip((self.zs - hinge) / (top - hinge), 0.0, 1.0)  # hinge weight per grid row
        # displacement of every point per unit height of every column: sparse (npoints, nx + 1)
        i, j = np.meshgrid(np.arange(nx + 1), np.arange(nz + 1), indexing="ij")
        rows_c = (i * (nz + 1) + j).ravel()
        cols_c = i.ravel()
        vals_c = s[j.ravel()]
        ic, jc = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
        ic, jc = ic.ravel(), jc.ravel()
        rows_m = (nx + 1) * (nz + 1) + ic * nz + jc
        w = 0.25 * (s[jc] + s[jc + 1])
        rows = np.concatenate([rows_c, rows_m, rows_m])
        cols = np.concatenate([cols_c, ic, ic + 1])
        vals = np.concatenate([vals_c, w, w])
        keep = vals != 0.0
        self.W = sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(self.p_ref.shape[1], nx + 1))
        self.top_nodes = np.arange(nx + 1) * (nz + 1) + nz  # corner index of (x_i, top)
        self.h = np.zeros(nx + 1)

    def points(self, h=None):
        """Node coordinates (2, N) for the surface heights h (default: the current ones)."""
        h = self.h if h is None else np.asarray(h, float)
        p = self.p_ref.copy()
        p[1] = p[1] + self.W @ h
        return p

    def mesh(self, h=None, like=None):
        """A scikit-fem MeshTri of the moved points, with the connectivity of ``like`` (default: the
        reference triangles; skfem sorts them once, so passing the first mesh keeps every number)."""
        from skfem import MeshTri

        t = self.t if like is None else like.t
        return MeshTri(self.points(h), t)

    def top_velocity(self, disc, u):
        """(u_x, u_z) at the top grid nodes from the vertex dofs of the CCR velocity u."""
        nd = disc.ub.nodal_dofs
        return u[nd[0, self.top_nodes]], u[nd[1, self.top_nodes]]

    def advance_surface(self, disc, u, dt, inflow=True):
        """Kinematic update of ``self.h`` with the velocity u (on the current mesh); returns
        (h_old, h_new, n_sub, capped) and stores h_new."""
        ux, uz = self.top_velocity(disc, u)
        h_old = self.h.copy()
        h_new, n, capped = kinematic_update(self.xs, h_old, ux, uz, dt, self.h_max, self.h_min, inflow, self.cfl)
        self.h = h_new
        return h_old, h_new, n, capped


class ALETransport:
    """Upwind FV transport of phi on a mesh whose nodes move (fixed connectivity), with the GCL.

    Built from the first mesh (its facets, f2t and orientation are those of every moved mesh).
    ``top``: boolean per facet, the free-surface facets (relative in- and outflow there carries the
    cell's own phi and is counted apart); all other boundary inflow carries ``phi_in``.
    """

    def __init__(self, mesh, top_facets):
        self.facets = mesh.facets
        self.left, self.right = mesh.f2t[0], mesh.f2t[1]
        self.interior = self.right >= 0
        self.t = mesh.t
        self.nel = mesh.t.shape[1]
        self.sign = facet_orientation(mesh)
        top = np.zeros(self.facets.shape[1], dtype=bool)
        top[np.asarray(top_facets)] = True
        self.top = top & ~self.interior

    def area(self, p):
        return triangle_areas(p, self.t)

    def swept(self, p0, p1):
        return swept_areas(self.facets, self.sign, p0, p1)

    def _out(self, G):
        L, R, I = self.left, self.right, self.interior
        out = np.bincount(L, weights=np.maximum(G, 0.0), minlength=self.nel)
        out += np.bincount(R[I], weights=np.maximum(-G[I], 0.0), minlength=self.nel)
        return out

    def advance(self, phi, F, dt, p0, p1, phi_in, cfl, spill_facets=None):
        """Advance phi over dt while the nodes move linearly from p0 to p1.

        F: velocity fluxes int_F u.n (per unit time, out of ``f2t[0]``) on the mesh p0. ``spill_facets``:
        boolean per facet, the top facets whose relative outflow counts as spill (an end node capped).
        Returns (phi_new, acc) with ``acc`` the solid (phi x volume) and volumes that crossed the
        boundary: ``out``, ``in`` (all boundaries), ``top_out``, ``top_in``, ``spill`` (solid),
        ``vol_out``, ``vol_in``, ``vol_top_out``, ``vol_top_in``, ``vol_spill``; ``n_sub``.
        """
        L, R, I = self.left, self.right, self.interior
        A0, A1 = self.area(p0), self.area(p1)
        S = self.swept(p0, p1)
        G = F * dt - S
        amin = np.minimum(A0, A1)
        rate = self._out(G) / amin
        m = float(rate.max())
        n = max(1, int(np.ceil(m / cfl - 1e-12))) if m > 0 else 1
        bnd = ~I
        top = self.top
        spill = np.zeros_like(top) if spill_facets is None else (np.asarray(spill_facets, bool) & top)
        acc = {k: 0.0 for k in ("out", "in", "top_out", "top_in", "spill", "vol_out", "vol_in",
                                "vol_top_out", "vol_top_in", "vol_spill")}
        pa, Aa = p0, A0
        for k in range(n):
            pb = p1 if k == n - 1 else p0 + (k + 1) / n * (p1 - p0)
            Ab = A1 if k == n - 1 else self.area(pb)
            Gk = F * (dt / n) - self.swept(pa, pb)
            # upwind: interior from the upstream element; top: the cell's own phi both ways;
            # other boundaries: phi_in where material enters
            ext = np.where(top, phi[L], phi_in)
            up = np.where(Gk >= 0, phi[L], np.where(I, phi[np.maximum(R, 0)], ext))
            flux = Gk * up
            div = np.bincount(L, weights=flux, minlength=self.nel)
            div -= np.bincount(R[I], weights=flux[I], minlength=self.nel)
            phi = (phi * Aa - div) / Ab
            fo, fi = np.maximum(flux, 0.0), np.maximum(-flux, 0.0)
            vo, vi = np.maximum(Gk, 0.0), np.maximum(-Gk, 0.0)
            acc["out"] += fo[bnd].sum()
            acc["in"] += fi[bnd].sum()
            acc["top_out"] += fo[top].sum()
            acc["top_in"] += fi[top].sum()
            acc["spill"] += fo[spill].sum()
            acc["vol_out"] += vo[bnd].sum()
            acc["vol_in"] += vi[bnd].sum()
            acc["vol_top_out"] += vo[top].sum()
            acc["vol_top_in"] += vi[top].sum()
            acc["vol_spill"] += vo[spill].sum()
            pa, Aa = pb, Ab
        acc["n_sub"] = n
        return phi, acc


def top_facets(mesh, top_nodes):
    """Boundary facets with both ends among ``top_nodes`` (the free surface)."""
    isnode = np.zeros(mesh.p.shape[1], dtype=bool)
    isnode[top_nodes] = True
    f = mesh.facets
    bnd = mesh.f2t[1] < 0
    return np.flatnonzero(isnode[f[0]] & isnode[f[1]] & bnd)


def spill_facets(mesh, top_nodes, capped, facets):
    """Boolean per facet: top facets with at least one end node whose column was capped."""
    cap_node = np.zeros(mesh.p.shape[1], dtype=bool)
    cap_node[np.asarray(top_nodes)[capped]] = True
    out = np.zeros(mesh.facets.shape[1], dtype=bool)
    f = mesh.facets[:, facets]
    out[facets] = cap_node[f[0]] | cap_node[f[1]]
    return out
