"""The moving top (csplow.fem.surface): GCL, conservation on a moving mesh, kinematic update, spill cap.

Velocity fluxes are the exact fluxes of linear fields (F = u(midpoint) . n L for a straight facet), so
every check is against round-off or an exact solution.
"""

import numpy as np
import pytest

from csplow.fem.surface import (ALETransport, MovingTop, facet_orientation, kinematic_update, spill_facets,
                                top_facets)


def grid(nx=16, nz=12, length=2.0, depth=1.5, **kw):
    return MovingTop(np.linspace(0.0, length, nx + 1), np.linspace(-depth, 0.0, nz + 1), **kw)


def linear_fluxes(mesh, u):
    """int_F u.n out of f2t[0] for a linear velocity u(x) (exact: midpoint rule)."""
    p, f = mesh.p, mesh.facets
    a, b = p[:, f[0]], p[:, f[1]]
    s = facet_orientation(mesh)
    ux, uz = u(0.5 * (a + b))
    return s * (ux * (b[1] - a[1]) - uz * (b[0] - a[0]))


def mesh_at(m0, p):
    """The mesh m0 with its nodes at p (same connectivity)."""
    from skfem import MeshTri

    return MeshTri(p, m0.t)


def setup(top):
    m0 = top.mesh()
    tf = top_facets(m0, top.top_nodes)
    return m0, tf, ALETransport(m0, tf)


def test_swept_areas_close_the_gcl():
    """|K^{n+1}| - |K^n| = sum of the swept areas of K's facets, to round-off, for any column motion."""
    top = grid(hinge=-1.0)
    m0, _, ale = setup(top)
    p0 = top.points(0.05 * np.cos(2.0 * top.xs))
    p1 = top.points(0.2 * np.sin(3.0 * top.xs) - 0.1)
    S = ale.swept(p0, p1)
    L, R, I = ale.left, ale.right, ale.interior
    net = np.bincount(L, weights=S, minlength=ale.nel) - np.bincount(R[I], weights=S[I], minlength=ale.nel)
    assert np.max(np.abs(ale.area(p1) - ale.area(p0) - net)) < 1e-15
    # nodes below the hinge (the plate tip) stay where they are
    below = top.p_ref[1] <= -1.0
    assert np.array_equal(p1[:, below], top.p_ref[:, below])


def test_uniform_phi_stays_uniform_on_a_moving_mesh():
    """GCL test: a divergence-free flow (shear u = (-1 + 0.3 z, 0)) and a mesh whose surface moves
    regardless of the flow: uniform phi (= the inflow value) stays uniform to round-off."""
    top = grid(hinge=-1.0)
    m0, _, ale = setup(top)
    u = lambda x: (-1.0 + 0.3 * x[1], 0.0 * x[0])
    phi = np.full(ale.nel, 0.6)
    p0 = m0.p
    for k in range(8):
        p1 = top.points(0.15 * np.sin(3.0 * top.xs + k))
        F = linear_fluxes(mesh_at(m0, p0), u)
        phi, acc = ale.advance(phi, F, 0.05, p0, p1, 0.6, cfl=0.5)
        p0 = p1
    assert np.max(np.abs(phi - 0.6)) < 1e-13


def test_solid_conserved_on_a_moving_mesh():
    """A compressible flow (div u = -0.1), non-uniform phi, a moving surface: the solid changes only
    by the boundary terms, to round-off; the swept volume plus the relative boundary volume equals
    the volume produced (int div u)."""
    top = grid(hinge=-1.0)
    m0, _, ale = setup(top)
    u = lambda x: (-0.5 - 0.2 * x[0], 0.1 * x[1])
    xc, zc = m0.p[0, m0.t].mean(0), m0.p[1, m0.t].mean(0)
    phi = 0.58 + 0.04 * np.exp(-((xc - 1.0) ** 2 + (zc + 0.3) ** 2) / 0.05)
    p0 = m0.p.copy()
    M0 = float(np.sum(phi * ale.area(p0)))
    net = 0.0
    for k in range(10):
        p1 = top.points(0.1 * np.sin(2.0 * top.xs + 0.3 * k))
        F = linear_fluxes(mesh_at(m0, p0), u)
        A0 = ale.area(p0)
        phi, acc = ale.advance(phi, F, 0.04, p0, p1, 0.6, cfl=0.5)
        net += acc["in"] - acc["out"]
        produced = -0.1 * A0.sum() * 0.04  # int div u over the mesh the fluxes were taken on
        vol = (ale.area(p1).sum() - A0.sum()) + acc["vol_out"] - acc["vol_in"]
        assert abs(vol - produced) < 1e-14
        p0 = p1
    assert abs(np.sum(phi * ale.area(p0)) - M0 - net) < 1e-14 * M0


def test_uniform_upward_flow_raises_the_surface_at_its_speed():
    """dh/dt = u_z exactly for a uniform upward velocity (no slope term)."""
    x = np.linspace(0.0, 3.0, 31)
    h = np.zeros_like(x)
    for _ in range(20):
        h, n, capped = kinematic_update(x, h, np.zeros_like(x), np.full_like(x, 0.3), 0.05, inflow=False)
    assert np.max(np.abs(h - 0.3 * 1.0)) < 1e-14 and not capped.any()


