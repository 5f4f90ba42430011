"""The paper's analysis on synthetic records whose answers are known analytically."""

import numpy as np
import pytest

from csplow import analysis as an

P, A = 0.04, 0.6          # sawtooth period (m) and peak-to-peak amplitude (N)


def sawtooth_record(noise=0.0, periods=10, n=4001, seed=1):
    x = np.linspace(0.0, periods * P, n)
    drift = 5.0 + 3.0 * x - 20.0 * x**2 + 40.0 * x**3            # slow cubic drift
    saw = A * (np.mod(x / P, 1.0) - 0.5)                         # rises over a period, then drops
    rng = np.random.default_rng(seed)
    return x, drift + saw + noise * rng.standard_normal(n), drift


def test_drift_removal_removes_a_cubic_exactly_and_keeps_the_mean():
    x = np.linspace(0, 0.5, 500)
    F = 2.0 - x + 4 * x**2 + 7 * x**3
    FD = an.remove_drift(x, F)
    assert FD == pytest.approx(np.full_like(x, F.mean()), abs=1e-12)


def test_sawtooth_period_and_amplitude_are_recovered():
    x, F, _ = sawtooth_record()
    FD = an.drag_force(x, F)
    dL, n = an.oscillation_length(x, FD)
    assert n == 10
    # The cubic detrend also removes the sawtooth's own projection on the cubics (a sawtooth
    # correlates with x), shifting crossings progressively: a bias of order 1/N^2 for N periods.
    assert dL == pytest.approx(P, rel=0.03)
    x40, F40, _ = sawtooth_record(periods=40, n=16001)
    assert an.oscillation_length(x40, an.drag_force(x40, F40))[0] == pytest.approx(P, rel=3e-3)
    # a sawtooth of peak-to-peak A has standard deviation A / sqrt(12)
    assert an.sigma_F(FD) == pytest.approx(A / np.sqrt(12), rel=0.02)


def test_noise_needs_hysteresis_and_hysteresis_recovers_the_period():
    x, F, _ = sawtooth_record(noise=0.03)
    FD = an.drag_force(x, F)
    dL_clean = an.oscillation_length(x, an.drag_force(*sawtooth_record()[:2]))[0]
    dL_plain, n_plain = an.oscillation_length(x, FD)
    dL_h, n_h = an.oscillation_length(x, FD, hysteresis=0.15)
    assert n_plain > 10 and dL_plain < 0.9 * P           # the plain definition counts noise crossings
    assert n_h == 10 and dL_h == pytest.approx(dL_clean, rel=0.01)
    assert an.sigma_F(FD) == pytest.approx(np.sqrt(A**2 / 12 + 0.03**2), rel=0.03)


def test_depth_correction():
    F = np.ones(10)
    assert an.depth_correction(F, 0.08, 0.085) == pytest.approx((0.085 / 0.08) ** 2 * F)
    x = np.linspace(0, 1, 10)
    assert an.drag_force(x, 2 * F, depth=0.08, depth_loose=0.04) == pytest.approx(0.5 * F)
    with pytest.raises(an.AnalysisError, match="positive depths"):
        an.depth_correction(F, 0.0, 0.1)


def test_edge_cases_give_clear_results_or_errors():
    x = np.linspace(0, 0.5, 200)
    # constant signal: no fluctuation, no crossing
    assert an.sigma_F(np.full(200, 3.0)) == 0.0
    assert an.oscillation_length(x, np.full(200, 3.0)) == (None, 0)
    # a pure drift is removed entirely: nothing is left to cross zero
    assert an.oscillation_length(x, an.drag_force(x, 1 + x**3)) == (None, 0)
    # a single crossing does not define a period
    assert an.oscillation_length(x, np.sin(np.pi * x / 0.5 * 1.5))[0] is None
    bad = np.sin(40 * x)
    bad[17] = np.nan
    with pytest.raises(an.AnalysisError, match="1 non-finite values .* sample 17"):
        an.drag_force(x, bad)
    with pytest.raises(an.AnalysisError, match="too short"):
        an.drag_force(x[:5], bad[:5])
    with pytest.raises(an.AnalysisError, match="decreases at sample"):
        an.drag_force(x[::-1], np.sin(40 * x))
    with pytest.raises(an.AnalysisError, match="has 199 samples"):
        an.drag_force(x, np.sin(40 * x)[:-1])


