"""Manufactured solutions for the variable-viscosity Stokes step (used by tests and validation).

Exact fields on the unit square (z up): u = (sin pi x cos pi z, -cos pi x sin pi z + x z^2 / 2),
so div u = g = x z (the dilatant constraint is exercised); p = z cos(pi x) + 1;
eta = 1 + 0.5 sin(2x + z). f = -div(sigma), sigma = -p I + 2 eta D'(u); Dirichlet on x = 0, x = 1,
z = 0; the exact traction sigma n on the top z = 1.
"""

from __future__ import annotations

import numpy as np

PI = np.pi


def u_exact(x, z):
    return np.array([np.sin(PI * x) * np.cos(PI * z), -np.cos(PI * x) * np.sin(PI * z) + 0.5 * x * z**2])


def grad_u_exact(x, z):
    """[[dux/dx, dux/dz], [duz/dx, duz/dz]]."""
    return np.array([
        [PI * np.cos(PI * x) * np.cos(PI * z), -PI * np.sin(PI * x) * np.sin(PI * z)],
        [PI * np.sin(PI * x) * np.sin(PI * z) + 0.5 * z**2, -PI * np.cos(PI * x) * np.cos(PI * z) + x * z],
    ])


def p_exact(x, z):
    return z * np.cos(PI * x) + 1.0


def eta_exact(x, z):
    return 1.0 + 0.5 * np.sin(2 * x + z)


def g_exact(x, z):
    return x * z


def sigma_exact(x, z):
    G = grad_u_exact(x, z)
    D = 0.5 * (G + np.swapaxes(G, 0, 1))
    tr = D[0, 0] + D[1, 1]
    eta, p = eta_exact(x, z), p_exact(x, z)
    s = np.empty_like(D)
    s[0, 0] = -p + 2 * eta * (D[0, 0] - 0.5 * tr)
    s[1, 1] = -p + 2 * eta * (D[1, 1] - 0.5 * tr)
    s[0, 1] = s[1, 0] = 2 * eta * D[0, 1]
    return s


def f_exact(x, z, h=1e-3):
    """f = -div sigma by a 4th-order central difference of the exact stress (error ~ h^4)."""
    def d(fun, axis):
        e = [h if axis == 0 else 0.0, h if axis == 1 else 0.0]
        return (-fun(x + 2 * e[0], z + 2 * e[1]) + 8 * fun(x + e[0], z + e[1])
                - 8 * fun(x - e[0], z - e[1]) + fun(x - 2 * e[0], z - 2 * e[1])) / (12 * h)
    sx = d(lambda a, b: sigma_exact(a, b)[:, 0], 0)
    sz = d(lambda a, b: sigma_exact(a, b)[:, 1], 1)
    return -(sx + sz)


def solve_stokes_mms(n: int):
    """Solve the manufactured problem on an n x n criss-cross mesh; return errors and the solution.

    Returns dict with h, ndofs, the L2 velocity error, H1 seminorm velocity error, L2 pressure error,
    and the largest per-element violation |int_K (div u - g)| (conservation, round-off).
    """
    from skfem import FacetBasis, LinearForm

    from .discrete import Discretisation
    from .linalg import SaddleSolver
    from .mesh import rectangle_mesh

    m = rectangle_mesh(n, n)
    D = Discretisation(m, intorder=6)
    X, Z = D.xq
    eta = eta_exact(X, Z)
    A = D.viscous_matrix(eta)
    fq = f_exact(X, Z)
    # load int f . v with quadrature-point f
    V = np.stack([np.asarray(D.ub.basis[i][0]) for i in range(D.ub.Nbfun)], axis=-1)
    fe = np.einsum("eq,ceqi,ceq->ei", D.w, V, fq)
    f = np.bincount(D.udofs.ravel(), weights=fe.ravel(), minlength=D.nu)
    top = FacetBasis(m, D.ub.elem, facets=m.facets_satisfying(lambda x: np.isclose(x[1], 1.0)), intorder=6)

    @LinearForm
    def traction(v, w):
        s = sigma_exact(w.x[0], w.x[1])
        return (s[0, 1] * v[0] + s[1, 1] * v[1])

    f = f + traction.assemble(top)
    G = D.divergence_load(g_exact(X, Z))
    dirichlet = D.dofs_where(lambda x: np.isclose(x[0], 0) | np.isclose(x[0], 1) | np.isclose(x[1], 0))
    uI = D.ub.project(lambda x: u_exact(x[0], x[1]))
    solver = SaddleSolver(A, D.B, dirichlet)
    # Dirichlet values: interpolate (nodal + midpoint values: exact dofs of CCR on facets)
    u, p = solver.solve(f, G, uI[dirichlet])
    # errors at quadrature points
    uq = np.stack([np.asarray(D.ub.interpolate(u))[k] for k in range(2)])
    gq = D.ub.interpolate(u).grad
    ue = u_exact(X, Z)
    ge = grad_u_exact(X, Z)
    eL2 = np.sqrt(np.sum(D.w * ((uq - ue) ** 2).sum(0)))
    eH1 = np.sqrt(np.sum(D.w * ((gq - ge) ** 2).sum((0, 1))))
    pq = D.pressure(p)
    ep = np.sqrt(np.sum(D.w * (pq - p_exact(X, Z)) ** 2))
    divq = D.divergence(u)
    cons = np.abs(((divq - g_exact(X, Z)) * D.w).sum(1)).max()
    return {"h": 1.0 / n, "ndofs": D.nu + D.np_, "e_u_L2": eL2, "e_u_H1": eH1, "e_p_L2": ep,
            "div_violation": cons}


