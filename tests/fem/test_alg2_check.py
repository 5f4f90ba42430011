"""ALG2's convergence test and the operators it uses (csplow.fem.alg2).

The plate force is computed on the reaction's plate rows alone, and the 'smooth' yield pressure by one
precomputed operator: both must be the full computations' values to round-off. The convergence test may run
every iteration (fem.check_every = 1): it must then stop at the first iteration where the criterion of the
10-iteration cadence holds, i.e. no later than that cadence and at most 9 iterations earlier, at the same
tolerance of the force.
"""

import numpy as np
import pytest

from csplow import load_scene
from csplow.errors import InputError
from csplow.fem.alg2 import ALG2, SmoothPressure
from csplow.fem.law import Law
from csplow.fem.problem import PlowProblem
from csplow.fem.verification import solve_rankine_wall


@pytest.fixture(scope="module")
def wall():
    sc = load_scene("retaining-wall")
    pb = PlowProblem(h=0.2, grading=4.0, length=3.0, depth=sc.bed.depth / sc.plate.depth, tip_ratio=8.0)
    return pb, Law.from_scene(sc), sc.material.phi0


def test_smooth_yield_pressure_is_the_vertex_average_interpolated(wall):
    """The operator equals its three steps (element means, vertex averages, P1 interpolation with
    scikit-fem) to 1e-13 of the pressure's size, for a random P1DG pressure."""
    from skfem import Basis, ElementTriP1

    pb, _, _ = wall
    D, m = pb.disc, pb.mesh
    p = np.random.default_rng(1).normal(size=D.np_)
    pe = (D.pressure(p) * D.w).sum(1) / D.area
    cnt = np.bincount(m.t.ravel(), minlength=m.p.shape[1])
    pv = np.bincount(m.t.ravel(), weights=np.repeat(pe[None, :], 3, axis=0).ravel(), minlength=m.p.shape[1]) / cnt
    expected = np.asarray(Basis(m, ElementTriP1(), quadrature=D.ub.quadrature).interpolate(pv))
    got = (SmoothPressure(D, m) @ p).reshape(D.nel, D.nq)
    assert np.max(np.abs(got - expected)) < 1e-13 * np.max(np.abs(p))


def test_plate_force_from_its_rows_is_the_full_reactions(wall):
    """After 40 ALG2 iterations (an unconverged state: every term of the reaction non-zero) the forces
    from the plate's rows, with and without the toe's, equal those of the whole reaction vector to 1e-12
    (relative)."""
    pb, law, phi0 = wall
    D = pb.disc
    s = ALG2(pb, law, tol=1e-12, max_iter=40, phi_ref=phi0, delta=1e-3)
    st, _ = s.solve(np.full(D.nel, phi0), s.initial_state())
    f = pb.body_force(np.full(D.nel, phi0))
    sig = st["lam"] + s.r * (D.strain(st["u"]) - st["q"])
    R = D.stress_load(sig) - D.B.T @ st["p"] - f
    Fx, Fz = pb.forces(R)
    Fx_toe = Fx + float(R[pb.toe_x].sum())
    got = s.force(st["u"], st["p"], st["q"], st["lam"], f)
    got_toe = s.force(st["u"], st["p"], st["q"], st["lam"], f, toe=True)[0]
    assert pb.toe_x.size > 0 and Fx_toe != Fx
    # the smooth wall carries no vertical force: F_z is round-off of the size of F_x's
    np.testing.assert_allclose([got[0], got_toe], [Fx, Fx_toe], rtol=1e-12, atol=0)
    assert abs(got[1] - Fz) < 1e-12 * abs(Fx)