def test_stationary_fraction_of_a_stepping_front():
    # the front holds still for 0.8 s, then jumps 1 cm in 0.2 s, repeatedly: 80 % stationary
    t = np.linspace(0, 10, 10001)
    phase = np.mod(t, 1.0)
    eta = np.floor(t) * 0.01 + np.where(phase > 0.8, (phase - 0.8) / 0.2 * 0.01, 0.0)
    assert an.stationary_fraction(t, eta, speed=0.01) == pytest.approx(0.8, abs=0.01)
    assert an.stationary_fraction(t, 0.01 * t, speed=0.01) == 0.0       # advancing with the plate
    assert an.stationary_fraction(t, np.zeros_like(t), speed=0.01) == 1.0


def test_stationary_fraction_fit_recovers_phi_c():
    phi = np.linspace(0.58, 0.62, 9)
    frac = an.stationary_fraction_law(phi, 0.603, 0.004)
    fit = an.fit_stationary_fraction(phi, frac)
    assert fit["phi_c"] == pytest.approx(0.603, abs=1e-6) and fit["s"] == pytest.approx(0.004, rel=1e-4)


def test_theta_force_correlation():
    theta = np.linspace(20, 40, 50)
    assert an.theta_force_correlation(theta, 3 + 0.1 * theta) == pytest.approx(1.0)
    assert an.theta_force_correlation(theta, 3 - 0.1 * theta) == pytest.approx(-1.0)
    assert an.theta_force_correlation(theta, np.full(50, 2.0)) is None


def test_delta_A_over_AP_of_a_gaussian_ridge():
    y = np.linspace(-0.2, 0.2, 2001)
    before = np.zeros_like(y)
    after = 0.01 * np.exp(-(y / 0.03) ** 2) - 0.002 * np.exp(-(y / 0.01) ** 2)
    exact = (0.01 * 0.03 - 0.002 * 0.01) * np.sqrt(np.pi) / (0.039 * 0.08)
    assert an.delta_A_over_AP(y, before, after, 0.039, 0.08) == pytest.approx(exact, rel=1e-6)


def test_analyze_record_infers_speed_and_scales_forces():
    x, F, _ = sawtooth_record()
    t = x / 0.04
    out = an.analyze_record(an.Record(t, x, F, eta_m=np.zeros_like(x)), depth=0.08, width=0.039,
                            bulk_density=1500.0)
    assert out["delta_L_m"] == pytest.approx(P, rel=0.03) and out["delta_L_over_d"] == pytest.approx(out["delta_L_m"] / 0.08)
    assert out["stationary_fraction"] == 1.0
    assert out["mean_force_over_rho_g_W_d2"] == pytest.approx(out["mean_force_N"] / (1500 * 9.81 * 0.039 * 0.08**2))
    assert out["theta_mean_deg"] is None and out["mean_F_z_N"] is None


def test_sigma_F_halves_brackets_a_changing_amplitude():
    """A sawtooth of peak-to-peak A over 20 periods, then 2A over 20 more, on a cubic drift: each half's
    σ_F is its own amplitude's A/√12 (within 2 %: the per-half detrend's projection of 20 periods), the
    whole record's lies between them; a record of constant amplitude gives two equal halves."""
    x, F, drift = sawtooth_record(periods=40, n=16001)
    saw = F - drift
    F2 = drift + saw * np.where(x < 20 * P, 1.0, 2.0)
    lo, hi = an.sigma_F_halves(x, F2)
    assert lo == pytest.approx(A / np.sqrt(12), rel=0.02) and hi == pytest.approx(2 * A / np.sqrt(12), rel=0.02)
    assert lo < an.sigma_F(an.drag_force(x, F2)) < hi
    a, b = an.sigma_F_halves(x, F)
    assert a == pytest.approx(b, rel=0.02)
    with pytest.raises(an.AnalysisError, match="too short"):
        an.sigma_F_halves(x[:12], F[:12])


