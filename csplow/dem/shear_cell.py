"""Simple shear at controlled pressure: the DEM material's mu(I), phi_eq(I), phi_c and dilatancy K.

Cell (grain units, gravity off): periodic in x (width Lx), a rough static bottom wall (a row of
frozen grains), a rough top wall (a row of grains moved as one rigid body) sliding at V in x and
free in y under the imposed normal force P Lx (M dV_y/dt = F_y,contacts - P Lx). Shear rate from
the velocity profile of the central region (linear fit of v_x(y), which excludes wall slip),
inertial number I = gamma_dot d_g / sqrt(P/rho_s) (= gamma_dot/sqrt(P) in grain units).

Measured in the central region (3 d_g away from both walls), over the steady part of each run
(after a strain of ``strain_transient``), with standard errors from 4 block averages:
- the contact stress tensor (Love-Weber) plus the kinetic (Reynolds) stress of the fluctuations;
  p = (s_xx + s_yy)/2 and tau = sqrt(((s_xx - s_yy)/2)^2 + s_xy^2), i.e. tau = sqrt(sigma':sigma'/2)
  in 2D: **mu = tau/p is the continuum convention of the scene (= sin phi' at yield)**. The wall
  ratio s_xy/s_yy (what a shear box reads) is reported too; it equals tan(phi') only when the
  horizontal plane is the Mohr-Coulomb slip plane, so it is *not* converted into mu;
- phi: area fraction of the central window.
Fits: mu(I) = mu_s + (mu_2 - mu_s)/(1 + I0/I) (scipy curve_fit, weighted by the standard errors);
phi_eq(I) = phi_c - a I (weighted linear fit); the dilatancy slope K from dense and loose start-up
transients: tan(psi) = (dh/dt)/(h gamma_dot) (h the gap) against phi - phi_eq(I) (linear fit
through the origin, as tan psi = K (phi - phi_eq)).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from .. import rheology
from ..rheology import mu_I
from . import units
from .engine import BODY, FROZEN, MOBILE, DiskSystem  # noqa: F401

DEFAULT_I = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2)


def _row(rng, width, spread, y):
    d, xs, xc = [], [], 0.0
    while True:
        dd = 1.0 + spread * (2 * rng.random() - 1)
        if xc + dd > width:
            break
        d.append(dd)
        xs.append(xc + 0.5 * dd)
        xc += dd
    d = np.array(d)
    xs = np.array(xs) * width / xc
    return d, xs, np.full(len(d), y)


def build_cell(width=40.0, height=20.0, *, spread=0.17, kn=2e4, restitution=0.4, mu=0.5, mu_prep=0.5,
               mu_roll=0.0, eta_roll=0.3, pressure=20.0, seed=1, dt_safety=50.0, threads=1, compress_time=30.0):
    """A sheared layer compacted under ``pressure`` with friction ``mu_prep``, run friction ``mu`` restored."""
    rng = np.random.default_rng(seed)
    gn = units.gamma_n_for_restitution(restitution, kn, units.mean_pair_mass())
    dmin = 1 - spread
    dt = units.contact_time(kn, gn, math.pi * dmin**2 / 8) / dt_safety
    bd, bx, by = _row(rng, width, spread, 0.0)
    dmax = 1 + spread
    a = 1.05 * dmax
    ncol = int(width / a)
    n_grains = int(round(0.82 * width * height / (math.pi / 4 * (1 + spread**2 / 3))))
    ii = np.arange(n_grains)
    mx = (ii % ncol + 0.5) * (width / ncol)
    my = 1.0 + a * (ii // ncol + 0.5)
    md = 1.0 + spread * (2 * rng.random(len(ii)) - 1)
    td, tx, ty = _row(rng, width, spread, my.max() + a)
    d = np.concatenate([bd, md, td])
    x = np.concatenate([bx, mx, tx])
    y = np.concatenate([by, my, ty])
    kind = np.concatenate([np.full(len(bd), FROZEN), np.full(len(md), MOBILE), np.full(len(td), BODY)]).astype(np.int8)
    v = rng.normal(0, 0.1, len(d)) * (kind == MOBILE)
    s = DiskSystem(d, x, y, kind=kind, vx=v, vy=v[::-1].copy() * (kind == MOBILE), kn=kn, gn=gn, mu=mu_prep,
                   mu_roll=mu_roll, eta_roll=eta_roll, dt=dt, g=0.0, Lx=width, threads=threads)
    i0 = len(bd) + len(md)
    mass = float(np.sum(s.m[i0:])) * 5.0
    s.set_body(i0, len(d), 0.0, mass, pressure * width)
    s.run(int(compress_time / dt))
    s.mu = mu
    s.pairp[4] = mu
    s.mu_wall = mu
    s.run(int(2.0 / dt))
    return s, {"i_top": i0, "n_bottom": len(bd), "dt": dt, "gn": gn, "pressure": pressure, "width": width}


def _gap(s, info):
    i0 = info["i_top"]
    return float(np.mean(s.y[i0:]) - np.mean(s.y[: info["n_bottom"]]))


def _window(s, info):
    yb = float(np.mean(s.y[: info["n_bottom"]]))
    yt = float(np.mean(s.y[info["i_top"]:]))
    return np.array([0.0, info["width"], yb + 3.5, yt - 3.5])


def stress_now(s, info):
    """Instantaneous stress tensor of the central window: contact (Love-Weber) + kinetic part."""
    from . import kernels as K

    win = _window(s, info)
    mob = (s.kind == MOBILE) & (s.y >= win[2]) & (s.y < win[3])
    area = (win[1] - win[0]) * (win[3] - win[2])
    yy = s.y[mob]
    A = np.vstack([yy, np.ones_like(yy)]).T
    slope, icpt = np.linalg.lstsq(A, s.vx[mob], rcond=None)[0]
    sxx, syy, sxy, syx = K.contact_stress(s.x, s.y, s.vx, s.vy, s.w, s.rad, s.kind, s.nstart, s.nj, s.hist,
                                          s.kn, s.kt, s.gn, s.gt, s.mu, s.dt, s.periodic, s.Lx, win)
    m = s.m[mob]
    fx = s.vx[mob] - (slope * yy + icpt)
    fy = s.vy[mob]
    kxy = float(np.sum(m * fx * fy)) / area
    phi = float(np.sum(np.pi * s.rad[mob] ** 2) / area)
    return np.array([sxx + float(np.sum(m * fx * fx)) / area, syy + float(np.sum(m * fy * fy)) / area,
                     0.5 * (sxy + syx) + kxy, float(slope), phi])


def invariants(sxx, syy, sxy):
    """p = (s_xx + s_yy)/2, tau = sqrt(((s_xx - s_yy)/2)^2 + s_xy^2) (2D: tau = sqrt(sigma':sigma'/2))."""
    p = 0.5 * (sxx + syy)
    tau = math.sqrt((0.5 * (sxx - syy)) ** 2 + sxy**2)
    return p, tau


def shear_run(s, info, I, strain=6.0, n_samples=60, sub=8):
    """Shear at the nominal inertial number I (V = I sqrt(P) gap); per sample (an interval of
    strain/n_samples) the stress tensor averaged over ``sub`` evaluations, the mean wall forces,
    phi, gamma_dot and the gap."""
    P = info["pressure"]
    L = info["width"]
    gap = _gap(s, info)
    V = I * math.sqrt(P) * gap
    s.body[3] = V
    total_t = strain / (I * math.sqrt(P))
    nsteps = max(1, int(total_t / s.dt / (n_samples * sub)))
    out = []
    gamma = 0.0
    for k in range(n_samples):
        acc = np.zeros(5)
        fw = np.zeros(2)
        for _ in range(sub):
            _, (bfx, bfy) = s.run(nsteps)
            fw += (bfx, bfy)
            acc += stress_now(s, info)
        acc /= sub
        fw /= sub
        g = _gap(s, info)
        gamma += sub * nsteps * s.dt * V / g
        out.append({"sxx": acc[0], "syy": acc[1], "sxy": acc[2], "gamma_dot": acc[3], "phi": acc[4],
                    "wall_sxy": -fw[0] / L, "wall_syy": fw[1] / L, "gap": g, "strain": gamma})
    return out


def _block_stats(vals, nblocks=4):
    vals = np.asarray(vals, float)
    vals = vals[np.isfinite(vals)]
    blocks = np.array_split(vals, nblocks)
    means = np.array([b.mean() for b in blocks if len(b)])
    return float(vals.mean()), float(means.std(ddof=1) / math.sqrt(len(means))) if len(means) > 1 else float("nan")


def steady_state(rows, strain_transient=2.0):
    """Means and block standard errors over the rows beyond ``strain_transient``; mu from the
    averaged tensor (continuum convention), the wall ratio from the averaged wall forces."""
    sel = [r for r in rows if r["strain"] >= strain_transient]
    res = {}
    for key in ("sxx", "syy", "sxy", "gamma_dot", "phi", "wall_sxy", "wall_syy", "gap"):
        res[key], res[key + "_err"] = _block_stats([r[key] for r in sel])
    p, tau = invariants(res["sxx"], res["syy"], res["sxy"])
    res["p"], res["tau"], res["mu"] = p, tau, tau / p
    mus = []
    for blk in np.array_split(np.arange(len(sel)), 4):
        b = [sel[i] for i in blk]
        pb, tb = invariants(*(np.mean([r[k] for r in b]) for k in ("sxx", "syy", "sxy")))
        mus.append(tb / pb)
    res["mu_err"] = float(np.std(mus, ddof=1) / 2.0)
    res["wall_ratio"] = abs(res["wall_sxy"]) / res["wall_syy"]
    res["I"] = res["gamma_dot"] / math.sqrt(p)
    res["I_err"] = res["gamma_dot_err"] / math.sqrt(p)
    return res


def fit_mu_I(points):
    from scipy.optimize import curve_fit

    I = np.array([p["I"] for p in points])
    mu = np.array([p["mu"] for p in points])
    err = np.array([max(p["mu_err"], 1e-3) for p in points])

    def f(I, ms, m2, I0):
        return mu_I(I, ms, m2, I0)       # the one mu(I) that the FEM uses too

    p0 = (mu.min(), mu.max() + 0.1, 0.3)
    try:
        popt, pcov = curve_fit(f, I, mu, p0=p0, sigma=err, absolute_sigma=True,
                               bounds=([0.0, 0.0, 1e-4], [0.99, 0.99, 10.0]), maxfev=20000)
        perr = np.sqrt(np.diag(pcov))
    except RuntimeError:
        popt, perr = np.array(p0), np.full(3, np.nan)
    return {"mu_s": popt[0], "mu_s_err": perr[0], "mu_2": popt[1], "mu_2_err": perr[1], "I0": popt[2],
            "I0_err": perr[2]}


def fit_phi_eq(points):
    I = np.array([p["I"] for p in points])
    phi = np.array([p["phi"] for p in points])
    err = np.array([max(p["phi_err"], 1e-4) for p in points])
    A = np.vstack([np.ones_like(I), -I]).T / err[:, None]
    coef, *_ = np.linalg.lstsq(A, phi / err, rcond=None)
    cov = np.linalg.inv(A.T @ A)
    chi2 = float(np.sum(((phi - (coef[0] - coef[1] * I)) / err) ** 2)) / max(len(I) - 2, 1)
    cov *= max(chi2, 1.0)
    return {"phi_c": coef[0], "phi_c_err": math.sqrt(cov[0, 0]), "a": coef[1], "a_err": math.sqrt(cov[1, 1])}


def dilatancy_transient(mu_prep, I, phi_eq_fit, strain=3.0, n_samples=60, **cell):
    """Start-up from a bed compacted at friction ``mu_prep``: (phi - phi_eq(I), tan psi) pairs."""
    s, info = build_cell(mu_prep=mu_prep, **cell)
    rows = shear_run(s, info, I, strain=strain, n_samples=n_samples, sub=2)
    gaps = np.array([r["gap"] for r in rows])
    strains = np.array([r["strain"] for r in rows])
    phis = np.array([r["phi"] for r in rows])
    # tan psi = d ln(h)/d gamma (central differences, light smoothing)
    lnh = np.log(gaps)
    k = 5
    ker = np.ones(k) / k
    lnh_s = np.convolve(lnh, ker, mode="same")
    phi_s = np.convolve(phis, ker, mode="same")
    tanpsi = np.gradient(lnh_s, strains)
    sl = slice(k, len(rows) - k)
    phi_eq = phi_eq_fit["phi_c"] - phi_eq_fit["a"] * I
    return phi_s[sl] - phi_eq, tanpsi[sl]


def startup_fits(strain, phi, mu, phi_eq, mu_eq, gamma_peak_max=0.3):
    """The two dilatancy slopes of one start-up transient (a dense bed sheared from rest at fixed I).

    The critical-state law gives the bed two things to do while it dilates towards φ_eq (docs/dem.md
    "The dilatancy slope at the plow's inertial number"):

    - **dilate**, tan ψ = K_ψ (φ − φ_eq). With φ h constant in the cell, dφ/dγ = −φ tan ψ, whose solution
      relaxes 1/φ_eq − 1/φ as exp(−K_ψ φ_eq γ): K_ψ is fitted (with the starting φ) to the window's φ(γ)
      after the stress peak. Integrating instead of differentiating the gap keeps the fit out of the noise
      of d ln h/dγ;
    - **be stronger**, μ − μ(I) = K_μ (φ − φ_eq): K_μ by least squares through the origin over the same
      samples, against the fitted φ(γ) (the elastic loading before the peak is left out).

    One K serves both in the law (μ_eff = μ(I) + tan ψ, Roux & Radjai 1998); measuring them apart
    tests that. ``strain``, ``phi``, ``mu``: the samples of :func:`shear_run` (γ, the window's φ, τ/p).
    Returns K_psi, K_mu with standard errors, the peak (strain, μ, φ − φ_eq) and the number of samples used.

    >>> g = np.linspace(0.0, 2.0, 81)
    >>> phi_e, K = 0.816, 6.0
    >>> phi = phi_e / (1 - (1 - phi_e / 0.846) * np.exp(-K * phi_e * g))
    >>> f = startup_fits(g, phi, 0.24 + 3.0 * (phi - phi_e), phi_e, 0.24)
    >>> round(f["K_psi"], 6), round(f["K_mu"], 6)
    (6.0, 3.0)
    """
    from scipy.optimize import curve_fit

    g, phi, mu = (np.asarray(v, dtype=float) for v in (strain, phi, mu))
    early = np.flatnonzero(g <= gamma_peak_max)
    mu_s3 = np.convolve(mu, np.ones(3) / 3, mode="same")
    i_p = int(early[np.argmax(mu_s3[early])]) if len(early) else 0
    gs, ps, ms = g[i_p:] - g[i_p], phi[i_p:], mu[i_p:]

    def relax(gamma, phi_start, K_psi):
        return phi_eq / (1 - (1 - phi_eq / phi_start) * np.exp(-K_psi * phi_eq * gamma))

    try:
        (phi_p, K_psi), cov = curve_fit(relax, gs, ps, p0=(max(ps[0], phi_eq + 1e-3), 3.0),
                                        bounds=([0.5, 0.0], [0.95, 200.0]))
        K_psi_err = float(np.sqrt(cov[1, 1]))
    except RuntimeError:
        K_psi, K_psi_err, phi_p = float("nan"), float("nan"), float("nan")
    # the fitted φ(γ), not the window's noisy φ, as the regressor: noise in x would bias K_μ low
    x = relax(gs, phi_p, K_psi) - phi_eq if np.isfinite(K_psi) else ps - phi_eq
    y = ms - mu_eq
    K_mu = float(np.sum(x * y) / np.sum(x * x))
    K_mu_err = float(np.sqrt(np.sum((y - K_mu * x) ** 2) / max(len(x) - 1, 1) / np.sum(x * x)))
    return {"K_psi": float(K_psi), "K_psi_err": K_psi_err, "K_mu": K_mu, "K_mu_err": K_mu_err,
            "gamma_peak": float(g[i_p]), "mu_peak": float(mu[i_p]), "dphi_peak": float(phi[i_p] - phi_eq),
            "dphi_start_fit": float(phi_p - phi_eq), "n_samples": int(len(gs))}


def steady_law(fits, I):
    """(φ_eq(I), μ(I)) of the calibration's fits: the steady state a start-up transient relaxes to."""
    return (float(rheology.phi_eq(I, fits["phi_c"], fits["a"])), float(mu_I(I, fits["mu_s"], fits["mu_2"], fits["I0"])))


def startup_study(scene=None, *, fits, inertial_numbers=(0.001, 0.002, 0.005, 0.01, 0.02), preps=(0.0, 0.2),
                  seeds=(1, 2, 3), strain=2.0, n_samples=80, pressure=20.0, width=40.0, height=20.0,
                  progress=False):
    """Start-up transients of beds compacted at the frictions ``preps`` (0: the densest) and sheared at each
    inertial number, for several seeds; each run's :func:`startup_fits` against the steady law ``fits``
    (φ_eq(I) = φ_c − a I and μ(I) of :func:`calibrate`). One compacted bed per (prep, seed) is sheared at
    every I, so the I-dependence is measured on the same grains.

    Returns {'runs': [...], 'by_I': {I: K_psi, K_mu as mean ± standard error over the runs}}.
    """
    cell = _cell_settings(scene, pressure=pressure, width=width, height=height)
    runs = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(preps) * len(seeds) * len(inertial_numbers), desc="start-up transients", unit="run")
    for prep in preps:
        for seed in seeds:
            s0, info = build_cell(mu_prep=prep, **{**cell, "seed": seed})
            st = s0.state()
            for I in inertial_numbers:
                s = DiskSystem.from_state(st, threads=cell["threads"])   # copies the arrays: st stays the start
                rows = shear_run(s, info, I, strain=strain, n_samples=n_samples, sub=4)
                p_tau = np.array([invariants(r["sxx"], r["syy"], r["sxy"]) for r in rows])
                run = {"strain": [r["strain"] for r in rows], "phi": [r["phi"] for r in rows],
                       "mu": list(p_tau[:, 1] / p_tau[:, 0])}
                f = startup_fits(run["strain"], run["phi"], run["mu"], *steady_law(fits, I))
                runs.append({"I": I, "prep_friction": prep, "seed": seed, **f,
                             "p_cv": float(p_tau[:, 0].std() / p_tau[:, 0].mean()), **run})
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    return {"runs": runs, "by_I": startup_by_I(runs), "fits": fits, "pressure": pressure, "cell": [width, height],
            "strain": strain}