def test_wall_normal_stress_from_the_reaction_is_exact_for_a_hydrostatic_bed(wall):
    """A bed at rest under its weight, sigma = -p I with p = phi0 (-z) (u = 0: the reaction's body force and
    pressure terms alone), presses on the plate with sigma_n = phi0 (-z). The consistent traction ('reaction')
    gives it at the plate's quadrature points to 1e-12 of its largest value -- row-sum lumping is exact for a
    linear traction on P2 edges of any length -- except on the lowest facet, where the toe takes its
    neighbour's value; the element means ('element') read it a third of an element off the wall's depth,
    constant per facet: an error of the order of phi0 h / 2."""
    pb, law, phi0 = wall
    D = pb.disc
    u, q, lam = np.zeros(D.nu), np.zeros((2, D.nel, D.nq)), np.zeros((2, D.nel, D.nq))
    p = phi0 * -D.pb.doflocs[1]
    f = pb.body_force(np.full(D.nel, phi0))
    exact = phi0 * -pb.plate_zq
    lowest = np.argmin(pb.plate_zq.mean(axis=1))
    off_toe = np.arange(exact.shape[0]) != lowest
    got = {}
    for w in ("reaction", "element"):
        s = ALG2(pb, law, phi_ref=phi0, wall_normal=w)
        got[w] = s.wall_normal_stress(u, p, q, lam, s._yield_pressure(p), f)
    assert got["reaction"].shape == exact.shape
    np.testing.assert_allclose(got["reaction"][off_toe], exact[off_toe], rtol=0, atol=1e-12 * exact.max())
    err_el = np.abs(got["element"] - exact).max()
    assert 0.05 * phi0 * pb.h < err_el < phi0 * pb.h
    with pytest.raises(ValueError, match="wall_normal"):
        ALG2(pb, law, wall_normal="nodal")


@pytest.fixture(scope="module")
def cadences():
    """The held-pressure Rankine solve (h = 0.1 d) at tolerance 1e-4, tested every 10 and every iteration."""
    return {c: solve_rankine_wall(1e-4, check_every=c) for c in (10, 1)}


def test_checked_every_iteration_it_stops_within_the_last_ten(cadences):
    (i10, _), (i1, _) = cadences[10], cadences[1]
    assert i10["converged"] and i1["converged"]
    assert i10["iterations"] % 10 == 0
    assert i10["iterations"] - 10 < i1["iterations"] <= i10["iterations"]
    # every check of the finer cadence before it stopped failed the criterion
    assert all(res >= 1e-4 or dF >= 1e-4 for _, res, dF, _ in i1["history"][:-1])


def test_checked_every_iteration_the_force_is_within_the_tolerance(cadences):
    """Both forces are Rankine's to 2 % (the h = 0.1 d level's discretisation error, tests/fem/test_anderson.py)
    and each other's to 5 x the tolerance (the criterion bounds the drift per 50 iterations by it)."""
    (i10, F_R), (i1, _) = cadences[10], cadences[1]
    for info in (i10, i1):
        assert abs(info["F_x"] - F_R) / F_R < 0.02
    assert abs(i1["F_x"] - i10["F_x"]) / i10["F_x"] < 5e-4


def test_a_cadence_that_does_not_divide_the_drift_span_is_refused(wall):
    pb, law, phi0 = wall
    with pytest.raises(ValueError, match="check_every 3"):
        ALG2(pb, law, check_every=3)
    sc = load_scene("paper-bulk")
    with pytest.raises(InputError, match="check_every"):
        sc.with_values({"fem.check_every": 3})


def test_the_plow_tests_at_the_scenes_cadence():
    """fem.check_every reaches the plow's ALG2: every 10, each march step stops at a multiple of 10 and at the
    20th iteration at the earliest; every iteration, the steps stop off that grid. (The records differ by the
    march's path sensitivity, about 1 % here: validation/bench_alg2_check.py weighs it against the tolerance's.)"""
    from csplow.fem import run

    base = load_scene("paper-bulk").with_values({"model": "fem", "fem.mesh_h": 0.14, "fem.max_steps": 3})
    its = {}
    for c in (10, 1):
        rec = []
        run(base.with_values({"fem.check_every": c}), on_step=lambda s: rec.append(int(s.info["iterations"])))
        its[c] = rec[1:]
    assert all(i % 10 == 0 and i >= 20 for i in its[10])
    assert any(i % 10 for i in its[1])
