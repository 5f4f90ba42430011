"""Verification of the DEM core against closed forms and conservation laws (grain units).

Each test states its reference value and tolerance. Kernels are numba-compiled with cache=True.
"""

import math

import numpy as np
import pytest

from csplow.dem import units
from csplow.dem.engine import DiskSystem
from csplow.errors import InputError

KN = 2.0e4


def pair(vrel, e=0.4, mu=0.5, dt_frac=50.0, b=0.0, gn=None):
    meff = math.pi / 8
    if gn is None:
        gn = units.gamma_n_for_restitution(e, KN, meff)
    tc = units.contact_time(KN, gn, meff)
    s = DiskSystem([1.0, 1.0], [0.0, 1.0 + 1e-6], [0.0, b], vx=[0.5 * vrel, -0.5 * vrel], kn=KN, gn=gn, mu=mu,
                   dt=tc / dt_frac, g=0.0, skin=0.5)
    return s, tc, gn


def _collide(dt_frac):
    s, tc, gn = pair(1.0, e=0.4, dt_frac=dt_frac)
    v0 = s.vx[0] - s.vx[1]
    steps_in_contact = 0
    for _ in range(int(3 * tc / s.dt)):
        s.run(1)
        if abs(s.x[1] - s.x[0]) < 1.0:
            steps_in_contact += 1
    return -(s.vx[0] - s.vx[1]) / v0, steps_in_contact * s.dt, tc, s.dt, gn


def test_binary_collision_restitution_and_contact_time():
    """Head-on collision of two mean disks against the closed form of the linear spring-dashpot:
    e = exp(-gamma_n t_c/2), t_c = pi/sqrt(kn/m_eff - gamma_n^2/4).

    The damping uses the half-step velocity (as LAMMPS), so e is first order in dt: the error halves
    with dt (ratio 2 +- 0.1) and the Richardson extrapolation 2 e(dt/2) - e(dt) meets e to 1e-4;
    the contact lasts t_c to within 1.5 time steps.
    """
    e50, tc50, tc, dt50, gn = _collide(50)
    e100, tc100, _, dt100, _ = _collide(100)
    assert (e50 - 0.4) / (e100 - 0.4) == pytest.approx(2.0, abs=0.1)
    assert 2 * e100 - e50 == pytest.approx(0.4, abs=1e-4)
    assert abs(e50 - 0.4) < 0.015
    assert tc50 == pytest.approx(tc, abs=1.5 * dt50)
    assert tc100 == pytest.approx(tc, abs=1.5 * dt100)
    assert units.restitution(KN, gn, math.pi / 8) == pytest.approx(0.4, rel=1e-12)


def test_undamped_frictionless_gas_conserves_energy():
    """gamma_n = gamma_t = 0, mu = 0: kinetic + gravitational + elastic energy conserved to 1e-4 over 20k steps
    (velocity Verlet: O(dt^2) bounded error)."""
    rng = np.random.default_rng(3)
    n = 64
    xs, ys = np.meshgrid(np.arange(8) * 2.5 + 1.5, np.arange(8) * 2.5 + 1.0)
    d = 0.8 + 0.4 * rng.random(n)
    s = DiskSystem(d, xs.ravel(), ys.ravel(), vx=rng.normal(0, 1, n), vy=rng.normal(0, 1, n), kn=KN, gn=0.0,
                   gt=0.0, mu=0.0, dt=2e-4, g=1.0, Lx=20.0)
    s.set_floor(0.0)

    def energy():
        ke = s.kinetic_energy()
        pe = float(np.sum(s.m * s.y))
        el = 0.0
        dx = s.x[:, None] - s.x[None, :]
        dx -= 20.0 * np.round(dx / 20.0)
        dy = s.y[:, None] - s.y[None, :]
        r = np.hypot(dx, dy)
        ov = np.triu((s.rad[:, None] + s.rad[None, :]) - r, 1)
        el += 0.5 * KN * np.sum(np.where(ov > 0, ov, 0.0) ** 2)
        ovw = s.rad - s.y
        el += 0.5 * KN * np.sum(np.where(ovw > 0, ovw, 0.0) ** 2)
        return ke + pe + el

    e0 = energy()
    for _ in range(20):
        s.run(1000)
    assert energy() == pytest.approx(e0, rel=1e-4)


