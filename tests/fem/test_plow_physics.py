"""Plow physics on a coarse mesh: sign of the net dilation around phi_c, domain-size independence."""

import pytest

from csplow import load_scene
from csplow.fem import run

COARSE = {"model": "fem", "fem.mesh_h": 0.125, "fem.time_step": 0.05, "fem.max_steps": 3}


def _run(**changes):
    sc = load_scene("paper-bulk").with_values({**COARSE, **changes})
    return sc, run(sc)


@pytest.fixture(scope="module")
def dilation():
    return {phi0: _run(**{"material.phi0": phi0})[1].delta_A_over_AP for phi0 in (0.585, 0.603, 0.62)}


def test_dense_dilates_loose_compacts(dilation):
    """Delta A / A_P > 0 above phi_c, < 0 below it."""
    assert dilation[0.62] > 0.0
    assert dilation[0.585] < 0.0


def test_critical_packing_neither(dilation):
    """At phi0 = phi_c the net dilation is below a tenth of the dense and loose ones (it is not exactly
    zero: phi_eq(I) = phi_c - a I sits slightly below phi_c where the material flows)."""
    assert abs(dilation[0.603]) < 0.1 * min(abs(dilation[0.62]), abs(dilation[0.585]))


@pytest.mark.parametrize("top, length", [("fixed", 3.0), ("moving", 4.5)])
def test_domain_size_changes_force_by_less_than_one_percent(top, length):
    """Enlarging the domain 1.5x in length and depth changes the mean force by < 1 %: from the default
    3 d x 1.5 d with the fixed top (measured -0.74 %) and from the 4.5 d x 1.5 d that the moving top's
    heap needs (dem-plow's; measured -0.35 %; from 3 d it was -1.0 %)."""
    base = {"fem.top": top, "fem.domain_length": length}
    sc, small = _run(**base)
    _, big = _run(**{**base, "fem.domain_length": 1.5 * length, "fem.domain_depth": 2.25})
    a, b = small.F_x.mean(), big.F_x.mean()
    assert abs(b - a) / a < 0.01, (a, b)