def cell_averages(mesh, f, order=10):
    """Cell averages of f(x, z) on each triangle of ``mesh`` by Gauss quadrature of degree ``order`` (exact
    for a polynomial f of that degree): the data a P0 field holds of a smooth one, for discretisation errors
    measured on exact cell means.

    >>> from csplow.fem.mesh import rectangle_mesh
    >>> m = rectangle_mesh(2, 2)  # 16 triangles of equal area
    >>> round(float(cell_averages(m, lambda x, z: x * z**2).mean()), 6)  # ∫∫ x z² = 1/6
    0.166667
    """
    from skfem.quadrature import get_quadrature

    X, W = get_quadrature(mesh.refdom, order)
    lam = np.vstack([1.0 - X[0] - X[1], X[0], X[1]])
    x, z = (np.einsum("in,ie->ne", lam, mesh.p[c][mesh.t]) for c in (0, 1))
    return (f(x, z) * W[:, None]).sum(0) / W.sum()


def observed_orders(hs, errs):
    hs, errs = np.asarray(hs), np.asarray(errs)
    return np.log(errs[1:] / errs[:-1]) / np.log(hs[1:] / hs[:-1])


# -- transport MMS ------------------------------------------------------------------------------

def _vel(x, z):
    """A smooth compressible velocity on the unit square: div u = 0.2 + 0.3 pi cos(pi z) sin(pi x)."""
    return np.array([1.0 + 0.2 * x, 0.3 * np.sin(PI * x) * np.sin(PI * z)])


def _phi_t(x, z, t):
    return 0.6 + 0.05 * np.sin(2 * PI * (x - t)) * np.cos(PI * z)


def _source(x, z, t):
    """s = d phi/dt + div(phi u) for the exact phi and velocity above."""
    ph = _phi_t(x, z, t)
    dpt = -0.05 * 2 * PI * np.cos(2 * PI * (x - t)) * np.cos(PI * z)
    dpx = 0.05 * 2 * PI * np.cos(2 * PI * (x - t)) * np.cos(PI * z)
    dpz = -0.05 * PI * np.sin(2 * PI * (x - t)) * np.sin(PI * z)
    u = _vel(x, z)
    div = 0.2 + 0.3 * PI * np.sin(PI * x) * np.cos(PI * z)
    return dpt + u[0] * dpx + u[1] * dpz + ph * div