def test_force_drops_are_the_sawtooths_teeth():
    """The sawtooth falls by A (less one sample's rise) once per period: 10 drops at the period's ends, of
    size A (1 - 1/samples per period) to round-off; a small noise does not add drops of the requested size,
    and a threshold above A finds none."""
    x, F, drift = sawtooth_record()
    saw = F - drift + 1.0
    xs, size = an.force_drops(x, saw, 0.5 * A)
    per = (x.size - 1) / 10
    assert xs.size == 10
    assert np.diff(xs) == pytest.approx(np.full(9, P), abs=2 * (x[1] - x[0]))
    assert size == pytest.approx(np.full(10, A * (1 - 1 / per)), rel=1e-9)
    noisy = saw + 0.01 * A * np.random.default_rng(3).standard_normal(x.size)
    assert an.force_drops(x, noisy, 0.5 * A)[0].size == 10
    assert an.force_drops(x, saw, 1.5 * A)[0].size == 0
    with pytest.raises(an.AnalysisError, match="min_drop"):
        an.force_drops(x, saw, 0.0)


def random_events(rng, cycles, reverse=False, per_unit=200):
    """A stick-slip record of ``cycles`` whole events plus a half at each end: tooth k lasts p_k
    (uniform on 0.7-1.3) and rises by a_k (log-normal, 40 %) before it drops; ``reverse``: sudden rise,
    slow fall."""
    p, a = rng.uniform(0.7, 1.3, cycles + 2), rng.lognormal(0.0, 0.4, cycles + 2)
    starts = np.concatenate(([0.0], np.cumsum(p))) - 0.5 * p[0]
    x = np.linspace(0.0, starts[-2], int(starts[-2] * per_unit))
    k = np.clip(np.searchsorted(starts, x, side="right") - 1, 0, cycles + 1)
    tooth = a[k] * ((x - starts[k]) / p[k] - 0.5)
    return x, 3.0 + (-tooth if reverse else tooth)


def test_event_crossings_bound_whole_teeth():
    """A sawtooth drops through its mean at its ends and rises through it mid-tooth: the event crossings
    are the drops (at the period's ends to one sample, the record's last sample one of them), the paper's
    positive crossings the mid-rises; a reversed sawtooth (sudden rise) has its positive crossings as events."""
    x, F, drift = sawtooth_record()
    FD = F - drift + 5.0
    ev = an.event_crossings(x, FD)
    dx = x[1] - x[0]
    assert ev.size == 10 and np.abs(ev - P * np.arange(1, 11)).max() < 2 * dx
    assert np.abs(an.positive_crossings(x, FD) - P * (np.arange(10) + 0.5)).max() < 2 * dx
    rev = 10.0 - FD
    assert an.event_crossings(x, rev) == pytest.approx(an.positive_crossings(x, rev))


@pytest.mark.parametrize("reverse", [False, True])
def test_standard_errors_match_the_spread_over_records(reverse):
    """Over 400 records of 6 random events each (periods ±30 %, heights ±40 %), the root-mean-square of
    each record's standard error of σ_F and of ΔL equals the spread (standard deviation) of σ_F and ΔL
    between the records within 15 % (the estimates' own sampling error at 400 records is ≈ 4 %); with the
    paper's positive crossings as batch ends the σ_F estimate of the sudden-drop records would be 1.65×
    too small."""
    rng = np.random.default_rng(11)
    s, se_s, dL, se_dL = [], [], [], []
    for _ in range(400):
        x, F = random_events(rng, 6, reverse)
        s.append(an.sigma_F(F))
        se_s.append(an.sigma_F_standard_error(x, F))
        dL.append(an.oscillation_length(x, F)[0])
        se_dL.append(an.delta_L_standard_error(x, F))
    assert np.std(s, ddof=1) / np.sqrt(np.mean(np.square(se_s))) == pytest.approx(1.0, abs=0.15)
    assert np.std(dL, ddof=1) / np.sqrt(np.mean(np.square(se_dL))) == pytest.approx(1.0, abs=0.15)


