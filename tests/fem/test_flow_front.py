"""The FEM's flow front η (the record's ``eta_m``) is resolved inside the elements, so its stationary fraction
is the front's and not the mesh's (docs/fem.md "The flow front η").

A front located by whole elements moves in steps of the centroid spacing, h/3 on the plow mesh's structured
fine region; where that spacing is 2 v Δt, every central difference that straddles a step reads zero, and a
front moving at half the plate speed is "stationary" half the time. Here on the plow mesh at h = 0.2 d with
Δt = h/6, a prescribed velocity field whose front is known exactly.
"""

import numpy as np
import pytest
from skfem import Basis, ElementTriCCR, ElementVector

from csplow import analysis
from csplow.fem.band import Z_LINE
from csplow.fem.plow import band_geometry
from csplow.fem.problem import PlowProblem

H = 0.2
THRESHOLD = 0.1
WIDTH = 0.2  # the front's smooth width λ (d): the lab speed falls as a logistic over about 4 λ


@pytest.fixture(scope="module")
def prob():
    pb = PlowProblem(h=H, tip_ratio=8.0)
    # the L2 projection onto the velocity space (the same dofs) needs more quadrature than the solver's for the
    # bubbles: with intorder 4 its mass matrix does not fix them
    pb.projection = Basis(pb.mesh, ElementVector(ElementTriCCR()), intorder=6)
    return pb


def field(prob, x_front):
    """Plate-frame velocity whose lab-frame speed s(x) = 1/(1 + exp((x - c)/λ)) crosses THRESHOLD at
    x = x_front (c = x_front - λ ln(1/THRESHOLD - 1)); u_z = 0."""
    c = x_front - WIDTH * np.log(1.0 / THRESHOLD - 1.0)
    return prob.projection.project(lambda x: np.stack([1.0 / (1.0 + np.exp((x[0] - c) / WIDTH)) - 1.0, 0.0 * x[0]]))


def element_front(prob, speed):
    """The front by whole elements: the largest centroid x among flowing elements near z = -d/2."""
    sel = (speed > THRESHOLD) & (np.abs(prob.zc - Z_LINE) < max(prob.h, 0.025))
    return prob.xc[sel].max()


def test_front_is_resolved_inside_the_elements(prob):
    """At seven positions a seventh of an element apart the front is found to 10⁻³ d (the element value is off
    by up to h/3 = 0.067 d)."""
    errors, element_errors = [], []
    for k in range(7):
        x_front = 1.0 + k * H / 7
        _, x_half, speed = band_geometry(prob, field(prob, x_front), THRESHOLD)
        errors.append(x_half - x_front)
        element_errors.append(element_front(prob, speed) - x_front)
    assert np.max(np.abs(errors)) < 1e-3, errors
    assert np.max(np.abs(element_errors)) > 5e-3, element_errors  # the premise: the elements alone are coarser


def march(prob, lab_speed, steps=24):
    """η(t) = t + x_half of a front moving at ``lab_speed`` v in the lab (plate frame: x = 1.2 - (1 - lab_speed) t),
    at Δt = h/6, where the centroid spacing h/3 is 2 v Δt."""
    dt = H / 6
    t = dt * np.arange(steps)
    eta, eta_element = [], []
    for tn in t:
        _, x_half, speed = band_geometry(prob, field(prob, 1.2 - (1.0 - lab_speed) * tn), THRESHOLD)
        eta.append(tn + x_half)
        eta_element.append(tn + element_front(prob, speed))
    return t, np.array(eta), np.array(eta_element)


def test_front_at_half_the_plate_speed_is_never_stationary(prob):
    """Moving at 0.5 v in the lab, η's rate is 0.5 v at every step (stationary fraction 0; the tolerance is 0.05 v),
    where the element-located front reads as stationary for more than a third of the steps."""
    t, eta, eta_element = march(prob, 0.5)
    rate = np.gradient(eta, t)
    np.testing.assert_allclose(rate, 0.5, atol=0.01)
    assert analysis.stationary_fraction(t, eta, 1.0) == 0.0
    assert analysis.stationary_fraction(t, eta_element, 1.0) > 0.33


def test_front_pinned_in_the_material_is_stationary_throughout(prob):
    """A front fixed in the lab (the paper's pinned band) recedes at v in the plate frame: η stands still at every
    step, to 1 % of v."""
    t, eta, _ = march(prob, 0.0)
    assert np.max(np.abs(np.gradient(eta, t))) < 0.01
    assert analysis.stationary_fraction(t, eta, 1.0) == 1.0
