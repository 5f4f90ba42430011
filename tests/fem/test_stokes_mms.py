"""Variable-viscosity Stokes step (CCR x P1DG): manufactured solution, optimal rates, local conservation."""

import pytest

from csplow.fem.verification import observed_orders, solve_stokes_mms


@pytest.fixture(scope="module")
def series():
    return [solve_stokes_mms(n) for n in (4, 8, 16)]


def test_optimal_rates(series):
    """P2+bubble velocity / P1-discontinuous pressure: |u|_L2 ~ h^3, |u|_H1 ~ h^2, |p|_L2 ~ h^2."""
    h = [r["h"] for r in series]
    assert observed_orders(h, [r["e_u_L2"] for r in series])[-1] > 2.8
    assert observed_orders(h, [r["e_u_H1"] for r in series])[-1] > 1.9
    assert observed_orders(h, [r["e_p_L2"] for r in series])[-1] > 1.85
    assert series[-1]["e_u_H1"] < 5e-3


def test_divergence_holds_per_element(series):
    """int_K (div u - g) = 0 on every element to round-off (the pair is locally conservative)."""
    for r in series:
        assert r["div_violation"] < 1e-13