@pytest.mark.parametrize("ux", [-1.0, 1.0])
def test_surface_wave_advected_by_uniform_flow(ux):
    """h(x, t) = h0(x - u_x t) for u = (u_x, 0): the upwind update converges at first order, the
    crest travels at u_x and the sub-steps keep |u_x| dt/dx <= cfl."""
    h0 = lambda x: 0.05 * np.exp(-((x - 1.0) / 0.15) ** 2)
    T = 0.4
    errs = []
    for nx in (200, 400):
        x = np.linspace(0.0, 2.0, nx + 1)
        h, n, _ = kinematic_update(x, h0(x), np.full_like(x, ux), np.zeros_like(x), T, inflow=False, cfl=0.9)
        assert n == int(np.ceil(T * nx / 2.0 / 0.9 - 1e-12))
        exact = h0(x - ux * T)
        errs.append(np.abs(h - exact).max())
        assert abs(x[np.argmax(h)] - (1.0 + ux * T)) <= 2.0 / nx + 1e-12
    assert np.log2(errs[0] / errs[1]) > 0.8 and errs[1] < 0.1 * 0.05


def test_inflow_end_stays_undisturbed():
    x = np.linspace(0.0, 1.0, 11)
    h, _, _ = kinematic_update(x, np.zeros_like(x), np.full_like(x, -1.0), np.full_like(x, 0.5), 0.1)
    assert h[-1] == 0.0 and np.all(h[:-1] > 0)


def test_spill_cap_bounds_the_surface_and_counts_what_leaves():
    """Uniform upward flow u = (0, 1) with inflow phi_in through the floor: the surface rises at 1 until
    the spill cap h_sp = 0.25, then stays there and everything the flow lifts above it leaves as spill:
    spilled solid = phi_in L (T - 0.25); the solid balance closes to round-off (non-uniform phi too)."""
    hsp, dt, nsteps, w = 0.25, 0.05, 12, 1.0
    top = grid(nx=10, nz=10, length=1.0, depth=1.5, hinge=-1.0, h_max=hsp)
    m0, tf, ale = setup(top)
    u = lambda x: (0.0 * x[0], w + 0.0 * x[1])
    xc = m0.p[0, m0.t].mean(0)
    for phi0 in (np.full(ale.nel, 0.6), 0.6 + 0.02 * np.sin(7.0 * xc)):
        top.h[:] = 0.0
        phi = phi0.copy()
        p0 = m0.p.copy()
        M0 = float(np.sum(phi * ale.area(p0)))
        net = spilled = 0.0
        for k in range(nsteps):
            F = linear_fluxes(mesh_at(m0, p0), u)
            h, _, capped = kinematic_update(top.xs, top.h, np.zeros(top.xs.size), np.full(top.xs.size, w), dt,
                                            h_max=hsp, inflow=False)
            assert np.all(h <= hsp)
            top.h = h
            p1 = top.points()
            spf = spill_facets(m0, top.top_nodes, capped, tf)
            phi, acc = ale.advance(phi, F, dt, p0, p1, 0.6, cfl=0.5, spill_facets=spf)
            net += acc["in"] - acc["out"]
            spilled += acc["spill"]
            assert acc["top_out"] == pytest.approx(acc["spill"], abs=1e-15)  # all that leaves the top is spill
            p0 = p1
        assert abs(np.sum(phi * ale.area(p0)) - M0 - net) < 1e-14 * M0
        if np.ptp(phi0) == 0.0:
            assert np.max(np.abs(phi - 0.6)) < 1e-13
            assert spilled == pytest.approx(0.6 * 1.0 * (nsteps * dt - hsp / w), rel=1e-12)


def test_moving_top_plow_runs_and_conserves_solid():
    """The plow with fem.top = "moving" (coarsest mesh, 1 step): the surface rises ahead of the plate,
    stays at or below the spill height, is undisturbed at the inflow end, and the solid balance
    (domain + what left - what entered, the spill included) closes to round-off. The solver rebuilt on the
    moved mesh re-factorises the first one's PARDISO handle instead of opening a new one (new handles that
    were never freed held every step's factors: a 6 d run at h = 0.07 d grew to 18 GB and was killed)."""
    from csplow import load_scene
    from csplow.fem import run

    sc = load_scene("paper-bulk").with_values({"model": "fem", "fem.mesh_h": 0.25, "fem.max_steps": 1,
                                               "fem.initial_outer": 2, "fem.top": "moving"})
    seen = []
    r = run(sc, on_step=lambda st: seen.append((st.solver, st.solver.solver.fact, st.solver.solver.fact._ps)))
    (alg0, fact0, ps0), (alg1, fact1, ps1) = seen
    assert alg1 is not alg0 and fact1 is fact0 and (ps1 is ps0 or ps0 is None)
    ex = r.extra
    h = np.array(ex["surface_h_d"])
    assert ex["top"] == "moving" and len(ex["surface_h_history_d"]) == 2
    assert h.max() > 0.05 and h.max() <= sc.bed.spill_height / sc.plate.depth + 1e-15 and h[-1] == 0.0
    assert ex["solid_mass_balance_defect"] < 1e-12
    assert np.isfinite(r.delta_A_over_AP) and np.all(np.isfinite(r.F_x)) and r.cost["remesh_seconds"] > 0
