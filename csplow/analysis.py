r"""The paper's analysis, one implementation used by every model and by ``csplow analyze``.

Definitions (Gravish, Umbanhowar & Goldman 2010; DESIGN.md §1):

- F_D: the raw drag with slow drift removed — a 3rd-order polynomial in plate displacement fitted
  and subtracted, the mean kept — times the depth correction (d_LP/d)².
- σ_F: the (population) standard deviation of F_D.
- ΔL: the mean plate displacement between positive-slope zero crossings of F_D − mean(F_D).
- ΔA/A_P: the change in the bed's cross-sectional area after plowing over the plate's submerged
  area A_P = W d (positive: dilation).
- η: position of the leading edge of the flowing region at half the plate depth; stationary
  fraction: share of the drag time with dη/dt = 0, i.e. |dη/dt| ≤ tol·v (tol = 0.05 by default,
  since a measured η is never exactly constant); the paper fits it with [1 + e^{−(φ−φc)/s}]^{-1}.
- θ–F correlation: Pearson's r between the band angle θ and F_D.

Every function refuses, with an :class:`AnalysisError` naming the problem, records that are too short,
contain NaNs or are not ordered in displacement; it returns ``None`` (never a made-up number) for a
quantity the record does not define, e.g. ΔL of a signal with fewer than two positive crossings.

>>> import numpy as np
>>> x = np.linspace(0.0, 0.5, 2001)
>>> F = 5.0 + 0.3 * ((x / 0.05) % 1.0) + 2.0 * x**3          # sawtooth of period 5 cm on a drift
>>> FD = drag_force(x, F)
>>> round(oscillation_length(x, FD)[0], 4)
0.05
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

MIN_SAMPLES = 8
ROUNDOFF = 1e-12


class AnalysisError(InputError):
    """A record the analysis cannot use; the message says what is wrong with it."""


def _as_record(name: str, values, n: int | None = None) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise AnalysisError(f"{name}: expected a 1D series, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise AnalysisError(f"{name}: has {arr.size} samples but the record has {n}")
    if arr.size < MIN_SAMPLES:
        raise AnalysisError(f"{name}: {arr.size} samples is too short a record (at least {MIN_SAMPLES} needed)")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = int(np.argmax(bad))
        raise AnalysisError(f"{name}: {int(bad.sum())} non-finite values (NaN or inf), the first at sample {first}")
    return arr


def _displacement(x) -> np.ndarray:
    x = _as_record("plate displacement x", x)
    if np.any(np.diff(x) < 0):
        i = int(np.argmax(np.diff(x) < 0))
        raise AnalysisError(f"plate displacement x decreases at sample {i + 1}; it must be non-decreasing")
    if x[-1] - x[0] <= 0:
        raise AnalysisError("plate displacement x does not advance; the record covers no drag")
    return x


def remove_drift(x, F, order: int = 3) -> np.ndarray:
    """F with a polynomial drift of ``order`` in x fitted and subtracted, the mean kept."""
    x = _displacement(x)
    F = _as_record("force", F, x.size)
    if np.unique(x).size <= order:
        raise AnalysisError(f"a drift of order {order} needs more than {order} distinct displacements")
    drift = np.polynomial.Polynomial.fit(x, F, order)
    return F - drift(x) + F.mean()


def depth_correction(F, depth: float, depth_loose: float) -> np.ndarray:
    """F (d_LP/d)²: the force normalised to the loose-pack depth d_LP of a fixed-height plate."""
    if not (depth > 0 and depth_loose > 0):
        raise AnalysisError(f"depth correction needs positive depths, got d = {depth}, d_LP = {depth_loose}")
    return np.asarray(F, dtype=float) * (depth_loose / depth) ** 2


def drag_force(x, F_raw, depth: float | None = None, depth_loose: float | None = None,
               drift_order: int = 3) -> np.ndarray:
    """F_D: drift removed (cubic by default), then depth-corrected when both depths are given."""
    FD = remove_drift(x, F_raw, drift_order)
    if depth is not None and depth_loose is not None:
        FD = depth_correction(FD, depth, depth_loose)
    return FD


def sigma_F(F_D) -> float:
    """Standard deviation of F_D; fluctuations at round-off level (< 1e-12 of the mean) count as 0.

    >>> sigma_F([1.0, 3.0] * 4), sigma_F([2.0] * 8)
    (1.0, 0.0)
    """
    F_D = _as_record("F_D", F_D)
    s = float(F_D.std())
    return 0.0 if s <= ROUNDOFF * max(abs(float(F_D.mean())), 1e-300) else s


def sigma_F_halves(x, F_raw, depth: float | None = None, depth_loose: float | None = None,
                   drift_order: int = 3) -> tuple[float, float]:
    """σ_F of each half of a record in plate travel, each half's F_D (:func:`drag_force`) taken on its own.

    Where a record holds a few events, σ_F depends on how many of them fall in the window: the two
    halves' values bracket that sampling error (a steady oscillation gives two equal values). A wander
    slower than half the record is partly removed by each half's own detrend, so that both halves fall
    below the whole record's σ_F: their gap to it measures how much of σ_F is that slow part.

    A sine whose amplitude doubles halfway, on a linear drift (σ = amplitude/√2 in each half):

    >>> x = np.linspace(0.0, 80.0, 8001)
    >>> F = 5.0 + 0.02 * x + np.sin(2 * np.pi * x) * np.where(x < 40, 1.0, 2.0)
    >>> [round(s, 2) for s in sigma_F_halves(x, F)]
    [0.71, 1.41]
    """
    x = _as_record("x", x)
    F_raw = _as_record("F", F_raw, x.size)
    mid = 0.5 * (x[0] + x[-1])
    return tuple(sigma_F(drag_force(x[k], F_raw[k], depth, depth_loose, drift_order)) for k in (x <= mid, x >= mid))


def positive_crossings(x, F_D, hysteresis: float = 0.0) -> np.ndarray:
    """Plate displacements of the positive-slope zero crossings of F_D − mean(F_D).

    Crossings are located by linear interpolation between samples. With ``hysteresis`` h > 0 (in
    force units) a crossing counts only when the signal came from below −h and goes on to exceed +h
    before falling below −h again, which rejects noise-induced multiple crossings; h = 0 is the
    paper's plain definition.
    """
    x = _displacement(x)
    F_D = _as_record("F_D", F_D, x.size)
    if sigma_F(F_D) == 0.0:
        return np.empty(0)
    s = F_D - F_D.mean()
    if hysteresis <= 0:
        i = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
        return x[i] - s[i] * (x[i + 1] - x[i]) / (s[i + 1] - s[i])
    out, armed, candidate = [], False, None
    for i in range(s.size - 1):
        if s[i] < -hysteresis:
            armed, candidate = True, None
        if armed and s[i] < 0 <= s[i + 1]:
            candidate = x[i] - s[i] * (x[i + 1] - x[i]) / (s[i + 1] - s[i])
        if candidate is not None and s[i + 1] > hysteresis:
            out.append(candidate)
            armed, candidate = False, None
    return np.asarray(out)


def force_drops(x, F, min_drop: float) -> tuple[np.ndarray, np.ndarray]:
    """The force drops of a record: each maximal run of steps over which F falls, kept where it falls by
    at least ``min_drop`` in all. Returns the plate displacements where the drops begin and their sizes.

    The events of a stick-slip record (a band cut and abandoned) are its drops; between them F rises or
    creeps. A record sampled too coarsely to resolve a drop sees it as one step, which still counts.

    >>> x = np.linspace(0.0, 4.0, 400, endpoint=False)
    >>> xs, size = force_drops(x, 2.0 + 0.5 * np.mod(x, 1.0), 0.1)       # a sawtooth: drops of 0.5 at x = 1, 2, 3
    >>> [round(float(v), 2) for v in xs], [round(float(v), 3) for v in size]
    ([0.99, 1.99, 2.99], [0.495, 0.495, 0.495])
    """
    if not min_drop > 0:
        raise AnalysisError(f"min_drop must be a positive force, got {min_drop}")
    x = _displacement(x)
    F = _as_record("F", F, x.size)
    falling = np.diff(F) < 0
    # runs of consecutive falling steps: [start, end) in step indices
    edges = np.diff(np.concatenate(([0], falling.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    size = F[starts] - F[ends]
    keep = size >= min_drop
    return x[starts[keep]], size[keep]


def oscillation_length(x, F_D, hysteresis: float = 0.0) -> tuple[float | None, int]:
    """(ΔL, number of crossings): mean displacement between positive-slope zero crossings.

    ΔL is ``None`` when there are fewer than two crossings (a constant or monotonic signal).

    >>> x = np.linspace(0, 1, 1001)
    >>> dL, n = oscillation_length(x, np.sin(2 * np.pi * x / 0.2))
    >>> round(dL, 6), n
    (0.2, 4)
    >>> oscillation_length(x, np.ones_like(x))
    (None, 0)
    """
    c = positive_crossings(x, F_D, hysteresis)
    if c.size < 2:
        return None, int(c.size)
    return float(np.mean(np.diff(c))), int(c.size)


def running_mean(x, F, window: float) -> np.ndarray:
    """F averaged over ``window`` of plate travel centred on each sample (over what the record holds at
    its ends). A DEM record rattles at the grain scale; a running mean over a window short against the
    band cycle's period but long against a grain keeps the cycle and averages out the rattling.

    >>> x = np.linspace(0.0, 1.0, 101)
    >>> bool(np.allclose(running_mean(x, 3.0 * x + 1.0, 0.11)[5:-5], 3.0 * x[5:-5] + 1.0))   # a line is kept
    True
    """
    x = _displacement(x)
    F = _as_record("F", F, x.size)
    if not window > 0:
        raise AnalysisError(f"the running-mean window must be a positive displacement, got {window}")
    c = np.concatenate([[0.0], np.cumsum(F)])
    lo = np.searchsorted(x, x - window / 2, side="left")
    hi = np.searchsorted(x, x + window / 2, side="right")
    return (c[hi] - c[lo]) / (hi - lo)


def autocorrelation(F) -> np.ndarray | None:
    """The autocorrelation of F − mean at lags 0 … n/2 − 1 samples, 1 at lag 0 (None for a constant F).
    The biased estimate (sums over the overlap, not averages) keeps |ac| ≤ 1 and damps long lags.

    A cosine of period 50 samples over 400: at half a period −(1 − 25/400), at one period 1 − 50/400:

    >>> ac = autocorrelation(np.cos(np.arange(400) * 2 * np.pi / 50))
    >>> round(float(ac[25]), 4), round(float(ac[50]), 4)
    (-0.9375, 0.875)
    """
    f = np.asarray(F, float) - np.mean(F)
    if not np.any(f):
        return None
    n = f.size
    spec = np.fft.rfft(f, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec))[: n // 2]
    return ac / ac[0]


def dominant_period(x, F_D) -> tuple[float | None, float | None]:
    """(period, peak): the displacement lag of the highest maximum of the autocorrelation of F_D − mean
    beyond its first zero, within the first half of the record, and that maximum's height. A periodic
    record gives a peak near 1 at its period, a random one a low peak at no particular lag;
    (None, None) where the autocorrelation has no zero or no positive maximum there. Uniform sampling
    in x is assumed (the lag is counted in samples times the median step).

    >>> x = np.linspace(0.0, 4.0, 2000, endpoint=False)
    >>> period, peak = dominant_period(x, np.mod(x, 0.5))            # a sawtooth of period 0.5
    >>> round(period, 3), peak > 0.8
    (0.5, True)
    """
    x = _displacement(x)
    ac = autocorrelation(_as_record("F_D", F_D, x.size))
    if ac is None:
        return None, None
    zero = np.flatnonzero(ac <= 0)
    if zero.size == 0:
        return None, None
    k = zero[0] + int(np.argmax(ac[zero[0]:]))
    if ac[k] <= 0:
        return None, None
    return float(k * np.median(np.diff(x))), float(ac[k])


def event_crossings(x, F_D, hysteresis: float = 0.0) -> np.ndarray:
    """The crossings of F_D through its mean that mark the events: the positive-slope ones or the
    negative-slope ones, whichever F_D passes more steeply (median |dF_D/dx| of the sample interval
    each lies in). A stick-slip record crosses slowly while it loads and fast when a band gives way, so
    these crossings bound whole load–release cycles; the paper's positive crossings of such a record
    cut each rise in two, and neighbouring stretches between them then share an event.

    >>> x = np.linspace(0.0, 4.0, 4000, endpoint=False)
    >>> F = np.mod(x, 1.0)                                  # slow rise, sudden drop at x = 1, 2, 3
    >>> [round(float(c), 2) for c in positive_crossings(x, F)], [round(float(c), 2) for c in event_crossings(x, F)]
    ([0.5, 1.5, 2.5, 3.5], [1.0, 2.0, 3.0])
    """
    x = _displacement(x)
    F_D = _as_record("F_D", F_D, x.size)
    rising = positive_crossings(x, F_D, hysteresis)
    falling = positive_crossings(x, 2.0 * F_D.mean() - F_D, hysteresis)

    def steepness(c):
        if c.size == 0:
            return 0.0
        i = np.clip(np.searchsorted(x, c), 1, x.size - 1)
        return float(np.median(np.abs(F_D[i] - F_D[i - 1]) / np.maximum(x[i] - x[i - 1], 1e-300)))

    return rising if steepness(rising) >= steepness(falling) else falling


def delta_L_standard_error(x, F_D, hysteresis: float = 0.0) -> float | None:
    """Standard error of ΔL: s/√m for the m spacings between consecutive :func:`event_crossings` (s their
    sample standard deviation), i.e. the error of the mean period between events, each period taken as
    independent of the next, as the paper's renewals are. A strictly periodic record gives 0. ``None``
    below three event crossings (one spacing has no spread).

    A sawtooth whose teeth are 1.0, 1.2, 0.8 and 1.0 long in turn (s = 0.163, m = 4, s/√m = 0.0816):

    >>> x = np.linspace(0.0, 4.6, 4601)
    >>> drops = np.array([-0.7, 0.3, 1.3, 2.5, 3.3, 4.3, 5.3])
    >>> F = np.mod(np.interp(x, drops, np.arange(-1.0, 6.0)), 1.0)
    >>> round(delta_L_standard_error(x, F), 4)
    0.0816
    """
    c = event_crossings(x, F_D, hysteresis)
    if c.size < 3:
        return None
    spacing = np.diff(c)
    return float(spacing.std(ddof=1) / math.sqrt(spacing.size))


def sigma_F_standard_error(x, F_D, hysteresis: float = 0.0) -> float | None:
    """Standard error of σ_F by batch means over the record's load–release cycles (batches = the
    stretches between consecutive :func:`event_crossings`, so that each batch holds one event and the
    batches are close to independent, as renewals are).

    With v_i the mean of (F_D − ⟨F_D⟩)² over the n_i samples of cycle i (m cycles, N = Σ n_i) and
    v̄ = Σ n_i v_i / N, the ratio estimator's variance gives
    SE(σ_F²)² = m/(m − 1) · Σ (n_i/N)² (v_i − v̄)², and the delta method SE(σ_F) = SE(σ_F²)/(2 σ_F).
    The samples before the first crossing and after the last belong to σ_F but to no batch. ``None``
    below three event crossings (two cycles); 0 for a strictly periodic record. Checked against the
    spread of σ_F over many records of random events in ``tests/test_analysis.py``.

    Three unit cycles of amplitudes 1, 3, 1 inside a record of σ_F = √(5/2) (v = 1/2, 9/2, 1/2;
    SE(σ_F²) = 4/3, so SE(σ_F) = (4/3)/(2√(5/2)) = 0.422):

    >>> x = np.linspace(0.0, 4.0, 4001)
    >>> F = np.sin(2 * np.pi * (x - 0.5)) * np.where(np.floor(x - 0.5) % 2 == 0, 1.0, 3.0)
    >>> round(sigma_F(F) ** 2, 3), round(sigma_F_standard_error(x, F), 3)
    (2.5, 0.422)
    """
    x = _displacement(x)
    F_D = _as_record("F_D", F_D, x.size)
    batches = _cycle_means(x, F_D, (F_D - F_D.mean()) ** 2, hysteresis)
    if batches is None:
        return None
    return _batch_means_error(*batches) / (2.0 * sigma_F(F_D))


def _cycle_means(x, F_D, values, hysteresis):
    """(n_i, the mean of ``values`` over the n_i samples of cycle i) for the load–release cycles between
    consecutive :func:`event_crossings` of F_D; ``None`` below two cycles."""
    c = event_crossings(x, F_D, hysteresis)
    if c.size < 3:
        return None
    cycle = np.searchsorted(c, x, side="right")  # 1 … m inside the cycles
    inside = (cycle >= 1) & (cycle < c.size)
    n = np.bincount(cycle[inside], minlength=c.size)[1:]
    keep = n > 0
    means = np.bincount(cycle[inside], weights=values[inside], minlength=c.size)[1:][keep] / n[keep]
    return (n[keep], means) if keep.sum() >= 2 else None


def _batch_means_error(n, means):
    """Standard error of the sample-weighted mean of batch ``means`` (batch sizes ``n``), the ratio
    estimator's: √(m/(m − 1) Σ (n_i/N)² (mean_i − mean)²)."""
    m, w = n.size, n / n.sum()
    return math.sqrt(m / (m - 1) * float(np.sum(w**2 * (means - np.sum(w * means)) ** 2)))