def startup_by_I(runs, min_dphi=0.005):
    """Mean ± standard error over the runs at each I of K_ψ, K_μ, the peak and the pressure's variation,
    counting only the runs that start at least ``min_dphi`` above φ_eq (a bed at φ_eq has nothing to fit)."""
    by_I = {}
    for I in sorted({r["I"] for r in runs}):
        sel = [r for r in runs if r["I"] == I and r["dphi_peak"] > min_dphi]
        entry = {"n_runs": len(sel)}
        for key in ("K_psi", "K_mu", "mu_peak", "dphi_peak", "p_cv"):
            v = np.array([r[key] for r in sel], float)
            v = v[np.isfinite(v)]
            entry[key] = float(v.mean()) if len(v) else float("nan")
            entry[key + "_err"] = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else float("nan")
        by_I[I] = entry
    return by_I


def startup_pooled(runs, I_lo, I_hi, min_dphi=0.005):
    """K_ψ and K_μ over the inertial numbers [I_lo, I_hi]: each bed's mean over those I first (a bed's runs
    share its grains, so they are not independent), then mean ± standard error over the beds."""
    beds = {}
    for r in runs:
        if I_lo <= r["I"] <= I_hi and r["dphi_peak"] > min_dphi:
            beds.setdefault((r["prep_friction"], r["seed"]), []).append((r["K_psi"], r["K_mu"]))
    v = np.array([np.nanmean(x, axis=0) for x in beds.values()]).reshape(-1, 2)
    n = len(v)
    err = v.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full(2, np.nan)
    mean = v.mean(axis=0) if n else np.full(2, np.nan)
    return {"I_range": [I_lo, I_hi], "n_beds": n, "K_psi": float(mean[0]), "K_psi_err": float(err[0]),
            "K_mu": float(mean[1]), "K_mu_err": float(err[1])}


