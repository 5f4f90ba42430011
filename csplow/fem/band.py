"""Shear-band width of a FEM velocity field: the lab-frame speed across the band along a horizontal line.

Used by the mesh-convergence study (validation/fem_mesh_convergence.py, docs/localisation.md) and its
test. Lengths in plate depths d, speeds in v.
"""

from __future__ import annotations

import math

import numpy as np

from .mesh import FINE_LENGTH

Z_LINE = -0.5  # half plate depth, in d
X_MAX = FINE_LENGTH  # the probe line's default end: where the default mesh's fine region ends
_PROBES: dict = {}  # the probe matrices per line (z, x_max, n), and the mesh object they were built on


def speed_profile(prob, u, z=Z_LINE, x_max=X_MAX, n=801):
    """(xs, s): lab-frame speed |u + e_x| (units v) of the P2 velocity along z = const, 0 <= x <= x_max."""
    # the probe matrices are kept for the mesh object they were built on (held, so that a later mesh cannot
    # reuse its id), one per line, since a study may probe two lines at every step: one build per mesh and line
    key = (z, x_max, n)
    if _PROBES.get("mesh") is not prob.mesh:
        _PROBES.clear()
        _PROBES["mesh"] = prob.mesh
    if key not in _PROBES:
        xs = np.linspace(0.0, x_max, n)
        _PROBES[key] = (xs, prob.disc.ub.probes(np.vstack([xs, np.full(n, z)])))
    xs, P = _PROBES[key]
    return xs, _lab_speed(P, u)


def _lab_speed(P, u):
    """|u + e_x| at the points of the probe matrix P (its rows: every point's x-component, then its z-component)."""
    v = P @ u
    n = v.size // 2
    return np.hypot(v[:n] + 1.0, v[n:])


def front_near(prob, u, x_guess, threshold, z=Z_LINE, reach=3.0, n=49):
    """The flow front on the line z (csplow.fem.band.resolved_front) searched within ``reach`` elements of
    ``x_guess`` (an element-located front), sampled every h/8: a few probe points per step, so that a mesh
    that moves every step (the moving top) costs no more than one that does not. NaN where the window does
    not hold the front (the caller decides)."""
    lo, hi = max(0.0, x_guess - reach * prob.h), min(prob.length - 1e-6, x_guess + reach * prob.h)
    xs = np.linspace(lo, hi, n)
    return resolved_front(xs, _lab_speed(prob.disc.ub.probes(np.vstack([xs, np.full(n, z)])), u), threshold)


def resolved_front(xs, s, threshold):
    """The flow front on a line: the outermost x where the lab-frame speed s(x) is >= ``threshold``,
    interpolated linearly between samples; NaN where nothing flows on the line or the flow reaches its end.

    Resolved inside the elements, so that its rate is the front's: a front located by whole elements moves
    in steps of the element spacing, and where that spacing is close to 2 v dt a front moving at any speed
    reads, by central differences, as standing still (docs/fem.md "The flow front η").

    >>> resolved_front(np.array([0.0, 1.0, 2.0, 3.0]), np.array([1.0, 0.5, 0.0, 0.0]), 0.25)
    1.5
    """
    above = np.flatnonzero(s >= threshold)
    if above.size == 0 or above[-1] == xs.size - 1:
        return math.nan
    return _cross(xs, s, int(above[-1]), threshold)


def _cross(xs, s, i, level):
    """x where s crosses ``level`` between samples i and i + 1 (linear)."""
    s0, s1 = s[i], s[i + 1]
    if s1 == s0:
        return float(xs[i])
    return float(xs[i] + (level - s0) * (xs[i + 1] - xs[i]) / (s1 - s0))


def band_width(xs, s, theta_deg, lo=0.1, hi=0.9):
    """The band's 90 %-10 % width normal to the band (see the module docstring); dict, NaNs if undefined."""
    nan = {"w": math.nan, "w_slope": math.nan, "w_x": math.nan, "x_band": math.nan, "U_in": math.nan}
    smax = float(s.max())
    if not smax > 0.2 or not np.isfinite(theta_deg):
        return nan
    above = np.flatnonzero(s >= 0.5 * smax)
    i50 = int(above[-1])
    if i50 >= xs.size - 1:
        return nan  # the band leaves the line's range
    win = (xs >= xs[i50] - 0.5) & (xs <= xs[i50])
    U = float(s[win].max())
    i90 = int(np.flatnonzero(s >= hi * U)[-1])
    beyond = np.flatnonzero((np.arange(xs.size) > i90) & (s <= lo * U))
    if i90 >= xs.size - 1 or beyond.size == 0:
        return nan
    i10 = int(beyond[0])
    x90 = _cross(xs, s, i90, hi * U)
    x10 = _cross(xs, s, i10 - 1, lo * U)
    sn = math.sin(math.radians(theta_deg))
    seg = slice(max(i90 - 1, 0), min(i10 + 2, xs.size))
    slope = float(np.max(-np.gradient(s[seg], xs[seg])))
    return {"w": (x10 - x90) * sn, "w_slope": U * sn / slope if slope > 0 else math.nan, "w_x": x10 - x90,
            "x_band": _cross(xs, s, i50, 0.5 * smax), "U_in": U}