def mean_force_standard_error(x, F, F_D=None, hysteresis: float = 0.0) -> float | None:
    """Standard error of the mean force ⟨F⟩ of a record, by batch means over its load–release cycles: the
    batches are the stretches between consecutive :func:`event_crossings` of ``F_D`` (default: F less its
    cubic drift, :func:`remove_drift`), and their means are of F itself. With F̄_i the mean over the n_i
    samples of cycle i (m cycles, N = Σ n_i) and F̄ = Σ n_i F̄_i / N,
    SE(⟨F⟩)² = m/(m − 1) · Σ (n_i/N)² (F̄_i − F̄)².
    It is the error to weigh a change of ⟨F⟩ between two runs (mesh levels, schemes) against: a record's
    samples are correlated over a cycle, its cycles close to independent. ``None`` below three event
    crossings (two cycles); 0 where every cycle has the same mean. Checked against the spread of ⟨F⟩ over
    many records of random events in ``tests/test_analysis.py``.

    A sawtooth dropping at x = 1, 2, 3 whose second whole tooth sits 0.3 higher (means 0.5 and 0.8, each
    half the batches' samples: SE² = 2 · 2 · (1/2)² · 0.15² = 0.0225):

    >>> x = np.linspace(0.0, 3.999, 4000)
    >>> F = np.mod(x, 1.0) + np.where(np.floor(x) == 2, 0.3, 0.0)
    >>> round(mean_force_standard_error(x, F, F_D=np.mod(x, 1.0)), 3)
    0.15
    """
    x = _displacement(x)
    F = _as_record("force", F, x.size)
    F_D = remove_drift(x, F) if F_D is None else _as_record("F_D", F_D, x.size)
    batches = _cycle_means(x, F_D, F, hysteresis)
    return None if batches is None else _batch_means_error(*batches)


