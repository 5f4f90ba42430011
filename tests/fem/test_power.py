"""The plow's rate-of-work balance (csplow.fem.power) through the per-step callback of csplow.fem.run.

F_x v = shear work + pressure work on the dilatancy + lift of the weight + wall friction holds for a
converged step up to the ALG2 tolerance (10⁻³, relative, on the force and on ‖D'u − q‖): a wrong sign or a
missing term (the lift alone is ~18 % of F_x v, the wall friction ~3-8 %) breaks it by far more. The
pressure's work on the volume change has the sign of compaction: negative for dense beds (they dilate
under pressure), positive for loose ones (they compact).
"""

import numpy as np
import pytest

from csplow import load_scene
from csplow.fem import run
from csplow.fem.power import power_balance

TOL = 4e-3  # 4 x the ALG2 tolerance of the runs below (observed ≤ 1.7e-3 at h = 0.14 d)


def budget(phi0):
    sc = load_scene("paper-bulk").with_values({"model": "fem", "material.phi0": phi0, "fem.mesh_h": 0.14,
                                               "fem.max_steps": 4, "drag.distance": 0.16})
    steps = []
    r = run(sc, on_step=lambda st: steps.append((st, power_balance(st.solver, st.state, st.phi, 0.5 * (phi0 + 0.603)))))
    return sc, r, steps


@pytest.fixture(scope="module")
def dense():
    return budget(0.63)


def test_on_step_sees_every_recorded_step(dense):
    sc, r, steps = dense
    assert [st.n for st, _ in steps] == list(range(r.x.size))
    np.testing.assert_allclose([st.x * sc.plate.depth for st, _ in steps], r.x, rtol=1e-12)
    # the callback's force is the record's, in the solver's units (rho_s g d^2 per unit width)
    F_solver = np.array([st.info["F_x"] for st, _ in steps])
    np.testing.assert_allclose(F_solver * sc.material.grain_density * sc.bed.gravity * sc.plate.depth**2
                               * sc.plate.width, r.F_x, rtol=1e-9)


def test_balance_closes_to_the_solver_tolerance(dense):
    _, _, steps = dense
    for st, b in steps:
        assert abs(b["residual"]) <= TOL * b["plate"], (st.n, b)
        assert b["lift"] > 0.1 * b["plate"] and b["wall"] > 0 and b["shear"] > 0.5 * b["plate"], (st.n, b)
        assert 0.0 <= b["dense_share"] <= 1.0


def test_pressure_work_has_the_sign_of_compaction(dense):
    _, _, steps_dense = dense
    _, _, steps_loose = budget(0.58)
    assert all(b["pressure"] < 0 for st, b in steps_dense if st.n > 0)
    assert all(b["pressure"] > 0 for st, b in steps_loose if st.n > 0)
    assert all(abs(b["residual"]) <= TOL * b["plate"] for _, b in steps_loose)