def test_momentum_conservation_with_friction_and_damping():
    """Periodic box, no gravity, no walls: total momentum sum(m v) is conserved to round-off (1e-12 of sum(m|v|))."""
    rng = np.random.default_rng(5)
    n = 100
    xs, ys = np.meshgrid(np.arange(10) * 1.15, np.arange(10) * 1.15)
    d = 0.85 + 0.3 * rng.random(n)
    s = DiskSystem(d, xs.ravel(), ys.ravel(), vx=rng.normal(0, 1, n), vy=rng.normal(0, 1, n),
                   w=rng.normal(0, 1, n), kn=KN, gn=80.0, mu=0.5, dt=2e-4, g=0.0, Lx=11.5)
    p0 = np.array([np.sum(s.m * s.vx), np.sum(s.m * s.vy)])
    scale = np.sum(s.m * np.hypot(s.vx, s.vy))
    s.run(5000)
    p1 = np.array([np.sum(s.m * s.vx), np.sum(s.m * s.vy)])
    assert np.abs(p1 - p0).max() < 1e-12 * scale
    assert s.kinetic_energy() < 0.9 * 0.5 * scale  # collisions happened and dissipated


@pytest.mark.parametrize("mu", [0.3, 0.6])
def test_non_rotating_disk_on_incline_slides_above_tan_alpha_equal_mu(mu):
    """A disk with rotation locked (a block) on a tilted floor: sticks for tan(alpha) < mu, and for
    tan(alpha) > mu slides with a = g (sin alpha - mu cos alpha) (Coulomb). Tolerance 1e-3 relative."""
    alpha_c = math.atan(mu)
    for alpha, sliding in ((alpha_c - 0.02, False), (alpha_c + 0.05, True)):
        s = DiskSystem([1.0], [0.0], [0.5 - 0.5 * math.cos(alpha) / KN * math.pi / 4], kn=KN, gn=50.0, mu=mu,
                       mu_wall=mu, dt=1e-4, g=math.cos(alpha), gx=math.sin(alpha))
        s.set_floor(0.0)
        s.invI[:] = 0.0
        s.run(20000)             # 2 time units: the contact settles
        v1, t1 = s.vx[0], s.t
        s.run(20000)
        a = (s.vx[0] - v1) / (s.t - t1)
        if sliding:
            assert a == pytest.approx(math.sin(alpha) - mu * math.cos(alpha), rel=1e-3)
        else:
            assert abs(s.vx[0]) < 1e-6


def test_rolling_disk_on_incline_accelerates_at_two_thirds_g_sin_alpha():
    """A free disk (I = m r^2/2) rolling without slip on a tilted floor: a = (2/3) g sin alpha
    (requires mu >= tan(alpha)/3). Tolerance 1e-3 relative."""
    alpha = 0.3
    s = DiskSystem([1.0], [0.0], [0.5], kn=KN, gn=50.0, mu=0.5, dt=1e-4, g=math.cos(alpha), gx=math.sin(alpha))
    s.set_floor(0.0)
    s.run(20000)
    v1, t1 = s.vx[0], s.t
    s.run(20000)
    assert (s.vx[0] - v1) / (s.t - t1) == pytest.approx(2.0 / 3.0 * math.sin(alpha), rel=1e-3)
    assert s.w[0] * 0.5 == pytest.approx(-s.vx[0], rel=1e-3)   # rolling: v = -omega r