def delta_A_over_AP(y, h_before, h_after, width: float, depth: float) -> float:
    """ΔA/A_P from surface profiles h(y) across the trough before and after plowing (trapezoid rule).

    >>> y = np.linspace(-0.1, 0.1, 201)
    >>> round(delta_A_over_AP(y, 0 * y, np.where(abs(y) < 0.02, -0.01, 0.0), 0.04, 0.08), 3)
    -0.125
    """
    y = _displacement(y)
    dh = _as_record("h_after", h_after, y.size) - _as_record("h_before", h_before, y.size)
    return float(np.sum(0.5 * (dh[1:] + dh[:-1]) * np.diff(y)) / (width * depth))


def stationary_fraction(t, eta, speed: float, tolerance: float = 0.05) -> float:
    """Share of the drag time with |dη/dt| ≤ tolerance × speed (dη/dt by central differences).

    >>> t = np.linspace(0, 2, 201)
    >>> stationary_fraction(t, np.where(t < 1, 0.0, 0.04 * (t - 1)), speed=0.04)
    0.5
    """
    t = _displacement(t)
    eta = _as_record("eta", eta, t.size)
    if not speed > 0:
        raise AnalysisError(f"stationary fraction needs a positive plate speed, got {speed}")
    rate = np.gradient(eta, t)
    dt = np.gradient(t)
    return float(np.sum(dt[np.abs(rate) <= tolerance * speed]) / np.sum(dt))