def solve_transport_mms(n: int, T: float = 0.25, cfl: float = 0.4, order: int = 1):
    """FV transport (``order`` 1: upwind, 2: limited MUSCL with Heun's step) with the CCR face fluxes of
    an interpolated velocity, to time T. The source and the inflow values are taken at each step's
    midpoint time, which Heun's step needs for its second order (the plow's inflow value is constant).

    Returns h, the L1 error of the element averages at T (against the exact cell means) and the
    mass balance defect |M(T) - M(0) - (in - out) - int source| / M(0) (round-off)."""
    from .discrete import Discretisation
    from .mesh import rectangle_mesh
    from .transport import Transport

    m = rectangle_mesh(n, n)
    D = Discretisation(m, intorder=4)
    u = D.velocity_dofs(lambda x: _vel(x[0], x[1]))
    F = D.face_fluxes(u)
    tr = Transport(m, order)
    X, Z = D.xq
    cell_mean = lambda fun: (fun * D.w).sum(1) / D.area
    phi = cell_mean(_phi_t(X, Z, 0.0))
    # inflow values at boundary facet midpoints (exact), updated each step
    mid = 0.5 * (m.p[:, m.facets[0]] + m.p[:, m.facets[1]])
    dt = tr.max_dt(F, cfl)
    nsteps = int(np.ceil(T / dt))
    dt = T / nsteps
    M0 = np.sum(phi * tr.area)
    t = 0.0
    tot_out = tot_in = src = 0.0
    for _ in range(nsteps):
        s = cell_mean(_source(X, Z, t + 0.5 * dt))
        phi, o, i = tr.step(phi, F, dt, _phi_t(mid[0], mid[1], t + 0.5 * dt), source=s)
        tot_out += o
        tot_in += i
        src += dt * np.sum(s * tr.area)
        t += dt
    exact = cell_mean(_phi_t(X, Z, T))
    err = np.sum(np.abs(phi - exact) * tr.area)
    defect = abs(np.sum(phi * tr.area) - M0 - tot_in + tot_out - src) / M0
    return {"h": 1.0 / n, "e_L1": err, "mass_defect": defect, "steps": nsteps}


# -- Bagnold: steady uniform mu(I) flow down an incline -------------------------------------------

class BagnoldProblem:
    """A strip 0 < x < w, 0 < z < 1 (layer thickness 1, z normal to the slope), gravity
    phi (sin a, -cos a) in units of rho_s g; no slip on the base, traction-free surface, u_z = 0 on the
    sides with the lithostatic normal traction p = phi cos a (1 - z) imposed there (the exact side
    load of a uniform flow; the velocity is free). Quacks like PlowProblem for :class:`ALG2`."""

    def __init__(self, nz, angle_deg, phi=0.6, width=0.25):
        from skfem import FacetBasis, LinearForm

        from .discrete import Discretisation
        from .mesh import rectangle_mesh

        nx = max(1, int(round(width * nz)))
        self.mesh = rectangle_mesh(nx, nz, 0.0, width, 0.0, 1.0)
        self.disc = D = Discretisation(self.mesh, intorder=4)
        self.h = 1.0 / nz
        self.alpha = np.radians(angle_deg)
        self.phi = phi
        self.wall_friction = 0.0
        eps = 1e-9
        base = D.dofs_where(lambda x: np.abs(x[1]) < eps)
        sides_z = D.dofs_where(lambda x: (np.abs(x[0]) < eps) | (np.abs(x[0] - width) < eps), 1)
        self.dirichlet = np.unique(np.concatenate([base, sides_z]))
        self.u_dir_full = np.zeros(D.nu)
        self.u_dir = np.zeros(self.dirichlet.size)
        self.zq = D.xq[1] - 1.0  # depth below the surface is -zq
        self.plate_zq = np.zeros((0, 1))
        self.plate_w = np.zeros((0, 1))
        self.toe_x = np.zeros(0, dtype=int)
        self.force_dofs = np.zeros(0, dtype=int)  # no plate: forces() reads no row of the reaction
        ca = np.cos(self.alpha)
        sides = FacetBasis(self.mesh, D.ub.elem, facets=self.mesh.facets_satisfying(
            lambda x: (np.abs(x[0]) < eps) | (np.abs(x[0] - width) < eps)), intorder=6)

        @LinearForm
        def side_load(v, w):
            p = phi * ca * (1.0 - w.x[1])
            return -p * (v[0] * w.n[0] + v[1] * w.n[1])

        self.side = side_load.assemble(sides)

    def body_force(self, phi_el):
        return self.disc.body_force(phi_el * np.sin(self.alpha), -phi_el * np.cos(self.alpha)) + self.side

    def forces(self, R):
        return 0.0, 0.0