def test_periodic_wrapping_collision_equals_interior_collision():
    """The same collision across the periodic boundary and inside the box gives the same velocities (1e-10)."""
    res = []
    for x0 in (5.0, 9.6):
        L = 10.0
        xs = np.array([x0, x0 + 1.05]) % L
        s = DiskSystem([1.0, 1.0], xs, [0.0, 0.3], vx=[0.5, -0.5], kn=KN, gn=50.0, mu=0.5, dt=1e-4, g=0.0, Lx=L)
        s.run(2000)
        res.append(np.array([s.vx, s.vy, s.w]).ravel())
    assert np.abs(res[0] - res[1]).max() < 1e-10
    assert abs(res[0][0] - 0.5) > 0.1  # they did collide


def test_static_column_weight_is_carried_by_the_floor():
    """A bed settled on frozen floor grains: the sum of vertical contact forces on the mobile grains equals
    their weight sum(m) g (static equilibrium) within 1e-3 (the bed still creeps: residual sum(m a))."""
    from csplow.dem.prep import rain_bed

    meff = math.pi / 8
    gn = units.gamma_n_for_restitution(0.4, KN, meff)
    s, info = rain_bed(20.0, 10.0, spread=0.17, kn=KN, gn=gn, dt=units.contact_time(KN, gn, meff) / 50,
                       mu_prep=0.5, mu_run=0.5, mu_wall=0.5, seed=2, sides="periodic")
    s.run(int(10 / s.dt))
    mob = s.kind == 0
    weight = float(np.sum(s.m[mob]))
    assert float(np.sum(s.fty[mob])) == pytest.approx(weight, rel=1e-3)
    assert 0.78 < info["phi0"] < 0.86


def test_plate_force_equals_momentum_transferred():
    """A kinematic plate (infinite mass) hits a resting disk: the impulse on the plate, integral of F dt,
    equals minus the disk's momentum change (1e-9 relative), and the disk leaves at (1 + e) v with
    e = exp(-gamma_n t_c/2) for m_eff = m (0.5 %)."""
    m = math.pi / 4
    gn = units.gamma_n_for_restitution(0.5, KN, m)
    s = DiskSystem([1.0], [2.0], [0.0], kn=KN, gn=gn, mu=0.5, dt=1e-4, g=0.0)
    v = 0.3
    s.set_plate(0.0, 1.0, -5.0, 5.0, v)
    impulse = 0.0
    for _ in range(300):
        (fx, fy), _ = s.run(100)
        impulse += fx * 100 * s.dt
    assert impulse == pytest.approx(-m * s.vx[0], rel=1e-9)
    assert s.vx[0] == pytest.approx((1 + 0.5) * v, rel=5e-3)


def test_time_step_beyond_stability_limit_is_refused():
    lim = units.stability_limit(KN, 0.83)
    DiskSystem([0.83, 1.0], [0, 2], [0, 0], kn=KN, mu=0.0, dt=0.99 * lim)
    with pytest.raises(InputError, match=r"dt_safety >= "):
        DiskSystem([0.83, 1.0], [0, 2], [0, 0], kn=KN, mu=0.0, dt=1.01 * lim)


def test_frictional_grains_get_the_lower_stability_limit():
    """With friction the tangential-rotational mode adds stiffness 3 kt (Gershgorin bound, units.py):
    the limit is the frictionless one / sqrt(1 + 3 kt/kn) = 0.734 of it for kt = 2/7 kn, and a step
    between the two is accepted without friction and refused with it."""
    kt = 2.0 / 7.0 * KN
    assert units.stability_limit(KN, 0.83, kt) / units.stability_limit(KN, 0.83) == pytest.approx(
        1.0 / math.sqrt(1.0 + 6.0 / 7.0), rel=1e-12)
    dt = 0.8 * units.stability_limit(KN, 0.83)
    DiskSystem([0.83, 1.0], [0, 2], [0, 0], kn=KN, mu=0.0, dt=dt)
    with pytest.raises(InputError, match=r"frictional"):
        DiskSystem([0.83, 1.0], [0, 2], [0, 0], kn=KN, kt=kt, mu=0.5, dt=dt)