def stationary_fraction_law(phi, phi_c: float, s: float):
    """The paper's fit of the stationary fraction: [1 + exp(−(φ − φc)/s)]^{-1}."""
    return 1.0 / (1.0 + np.exp(-(np.asarray(phi, dtype=float) - phi_c) / s))


def fit_stationary_fraction(phi, fraction, phi_c_guess: float = 0.6, s_guess: float = 0.005):
    """Least-squares (φc, s) of :func:`stationary_fraction_law` with their standard errors."""
    from scipy.optimize import curve_fit

    phi = np.asarray(phi, dtype=float)
    fraction = np.asarray(fraction, dtype=float)
    if phi.size < 3:
        raise AnalysisError("fitting the stationary fraction needs at least 3 packing fractions")
    popt, pcov = curve_fit(stationary_fraction_law, phi, fraction, p0=[phi_c_guess, s_guess])
    err = np.sqrt(np.diag(pcov))
    return {"phi_c": float(popt[0]), "s": float(popt[1]), "phi_c_err": float(err[0]), "s_err": float(err[1])}


def theta_force_correlation(theta, F_D) -> float | None:
    """Pearson's r between θ and F_D; ``None`` when either is constant (r is undefined).

    >>> theta_force_correlation(np.arange(10.0), 2 * np.arange(10.0) + 1)
    1.0
    """
    theta = _as_record("theta", theta)
    F_D = _as_record("F_D", F_D, theta.size)
    if sigma_F(theta) == 0.0 or sigma_F(F_D) == 0.0:
        return None
    return float(np.corrcoef(theta, F_D)[0, 1])


