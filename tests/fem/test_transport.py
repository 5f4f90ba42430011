"""phi transport: manufactured solution (first-order upwind, second-order MUSCL), mass conservation, bounds."""

import numpy as np
import pytest

from csplow.fem.discrete import Discretisation
from csplow.fem.mesh import rectangle_mesh
from csplow.fem.transport import Transport
from csplow.fem.verification import observed_orders, solve_transport_mms


def test_transport_mms_first_order_and_conservative():
    """L1 error of the cell averages falls at least like h^0.85 over 8 -> 64 cells per side (upwind
    FV is first order; measured 0.88, 0.95, 0.97 per halving) and the mass balance closes to
    round-off (1e-13)."""
    res = [solve_transport_mms(n) for n in (8, 16, 32, 64)]
    h = [r["h"] for r in res]
    e = [r["e_L1"] for r in res]
    overall = np.log(e[0] / e[-1]) / np.log(h[0] / h[-1])
    assert overall > 0.85, (e, observed_orders(h, e))
    assert all(r["mass_defect"] < 1e-13 for r in res)


def test_muscl_mms_second_order_and_conservative():
    """The limited MUSCL scheme with Heun's step: the L1 error falls like h^2 on the smooth manufactured
    solution (measured 1.99, 2.01 over 16 -> 64 cells per side; > 1.8 asserted) although its limiter is
    active, and it is below upwinding's on every level; mass closes to round-off."""
    res = [solve_transport_mms(n, order=2) for n in (16, 32, 64)]
    h = [r["h"] for r in res]
    e = [r["e_L1"] for r in res]
    assert np.all(observed_orders(h, e) > 1.8), (e, observed_orders(h, e))
    assert all(r["mass_defect"] < 1e-13 for r in res)
    assert e[-1] < 0.1 * solve_transport_mms(64)["e_L1"]


@pytest.mark.parametrize("order, cfl", [(1, 0.9), (2, 0.5)])
@pytest.mark.parametrize("field", ["smooth", "step"])
def test_bounded_in_divergence_free_flow(order, cfl, field):
    """With div u = 0 (u = (0.5 + z, 0), exactly representable) phi stays inside [min, max] of its
    initial and inflow values, for a smooth bump and for a step (where MUSCL's limiter must act), and
    interior mass changes only by the boundary fluxes. MUSCL at its largest allowed cfl, 0.5 (it
    overshoots by 4e-5 on the step at 0.9)."""
    m = rectangle_mesh(20, 20)
    D = Discretisation(m)
    u = D.velocity_dofs(lambda x: np.array([0.5 + x[1], 0.0 * x[0]]))
    F = D.face_fluxes(u)
    tr = Transport(m, order)
    xc = m.p[0, m.t].mean(0)
    zc = m.p[1, m.t].mean(0)
    if field == "smooth":
        phi = 0.58 + 0.04 * np.exp(-((xc - 0.3) ** 2 + (zc - 0.5) ** 2) / 0.01)
    else:
        phi = np.where(np.abs(xc - 0.4) < 0.1, 0.62, 0.55)
    lo, hi = min(phi.min(), 0.6), max(phi.max(), 0.6)
    M0 = np.sum(phi * tr.area)
    tot = 0.0
    for _ in range(40):
        phi, o, i, n = tr.advance(phi, F, 0.02, 0.6, cfl=cfl)
        tot += i - o
        # round-off of the reconstruction and the flux sums moves a bound by ~100 ulp (the step reaches 1.05e-14
        # below its floor with this machine's numpy/scipy, where 1e-14 once sufficed); a real overshoot is 4e-5
        assert phi.min() >= lo - 1e-12 and phi.max() <= hi + 1e-12
    assert abs(np.sum(phi * tr.area) - M0 - tot) < 1e-13 * M0


def test_cfl_substeps():
    """A step beyond the CFL limit is split into sub-steps that each respect it."""
    m = rectangle_mesh(10, 10)
    D = Discretisation(m)
    F = D.face_fluxes(D.velocity_dofs(lambda x: np.array([2.0 + 0 * x[0], 0 * x[0]])))
    tr = Transport(m)
    dtmax = tr.max_dt(F, 0.5)
    _, _, _, n = tr.advance(np.full(m.t.shape[1], 0.6), F, 5 * dtmax, 0.6, cfl=0.5)
    assert n == 5


def test_divergence_from_the_facet_fluxes_is_the_fields():
    """Transport.divergence: the net outflow per unit area of each element, from its facet fluxes, is div u
    of a linear field u = (a x, b z + c x) exactly (a + b, to round-off), and sums over the mesh to the boundary's
    net outflow (Gauss)."""
    a, b, c = 0.7, -0.2, 0.3
    m = rectangle_mesh(12, 9)
    D = Discretisation(m)
    F = D.face_fluxes(D.velocity_dofs(lambda x: np.array([a * x[0], b * x[1] + c * x[0]])))
    tr = Transport(m)
    div = tr.divergence(F)
    assert np.allclose(div, a + b, rtol=0, atol=1e-12)
    assert abs(np.sum(div * tr.area) - F[~tr.interior].sum()) < 1e-12