def test_mean_force_standard_error_matches_the_spread_over_records():
    """Records of 6 random events whose cycles also sit at random levels (offsets of s.d. 0.15 on teeth
    of mean height 1): over 400 records the root-mean-square of each record's standard error of ⟨F⟩ equals
    the spread of ⟨F⟩ between the records within 20 % (measured 0.96; the records' partial end cycles add
    to the spread what no batch holds); without the offsets the cycles' means agree and the error is more
    than ten times smaller (measured 0.008 of it)."""
    rng = np.random.default_rng(5)
    mean, se, se_flat = [], [], []
    for _ in range(400):
        x, F = random_events(rng, 6)
        FD = F.copy()
        ev = an.event_crossings(x, FD)
        level = rng.normal(0.0, 0.15, ev.size + 1)[np.searchsorted(ev, x, side="right")]
        mean.append(np.mean(F + level))
        se.append(an.mean_force_standard_error(x, F + level, F_D=FD))
        se_flat.append(an.mean_force_standard_error(x, F, F_D=FD))
    ratio = np.std(mean, ddof=1) / np.sqrt(np.mean(np.square(se)))
    assert ratio == pytest.approx(1.0, abs=0.2), ratio
    assert np.sqrt(np.mean(np.square(se_flat))) < 0.1 * np.sqrt(np.mean(np.square(se)))


def test_standard_errors_of_a_strict_period_and_of_too_few_events():
    """A strictly periodic sawtooth has no spread between its cycles (both errors 0 to round-off of the
    sampling grid); a record with two event crossings has no error estimate (None), nor a steady one."""
    x, F, drift = sawtooth_record()
    FD = F - drift + 5.0
    assert an.sigma_F_standard_error(x, FD) < 1e-3 * an.sigma_F(FD)
    assert an.delta_L_standard_error(x, FD) < 0.05 * (x[1] - x[0])
    short = x < 2.5 * P
    assert an.sigma_F_standard_error(x[short], FD[short]) is None
    assert an.delta_L_standard_error(x[short], FD[short]) is None
    assert an.sigma_F_standard_error(x, np.full(x.size, 2.0)) is None


def test_running_mean_and_dominant_period_find_a_cycle_under_grain_noise():
    """A sawtooth of period 0.8 (amplitude 0.3) under white noise ten times its step-to-step change: the
    running mean over 0.1 keeps the tooth's size, and the autocorrelation finds the period to 2 %."""
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 6.0, 12000, endpoint=False)
    tooth = 0.3 * np.mod(x, 0.8) / 0.8
    F = 2.0 + tooth + rng.normal(0.0, 0.3, x.size)
    smooth = an.running_mean(x, F, 0.1)
    # white noise of s.d. 0.3 over the window's 200 samples leaves 0.3/sqrt(200) = 0.021
    inner = slice(100, -100)
    assert np.std(smooth[inner] - 2.0 - an.running_mean(x, tooth, 0.1)[inner]) < 0.03
    period, peak = an.dominant_period(x, smooth)
    assert period == pytest.approx(0.8, rel=0.02) and peak > 0.5
    # noise alone: no peak anywhere near a periodic one
    _, peak_noise = an.dominant_period(x, an.running_mean(x, rng.normal(0.0, 0.3, x.size), 0.1))
    assert peak_noise is None or peak_noise < 0.3
    assert an.dominant_period(x, np.ones_like(x)) == (None, None)
    with pytest.raises(an.AnalysisError, match="window"):
        an.running_mean(x, F, 0.0)
