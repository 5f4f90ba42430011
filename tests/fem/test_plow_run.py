"""The time-dependent plow through the common contract (coarse, a few steps)."""

from pathlib import Path

import numpy as np
import pytest

from csplow import load_scene
from csplow.errors import InputError, SimulationError
from csplow.fem import run


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fem_plow")
    sc = load_scene("paper-bulk").with_values(
        {"model": "fem", "fem.mesh_h": 0.1, "fem.max_steps": 3, "fem.output_interval": 0.04})
    return sc, run(sc, out_dir=out), out


def test_result_contract(short_run):
    sc, r, out = short_run
    n = len(r.t)
    assert n == 4 and r.model == "fem"
    assert np.all(np.diff(r.t) > 0) and np.allclose(r.x, sc.plate.speed * r.t)
    # force in N, positive, of the order of the Rankine/wedge scale rho g W d^2
    scale = sc.force_scale
    assert np.all(r.F_x > 1.0 * scale) and np.all(r.F_x < 5.0 * scale)
    assert np.all(np.isfinite(r.theta_deg)) and np.all((r.theta_deg > 20) & (r.theta_deg < 80))
    assert np.all(r.eta_m >= r.x)
    assert r.delta_A_over_AP is not None and np.isfinite(r.delta_A_over_AP)
    for key in ("cpu_seconds", "steps", "newton_iterations", "dofs", "elements", "solve_seconds"):
        assert key in r.cost
    # the initial state stopped settling either at its cap or because the force's geometric remainder
    # (csplow.fem.plow.settling_remainder) fell below the tolerance, and the run says which
    n, rem = r.extra["initial_outer_updates"], r.extra["initial_remainder"]
    assert 3 <= n <= sc.fem.initial_outer
    assert n == sc.fem.initial_outer or (rem is not None and rem < sc.fem.tolerance)
    # one held-pressure residual per update, the first (from the hydrostatic guess) the largest
    res = r.extra["initial_pressure_residuals"]
    assert len(res) == n and all(np.isfinite(res)) and res[0] == max(res)
    # every recorded step says how far its held yield pressure was from its solution's (relative, L2): a few %
    # at this Δt = 0.08 d/v, where the pressure moves between steps
    lag = r.extra["pressure_lag_per_step"]
    assert len(lag) == len(r.t) and all(v is not None and 0.0 <= v < 0.2 for v in lag)


def test_files_written(short_run):
    _, r, out = short_run
    names = {Path(f).name for f in r.files}
    assert {"fem_fields.xdmf", "fem_fields.h5", "fem_spacetime.png", "fem_snapshot_000.png"} <= names
    assert all(Path(f).exists() for f in r.files)
    import meshio

    with meshio.xdmf.TimeSeriesReader(str(out / "fem_fields.xdmf")) as rd:
        points, cells = rd.read_points_cells()
        t, pd, cd = rd.read_data(0)
    assert {"p", "phi", "gamma_dot", "mu_eff", "I"} <= set(cd) and "u" in pd


def test_solid_mass_conserved(short_run):
    """Solid in the domain changes exactly by what entered and left (round-off)."""
    _, r, _ = short_run
    assert r.extra["solid_mass_balance_defect"] < 1e-12


def test_muscl_transport_in_the_plow_conserves_mass(short_run):
    """The second-order transport in the plow: the solid balance closes to round-off; the first step (solved
    before any transport) is the upwind run's to 1e-6 (5e-9 measured: the threaded solves' round-off), and the forces stay within 2 % of it over three
    steps (the schemes differ by the upwind diffusion only)."""
    sc, r_up, _ = short_run
    r = run(sc.with_values({"fem.transport": "muscl"}), out_dir=None)
    assert r.extra["solid_mass_balance_defect"] < 1e-12
    assert abs(r.F_x[0] / r_up.F_x[0] - 1.0) < 1e-6
    assert np.all(np.abs(r.F_x / r_up.F_x - 1.0) < 0.02)