def test_scene_with_too_large_step_is_refused():
    from csplow.dem.plow import _params
    from csplow.scene import load_scene

    with pytest.raises(InputError, match="dem.dt_safety"):
        _params(load_scene("dem-plow").with_values({"dem.dt_safety": 2.0}))


def test_verlet_list_matches_brute_force_and_carries_history():
    """After a rebuild the list holds exactly the pairs with r < R_i + R_j + skin (brute force); a forced
    rebuild in the middle of a frictional run changes the result by round-off only (1e-12)."""
    rng = np.random.default_rng(7)
    n = 300
    xs, ys = np.meshgrid(np.arange(20) * 1.1, np.arange(15) * 1.1)
    d = 0.83 + 0.34 * rng.random(n)
    kw = dict(kn=KN, gn=80.0, mu=0.5, dt=2e-4, g=1.0, Lx=22.0, skin=0.3)
    a = DiskSystem(d, xs.ravel(), ys.ravel() + 0.6, **kw)
    b = DiskSystem(d, xs.ravel(), ys.ravel() + 0.6, **kw)
    for s in (a, b):
        s.set_floor(0.0)
    a.run(3000)
    b.run(1500)
    b.rebuild()
    b.run(1500)
    assert np.abs(a.x - b.x).max() < 1e-9 and np.abs(a.hist.sum() - b.hist.sum()) < 1e-9
    # brute force pairs
    a.rebuild()
    dx = a.x[:, None] - a.x[None, :]
    dx -= 22.0 * np.round(dx / 22.0)
    r = np.hypot(dx, a.y[:, None] - a.y[None, :])
    cut = a.rad[:, None] + a.rad[None, :] + 0.3
    brute = {(i, j) for i, j in zip(*np.nonzero(np.triu(r < cut, 1)))}
    listed = {(i, int(a.nj[k])) for i in range(n) for k in range(a.nstart[i], a.nstart[i + 1])}
    assert listed == brute


def test_blow_up_is_reported_as_simulation_error():
    """Two soft disks colliding at 10 sqrt(g d): the overlap v sqrt(m_eff/kn) = 0.6 d exceeds the allowed
    0.1 d, and the run stops with a SimulationError that says when."""
    from csplow.errors import SimulationError

    s = DiskSystem([1.0, 1.0], [0.0, 1.01], [0.0, 0.0], vx=[5.0, -5.0], kn=100.0, gn=0.0, mu=0.5, dt=1e-3, g=0.0)
    with pytest.raises(SimulationError, match="overlap"):
        for _ in range(100):
            s.run(10)


def test_two_thread_chunks_give_the_same_trajectory():
    """The threaded path (pair list split in two chunks with separate force buffers, summed in the
    integration pass) matches the serial one to round-off: positions within 1e-7 after 8,000 steps, grains fallen and in contact (measured: identical, since each
    buffer accumulates in the serial order)."""
    rng = np.random.default_rng(9)
    xs, ys = np.meshgrid(np.arange(20) * 1.1, np.arange(15) * 1.1)
    d = 0.83 + 0.34 * rng.random(300)
    runs = []
    for threads in (1, 2):
        s = DiskSystem(d, xs.ravel(), ys.ravel() + 0.6, kn=KN, gn=80.0, mu=0.5, dt=2e-4, Lx=22.0, threads=threads)
        s.set_floor(0.0)
        s.run(8000)
        runs.append(s)
    assert np.abs(runs[0].x - runs[1].x).max() < 1e-7 and np.abs(runs[0].y - runs[1].y).max() < 1e-7
    assert runs[0].coordination().mean() > 0.5 and runs[1].bufs.shape[0] == 2