@dataclass
class Record:
    """A force record in SI units, as written to ``forces.csv``."""

    t: np.ndarray
    x: np.ndarray
    F_x: np.ndarray
    F_z: np.ndarray | None = None
    theta_deg: np.ndarray | None = None
    eta_m: np.ndarray | None = None


def analyze_record(rec: Record, depth: float, width: float | None = None, speed: float | None = None,
                   depth_loose: float | None = None, bulk_density: float | None = None,
                   gravity: float = 9.81, hysteresis: float = 0.0, stationary_tolerance: float = 0.05,
                   smooth: float = 0.0) -> dict:
    """The paper's quantities of one force record (a model's or a lab's), as a flat dict.

    ``speed`` defaults to the record's mean dx/dt. Forces are also reported over ρ g W d² when
    ``width`` and ``bulk_density`` are known. With ``smooth`` > 0 (a displacement) F_D is replaced by
    its :func:`running_mean` over that window before σ_F, ΔL, their errors, the dominant period and
    the θ–F correlation are taken (the mean is unchanged): a record that rattles at the grain scale
    then shows the cycle underneath (the paper's plain definitions: ``smooth`` = 0).
    """
    if not depth > 0:
        raise AnalysisError(f"--depth must be a positive plate depth in metres, got {depth}")
    x = _displacement(rec.x)
    t = _displacement(rec.t)
    if t.size != x.size:
        raise AnalysisError(f"t has {t.size} samples but x has {x.size}")
    F_D = drag_force(x, rec.F_x, depth, depth_loose)
    if smooth < 0:
        raise AnalysisError(f"the smoothing window must be a displacement >= 0 (0: none), got {smooth}")
    if smooth > 0:
        F_D = running_mean(x, F_D, smooth)
    period, peak = dominant_period(x, F_D)
    if speed is None:
        speed = (x[-1] - x[0]) / (t[-1] - t[0])
    dL, n_cross = oscillation_length(x, F_D, hysteresis)
    out = {
        "mean_force_N": float(F_D.mean()),
        "sigma_F_N": sigma_F(F_D),
        "sigma_F_halves_N": None,
        "sigma_F_standard_error_N": sigma_F_standard_error(x, F_D, hysteresis),
        "F_D_min_N": float(F_D.min()),
        "F_D_max_N": float(F_D.max()),
        "delta_L_m": dL,
        "delta_L_over_d": None if dL is None else dL / depth,
        "delta_L_standard_error_m": delta_L_standard_error(x, F_D, hysteresis),
        "n_positive_crossings": n_cross,
        "dominant_period_m": period,
        "dominant_period_over_d": None if period is None else period / depth,
        "autocorrelation_peak": peak,
        "smoothing_window_m": float(smooth),
        "mean_F_z_N": None if rec.F_z is None else float(np.mean(_as_record("F_z", rec.F_z, x.size))),
        "stationary_fraction": None,
        "theta_mean_deg": None,
        "theta_F_correlation": None,
        "drag_distance_m": float(x[-1] - x[0]),
        "samples": int(x.size),
    }
    if x.size >= 2 * MIN_SAMPLES:
        F_raw = _as_record("F_x", rec.F_x, x.size)
        out["sigma_F_halves_N"] = list(sigma_F_halves(x, running_mean(x, F_raw, smooth) if smooth > 0 else F_raw,
                                                     depth, depth_loose))
    if rec.eta_m is not None:
        out["stationary_fraction"] = stationary_fraction(t, rec.eta_m, speed, stationary_tolerance)
    if rec.theta_deg is not None:
        theta = _as_record("theta_deg", rec.theta_deg, x.size)
        out["theta_mean_deg"] = float(theta.mean())
        out["theta_F_correlation"] = theta_force_correlation(theta, F_D)
    if width is not None and bulk_density is not None:
        scale = bulk_density * gravity * width * depth**2
        out["mean_force_over_rho_g_W_d2"] = out["mean_force_N"] / scale
        out["sigma_F_over_rho_g_W_d2"] = out["sigma_F_N"] / scale
        se = out["sigma_F_standard_error_N"]
        out["sigma_F_standard_error_over_rho_g_W_d2"] = None if se is None else se / scale
    return out