def _cell_settings(scene, *, pressure, width, height, seed=1):
    """The shear cell's contact law (the scene's [dem] block, or the defaults) and geometry, checked."""
    if scene is not None:
        dem = scene.dem
        kn, e, mu, spread = dem.kn, dem.restitution, dem.grain_friction, dem.size_spread
        mu_roll, eta_roll, dt_safety, threads = dem.rolling_friction, dem.rolling_damping, dem.dt_safety, dem.threads
    else:
        kn, e, mu, spread, dt_safety, threads = 2e4, 0.4, 0.5, 0.17, 50.0, 1
        mu_roll, eta_roll = 0.0, 0.3
    if pressure <= 0 or pressure > kn / 100:
        raise InputError(f"shear-cell pressure = {pressure:g} (grain units) must lie in (0, kn/100 = {kn / 100:g}] "
                         "(rigid-grain limit kn/p >= 100)")
    return dict(width=width, height=height, spread=spread, kn=kn, restitution=e, mu=mu, mu_roll=mu_roll,
                eta_roll=eta_roll, pressure=pressure, seed=seed, dt_safety=dt_safety, threads=threads)


def calibrate(scene=None, *, inertial_numbers=DEFAULT_I, pressure=20.0, width=40.0, height=20.0, strain=6.0,
              seed=1, threads=1, out=None, quick=False, progress=False):
    """Measure mu(I), phi_eq(I), phi_c and K of the DEM material of ``scene`` (its [dem] contact
    settings) and return {'material': [material] block for an FEM scene, 'points': steady states,
    'fits': with uncertainties}. With ``out`` (a path), the block is also written there as TOML.

    ``quick``: 3 inertial numbers, strain 4, a narrower cell (a smoke run of a few minutes).
    """
    if quick:
        inertial_numbers = (0.01, 0.05, 0.2)
        strain = 4.0
        width, height = 20.0, 16.0
    cell = _cell_settings(scene, pressure=pressure, width=width, height=height, seed=seed)
    if scene is None:
        cell["threads"] = threads
    points = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(inertial_numbers) + 2, desc="shear cell", unit="run")
    s, info = build_cell(mu_prep=cell["mu"], **cell)
    for I in sorted(inertial_numbers):
        rows = shear_run(s, info, I, strain=strain)
        st = steady_state(rows)
        st["I_nominal"] = I
        points.append(st)
        if bar is not None:
            bar.update(1)
    fmu = fit_mu_I(points)
    fphi = fit_phi_eq(points)
    # dilatancy slope from a dense (frictionless compaction) and a loose (friction 2) start
    I_k = 0.02
    xs, ys = [], []
    for mu_prep in (0.0, 2.0):
        dphi, tp = dilatancy_transient(mu_prep, I_k, fphi, strain=3.0 if not quick else 2.0, **cell)
        xs.append(dphi)
        ys.append(tp)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    K = float(np.sum(x * y) / np.sum(x * x))
    resid = y - K * x
    K_err = float(math.sqrt(np.sum(resid**2) / max(len(x) - 1, 1) / np.sum(x * x)))
    fits = {**fmu, **fphi, "K": K, "K_err": K_err, "K_inertial_number": I_k, "pressure": pressure,
            "kn_over_p": cell["kn"] / pressure}
    material = {
        "phi_c": round(float(fphi["phi_c"]), 4),
        "mu_s": round(float(fmu["mu_s"]), 4),
        "mu_2": round(float(max(fmu["mu_2"], fmu["mu_s"])), 4),
        "I0": round(float(fmu["I0"]), 4),
        "dilatancy_K": round(max(K, 0.0), 3),
        "phi_eq_slope": round(max(float(fphi["a"]), 0.0), 4),
    }
    if scene is not None:
        material = {"grain_diameter": scene.material.grain_diameter, "grain_density": scene.material.grain_density,
                    "phi0": scene.material.phi0, **material}
    result = {"material": material, "points": points, "fits": fits}
    if out is not None:
        write_toml(result, out)
    return result


def write_toml(result, path) -> Path:
    """Write the [material] block (with the fits and their uncertainties as comments) to ``path``."""
    path = Path(path)
    f = result["fits"]
    lines = ["# DEM shear-cell calibration (csplow.dem.shear_cell.calibrate); continuum convention:",
             "# mu = tau/p with tau = sqrt(sigma':sigma'/2), p = tr(sigma)/2 (2D), = sin(phi') at yield.",
             f"# mu_s = {f['mu_s']:.4f} +- {f['mu_s_err']:.4f}, mu_2 = {f['mu_2']:.4f} +- {f['mu_2_err']:.4f}, "
             f"I0 = {f['I0']:.4f} +- {f['I0_err']:.4f}",
             f"# phi_c = {f['phi_c']:.4f} +- {f['phi_c_err']:.4f}, a = {f['a']:.4f} +- {f['a_err']:.4f}, "
             f"K = {f['K']:.3f} +- {f['K_err']:.3f}",
             f"# cell pressure p = {f['pressure']:g} rho_s g d_g (grain units), kn/p = {f['kn_over_p']:g}",
             "[material]"]
    for k, v in result["material"].items():
        lines.append(f"{k} = {v!r}")
    path.write_text("\n".join(lines) + "\n")
    return path