def bagnold_exact(z, angle_deg, mu_s, mu_2, I0, c_I, phi=0.6):
    """u(z) = (2/3) (I_a / c_I) sqrt(phi cos a) [1 - (1 - z)^(3/2)], I_a = I0 (tan a - mu_s)/(mu_2 - tan a);
    flux = (2/5) (I_a / c_I) sqrt(phi cos a). Units: layer thickness, sqrt(g h)."""
    ta = np.tan(np.radians(angle_deg))
    Ia = I0 * (ta - mu_s) / (mu_2 - ta)
    C = Ia / c_I * np.sqrt(phi * np.cos(np.radians(angle_deg)))
    return (2.0 / 3.0) * C * (1.0 - (1.0 - z) ** 1.5), 0.4 * C


def solve_bagnold(nz, angle_deg=24.0, mu_s=0.38, mu_2=0.64, I0=0.279, c_I=1 / 30.0, tol=1e-7, max_iter=20000):
    """ALG2 (delta = 0, exact mu(I)) on the strip; returns the relative errors of the surface speed,
    of the flux and the max profile error, with the iteration count."""
    from .alg2 import ALG2
    from .law import Law

    pb = BagnoldProblem(nz, angle_deg)
    law = Law(mu_s, mu_2, I0, 0.6, 0.0, 0.0, c_I)
    s = ALG2(pb, law, r0=1.0, relax=0.5, tol=tol, max_iter=max_iter, phi_ref=0.6)
    st, info = s.solve(np.full(pb.disc.nel, 0.6), s.initial_state(), dilatancy=False)
    D = pb.disc
    u = st["u"]
    X, Z = D.xq
    uq = np.asarray(D.ub.interpolate(u))[0]
    ue, flux_e = bagnold_exact(Z, angle_deg, mu_s, mu_2, I0, c_I)
    width = pb.mesh.p[0].max()
    flux = np.sum(uq * D.w) / width
    top = np.flatnonzero(np.isclose(D.ub.doflocs[1], 1.0))
    top = top[np.isin(top, D.ub.nodal_dofs[0]) | np.isin(top, D.ub.facet_dofs[0])]
    us = u[top].mean()
    us_e = bagnold_exact(np.array(1.0), angle_deg, mu_s, mu_2, I0, c_I)[0]
    return {"nz": nz, "e_surface": abs(us - us_e) / us_e, "e_flux": abs(flux - flux_e) / flux_e,
            "e_profile_max": float(np.max(np.abs(uq - ue)) / us_e), "iterations": info["iterations"],
            "converged": info["converged"]}


def solve_rankine_wall(tol, anderson=0, held=True, h=0.1, max_iter=20000, check_every=10):
    """One ALG2 solve of the retaining-wall scene at mesh size ``h`` (in d), with the yield pressure held at
    Rankine's mean stress p = 2 ρ g |z| (``held``: the plow's held-pressure step, a convex problem with one
    stress field) or relaxed towards the computed pressure inside the iteration (δ = 1e-4, the quasi-static
    checks' mode), its convergence tested every ``check_every`` iterations. Returns (info, F_Rankine) with
    F_Rankine = ½ K_p ρ g d² in the plow's units; used by tests/fem/test_anderson.py, tests/fem/test_alg2_check.py
    and validation/bench_anderson.py."""
    from csplow import load_scene

    from .alg2 import ALG2
    from .law import Law
    from .problem import PlowProblem

    sc = load_scene("retaining-wall")
    pb = PlowProblem(h=h, grading=4.0, length=3.0, depth=sc.bed.depth / sc.plate.depth, tip_ratio=8.0)
    law, phi0 = Law.from_scene(sc), sc.material.phi0
    s = ALG2(pb, law, r0=1.0, tol=tol, max_iter=max_iter, phi_ref=phi0, delta=0.0 if held else 1e-4,
             anderson=anderson, check_every=check_every)
    st = s.initial_state()
    if held:
        s.lag_pressure = True
        st["py"] = 2.0 * phi0 * np.maximum(-pb.zq, 0.0)
    _, info = s.solve(np.full(pb.disc.nel, phi0), st)
    return info, 0.5 * phi0 * (1 + law.mu_s) / (1 - law.mu_s)