def summarize(result) -> dict:
    """The summary of a model run: the analysis of its record, its cost, and the scene as run."""
    from . import __version__

    scene = result.scene
    # a model that prepares its own bed (the DEM) reports the packing it reached; forces are scaled with it
    phi0 = result.extra.get("phi0_achieved") or scene.material.phi0
    rec = Record(result.t, result.x, result.F_x, result.F_z, result.theta_deg, result.eta_m)
    out = {"model": result.model, "scene_name": scene.name, "version": __version__}
    out.update(analyze_record(rec, scene.plate.depth, scene.plate.width, scene.plate.speed,
                              bulk_density=phi0 * scene.material.grain_density, gravity=scene.bed.gravity))
    out["delta_A_over_AP"] = result.delta_A_over_AP
    out["phi0"] = phi0
    out["phi0_requested"] = scene.material.phi0
    out["phi0_minus_phi_c"] = phi0 - scene.material.phi_c
    out["cpu_seconds"] = result.cost.get("cpu_seconds")
    warnings = []
    dx = float(np.median(np.diff(result.x)))
    if out["delta_L_m"] is not None and out["delta_L_m"] < 4 * dx:
        warnings.append(f"delta_L = {out['delta_L_m']:.3g} m spans fewer than 4 samples; raise drag.sample_rate")
    out["warnings"] = warnings
    out["cost"] = {k: _jsonable(v) for k, v in result.cost.items()}
    out["model_details"] = {k: _jsonable(v) for k, v in result.extra.items()}
    out["files"] = list(result.files)
    out["scene"] = scene.to_dict()
    return out


def _jsonable(v):
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
