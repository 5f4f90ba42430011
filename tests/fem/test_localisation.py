"""What the local law does under refinement (issue 5; docs/localisation.md): the shear band in dense
material is as wide as the elements, while its position does not depend on the mesh. And what the
nonlocal (fluidity) law does where its length is resolved: a band many elements wide whose width
stays put when the mesh is halved.

Dense paper-bulk (φ0 = 0.62 > φc), the plow's initial state (held Rankine-like yield pressure, four
held-pressure solves as the plow settles it), h = 0.14 d and 0.07 d. Measured: band width
w = 0.151 d and 0.094 d (w/h = 1.08, 1.34; a mesh-independent band would keep w), position of the
band at half depth x = 1.043 d and 1.051 d.
"""

import numpy as np
import pytest

from csplow import load_scene
from csplow.fem.alg2 import ALG2
from csplow.fem.band import band_width, speed_profile
from csplow.fem.fluidity import Fluidity, FluidityDG
from csplow.fem.law import Law
from csplow.fem.plow import band_geometry
from csplow.fem.problem import PlowProblem

PHI0 = 0.62


def initial_band(h, scene="paper-bulk", phi0=PHI0, nonlocal_law=False, solves=4, values=None, space=Fluidity):
    sc = load_scene(scene).with_values({"model": "fem", "material.phi0": phi0, **(values or {})})
    f = sc.fem
    pb = PlowProblem(h=h, grading=f.mesh_grading, length=3.0, depth=f.domain_depth,
                     wall_friction=sc.plate.wall_friction, tip_ratio=f.tip_refinement)
    law = Law.from_scene(sc)
    fl = None
    if nonlocal_law:
        m = sc.material
        fl = space(pb.disc, law, A=m.nonlocal_A, grain_ratio=m.grain_diameter / sc.plate.depth,
                      g_min=f.regularisation / m.mu_s)
    s = ALG2(pb, law, r0=f.augmentation, relax=f.pressure_relaxation, tol=1e-3, max_iter=3000,
             phi_ref=phi0, delta=f.regularisation, fluidity=fl)
    s.lag_pressure = True
    st = s.initial_state()
    st["py"] = 2.0 * phi0 * np.maximum(-pb.zq, 0.0)
    phi = np.full(pb.disc.nel, phi0)
    for _ in range(solves):
        st, info = s.solve(phi, st, dt=f.time_step)
        assert info["converged"]
    theta, _, _ = band_geometry(pb, st["u"], f.band_threshold)
    xs, speed = speed_profile(pb, st["u"])
    return band_width(xs, speed, theta)


@pytest.fixture(scope="module")
def bands():
    return {h: initial_band(h) for h in (0.14, 0.07)}


def test_band_width_follows_the_element_size(bands):
    """Halving h shrinks the band by more than a quarter (measured 0.62x), and it stays 0.5-2
    elements wide on both meshes."""
    w = {h: b["w"] for h, b in bands.items()}
    assert w[0.07] / w[0.14] < 0.75, w
    for h, wh in w.items():
        assert 0.5 < wh / h < 2.0, (h, wh)


def test_band_position_does_not_depend_on_the_mesh(bands):
    """Where the band crosses half depth moves by less than 3 % of d (measured 0.8 %)."""
    assert abs(bands[0.07]["x_band"] - bands[0.14]["x_band"]) < 0.03, bands


def test_nonlocal_band_keeps_its_width_where_xi_is_resolved():
    """dem-plow (16-grain plate: A d_g = 0.03 d, xi ~ 0.1-0.3 d in the band), dense phi0 = 0.83 > phi_c:
    the nonlocal band is 4-8 elements wide and halving h changes its width by < 15 % (measured 0.599 ->
    0.545 d, 0.91x; the local law on paper-bulk: 0.62x)."""
    b = {h: initial_band(h, "dem-plow", 0.83, nonlocal_law=True, solves=6) for h in (0.14, 0.07)}
    w1, w2 = b[0.14]["w"], b[0.07]["w"]
    assert 0.85 < w2 / w1 < 1.0, (w1, w2)
    assert w2 / 0.07 > 4.0, w2


def test_vertex_fluidity_below_its_length_is_not_the_local_law(bands):
    """Where ξ is far below h the nonlocal law should be the local law, but its discretisation is not:
    the fluidity lives at the vertices (P1, from vertex averages of γ̇), so the band it allows is about
    three elements wide whatever ξ is. Paper-bulk, h = 0.14 d (ξ in the band ≈ 0.017 d at the published
    A = 0.48): measured w = 0.4466 d at A = 0.48 and 0.4460 d at A/100 (3.2 elements), against the local
    law's 0.151 d (1.1 elements). This is why the nonlocal runs with ξ < h do not reproduce the local
    law's force events (docs/localisation.md "The vertex fluidity's own width"). The discontinuous
    fluidity (``fem.fluidity_element = "P1DG"``) at A/100 gives the local law's sharp band back:
    measured 0.167 d (1.2 elements), force within 3 % of the local law's."""
    w = {A: initial_band(0.14, nonlocal_law=True, values={"material.nonlocal_A": A})["w"] for A in (0.48, 0.0048)}
    assert abs(w[0.0048] / w[0.48] - 1.0) < 0.02, w       # ξ a hundred times smaller: the same band
    assert w[0.0048] / 0.14 > 2.5, w                       # several elements wide ...
    assert w[0.0048] > 2.0 * bands[0.14]["w"], (w, bands)  # ... where the local law's is one
    w_dg = initial_band(0.14, nonlocal_law=True, values={"material.nonlocal_A": 0.0048}, space=FluidityDG)["w"]
    assert w_dg < 1.3 * bands[0.14]["w"], (w_dg, bands)