def test_midpoint_coupling_in_the_plow(short_run):
    """The midpoint coupling (csplow.fem.coupling) in the plow: the solid balance closes to round-off with its half
    step's transport left out of the accounts, and each step counts both solves' iterations (more than the
    staggered step's). Its first solve is the staggered one's but for the dilatancy made implicit over Δt/2 instead
    of Δt (forces within 0.1 %; 3·10⁻⁴ measured). After it, the midpoint step moves the force the way refining Δt
    moves the staggered step's, and at least as far as halving Δt does (at x = 0.08, 0.16, 0.24 d: staggered 2.885,
    2.839, 2.807 at Δt = 0.08 d/v, 2.844, 2.763, 2.710 at 0.04; midpoint at 0.08: 2.760, 2.722, 2.652 ρgWd²). No
    limit is asserted: this is the local law, whose band is the mesh's and whose force has no converged limit in Δt
    at h = 0.1 d (it falls by 3 % per halving down to Δt = 0.01 d/v)."""
    sc, r_st, _ = short_run
    r = run(sc.with_values({"fem.coupling": "midpoint"}), out_dir=None)
    half = run(sc.with_values({"fem.time_step": 0.5 * sc.fem.time_step, "fem.max_steps": 6}), out_dir=None)
    assert r.extra["solid_mass_balance_defect"] < 1e-12
    assert sum(r.extra["iterations_per_step"][:-1]) > sum(r_st.extra["iterations_per_step"][:-1])
    assert abs(r.F_x[0] / r_st.F_x[0] - 1.0) < 1e-3
    assert np.all(half.F_x[2::2] < r_st.F_x[1:]), (half.F_x[2::2], r_st.F_x[1:])
    assert np.all(r.F_x[1:] <= half.F_x[2::2]), (r.F_x[1:], half.F_x[2::2])


def test_bad_setting_is_input_error():
    sc = load_scene("paper-bulk").with_values({"model": "fem"})
    with pytest.raises(InputError, match="fem.mesh_h"):
        sc.with_values({"fem.mesh_h": -1.0})
    with pytest.raises(InputError, match="fem.method"):
        sc.with_values({"fem.method": "newton"})
    # a setting that only means something with another: refused before anything runs or is written
    with pytest.raises(InputError, match="fem.creep_dilates = false needs fem.rheology = 'nonlocal'"):
        run(sc.with_values({"fem.creep_dilates": False}), out_dir=None)
    with pytest.raises(InputError, match="fem.inertia = 1 needs fem.top = 'fixed'"):
        run(sc.with_values({"fem.inertia": 1.0, "fem.top": "moving"}), out_dir=None)
    with pytest.raises(InputError, match="fem.seed_band_angle = 5 deg"):
        run(sc.with_values({"fem.seed_band_angle": 5.0}), out_dir=None)
    with pytest.raises(InputError, match="fem.filter_weight = 2 weights a filter that is off"):
        run(sc.with_values({"fem.filter_weight": 2.0}), out_dir=None)
    with pytest.raises(InputError, match="fem.filter_dilatancy = 'local' chooses for a filter that is off"):
        run(sc.with_values({"fem.filter_dilatancy": "local"}), out_dir=None)
    with pytest.raises(InputError, match="fem.transport = 'muscl' needs fem.top = 'fixed'"):
        run(sc.with_values({"fem.transport": "muscl", "fem.top": "moving"}), out_dir=None)
    with pytest.raises(InputError, match="fem.coupling = 'midpoint' needs fem.top = 'fixed' and fem.inertia = 0"):
        run(sc.with_values({"fem.coupling": "midpoint", "fem.top": "moving"}), out_dir=None)
    with pytest.raises(InputError, match="got top = 'fixed', inertia = 1"):
        run(sc.with_values({"fem.coupling": "midpoint", "fem.inertia": 1.0}), out_dir=None)
    with pytest.raises(InputError, match="fem.coupling"):
        sc.with_values({"fem.coupling": "trapezoidal"})
    with pytest.raises(InputError, match="fem.cfl = 0.9 with fem.transport = 'muscl'"):
        run(sc.with_values({"fem.transport": "muscl", "fem.cfl": 0.9}), out_dir=None)


@pytest.mark.parametrize("theta", [30.0, 45.0, 60.0])
def test_seeded_band_is_the_strip_from_the_tip_to_the_surface(theta):
    """The seeded critical-state band is the strip of width w about the line from the tip at θ, between the
    tip's depth and the surface, less its corner behind the plate: area w/sin θ − w²/(8 sin θ cos θ). The
    elements are picked by their centroids, so the area is the strip's to O(h w) on each of its two edges:
    within 6 % at h = 0.05 d (at 45° the grid's diagonals run along the edges: −4.7 %), 0.3 % at h = 0.025 d.
    Outside it the bed keeps φ0, inside it is at φc exactly."""
    from csplow.fem.plow import seeded_bed
    from csplow.fem.problem import PlowProblem

    w, th = 0.3, np.radians(theta)
    exact = w / np.sin(th) - w**2 / (8.0 * np.sin(th) * np.cos(th))
    for h, tol in ((0.05, 0.06), (0.025, 0.003)):
        prob = PlowProblem(h=h)
        phi = seeded_bed(prob, 0.63, 0.603, theta, w)
        band = phi == 0.603
        assert np.all(phi[~band] == 0.63)
        assert prob.disc.area[band].sum() == pytest.approx(exact, rel=tol), (theta, h)
    assert np.all(seeded_bed(prob, 0.63, 0.603) == 0.63)  # no angle, no band


def test_unconverged_step_raises():
    sc = load_scene("paper-bulk").with_values({"model": "fem", "fem.mesh_h": 0.125, "fem.max_iterations": 20,
                                                "fem.max_steps": 1})
    with pytest.raises(SimulationError, match="did not converge"):
        run(sc)


def test_a_stalled_step_is_reported_with_its_floor(monkeypatch):
    """A tolerance below what ALG2 reaches stops the step once its residual has not fallen enough over the
    stall window, long before fem.max_iterations, and the error names the floor, which lies above the
    tolerance. The criterion is made strict here (a halving in 30 iterations, where the solver's is 1 % in
    2000) so that the stall comes within seconds; at 1 % in 30 iterations this mesh stalls at 7e-7 after
    10 810 iterations (two minutes), and with the solver's criterion h = 0.1 d at phi0 - phi_c = +0.027 at
    1.0e-3 after 2120 (docs/localisation.md "And how much is the solver's tolerance")."""
    import re

    from csplow.fem import alg2

    monkeypatch.setattr(alg2, "STALL_WINDOW", 30)
    monkeypatch.setattr(alg2, "STALL_DROP", 0.5)
    sc = load_scene("paper-bulk").with_values({"model": "fem", "fem.mesh_h": 0.125, "fem.tolerance": 1e-9,
                                                "fem.max_iterations": 20000, "fem.max_steps": 1,
                                                "fem.initial_outer": 1})
    with pytest.raises(SimulationError, match="residual stalls at") as err:
        run(sc)
    msg = str(err.value)
    floor = float(re.search(r"stalls at ([0-9.e+-]+)", msg).group(1))
    stopped = int(re.search(r"stopped at (\d+)", msg).group(1))
    assert floor > 1e-9 and stopped < 20000, msg


def test_accelerated_settling_approaches_the_held_pressure_faster():
    """fem.initial_anderson: Anderson-accelerated pressure updates of the initial state (csplow.fem.alg2.HeldPressure)
    against the plain relaxed ones, ten updates each from the same hydrostatic guess on a coarse mesh. The plain
    updates contract steadily (the relaxed residual ‖T(x) − x‖/‖T(x)‖ falls every update, to 0.052 here); the
    accelerated ones reach 0.02, less than 0.6 of it. Neither settles: on this scene at h = 0.2 and 0.14 d both go
    on swinging over 60 updates
    (docs/localisation.md, "The first solve settled")."""
    res = {}
    for m in (0, 3):
        sc = load_scene("paper-bulk").with_values({"model": "fem", "fem.mesh_h": 0.25, "fem.max_steps": 1,
                                                   "fem.initial_anderson": m, "fem.initial_outer": 10,
                                                   "fem.initial_settling": "all"})
        r = run(sc)
        assert r.extra["initial_outer_updates"] == 10
        res[m] = np.array(r.extra["initial_pressure_residuals"])
    assert np.all(np.diff(res[0]) < 0)
    assert res[3][-1] < 0.6 * res[0][-1]
