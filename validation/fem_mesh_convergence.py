"""Mesh convergence of the FEM plow: band width, mean force, sigma_F and Delta L on several mesh levels,
for a dense and a loose phi0, with the local law (fem.rheology = "local", fem.filter_length = 0), the
filtered law (fem.filter_length = l > 0, a Helmholtz filter of phi seen by mu_eff and tan psi) and the
nonlocal law (fem.rheology = "nonlocal": granular fluidity with the cooperativity length
xi = A d_g / sqrt(|mu - mu_qs|), A = material.nonlocal_A). See docs/localisation.md.

    nice python validation/fem_mesh_convergence.py [--quick] [--scene paper-bulk] [--laws local filtered nonlocal]
           [--levels 0.14 0.1 0.07 0.05] [--phi0 0.62 0.58] [--filter-length 0.2] [--distance 2.0]
           [--time-step 0.1] [--top fixed] [--set KEY=VALUE --tag NAME] [--add] [--jobs 2] [--probe-to 1.8] [--replot]
           [--replot --tag NAME --merge TAG] [--replot --tag NAME --compare TAG ... [--travel X]]

Writes docs/figures/fem_mesh_convergence[_<scene>].{json,md,png} (no suffix for paper-bulk; --quick:
..._quick.*; --compare: ..._<tag>_compare.md, the runs the studies share side by side). --top overrides the scene's fem.top (the study uses the fixed top: the band-width question
does not need the heap, and the moving top costs four times as much per step).

Definitions (lengths in plate depths d, forces in rho g W d^2 = scene.force_scale, rho = phi0 rho_s):

* band width w: along the horizontal line z = -d/2 the lab-frame speed s = |u + v e_x| (P2 velocity, probed
  at 801 points over 0 <= x <= 1.8 d, or to --probe-to X d for a band that reaches further) falls from the
  wedge's speed U_in to 0 across the band. U_in = max of s over the 0.5 d inside the outermost point where s
  = U_max/2. x_90 = outermost x with s >= 0.9 U_in, x_10 = first x beyond x_90 with s <= 0.1 U_in (linear
  interpolation between probe points); w = (x_10 - x_90) sin(theta), i.e. the 90 %-10 % width normal to a
  band inclined at theta (the run's fitted band angle at that step). A second measure, w_slope = U_in
  sin(theta) / max|ds/dx| (the maximum-slope width), is reported as a check. Both are measured at every step
  of the second half of the drag and averaged.
* mean force, sigma_F, Delta L: over the second half of the drag (plate travel >= X/2); sigma_F and
  Delta L by csplow.analysis (cubic drift removed, positive-slope crossings), on that half-record.
* dense share: the part of the shear work of a step done in elements denser than (phi0 + phi_c)/2
  (csplow.fem.power.power_balance): 1 when a band is cut through dense bed, 0 when it slides in its own
  dilated material; mean, min and max over the second half's steps.
* observed order between levels k, k+1, k+2 (sizes h_k > h_k+1 > h_k+2): the p that solves
  (h_k^p - h_k+1^p) / (h_k+1^p - h_k+2^p) = (q_k - q_k+1) / (q_k+1 - q_k+2)
  (Richardson; for a constant ratio r it is log(|q_k - q_k+1| / |q_k+1 - q_k+2|) / log r); undefined
  where the differences change sign (non-monotone sequence). w ~ h^alpha: least-squares log-log slope.

The fields are read without changing the solver, through csplow.fem.run's per-step callback (on_step: the
problem, the velocity and the plate force of every step), so a run that fails keeps the record up to its
failure.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import time
from pathlib import Path

import numpy as np

from csplow import analysis, load_scene
from csplow.scene import parse_assignments
from csplow.errors import InputError, SimulationError
from csplow.fem.band import X_MAX, Z_LINE, band_width, resolved_front, speed_profile
from csplow.fem.power import power_balance

import parallel  # validation/parallel.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"


# ------------------------------------------------------------------------------------------ measuring
def shear_rates(gd, I=None, rate_strengthening=None):
    """γ̇₉₉, the 99th percentile of the shear rate over the quadrature points (the tip's), and the band's
    median γ̇ (over the points with γ̇ > 0.3 γ̇₉₉, the definition of docs/localisation.md's ξ in the band);
    given the inertial number ``I`` and the rate strengthening I ∂μ_eff/∂I at the same points, their medians
    over the band too (``I_band``, ``rate_strengthening_band``: the strength's rise per e-fold of γ̇ at fixed
    φ and p, which damps a band's slip where it outweighs the dilatancy softening K (φ0 − φc)).

    >>> r = shear_rates(np.array([0.0, 0.1, 1.0, 2.0]), I=np.array([0.0, 1e-4, 0.01, 0.03]))
    >>> r["gd_band"], r["I_band"], "rate_strengthening_band" in r
    (1.5, 0.02, False)
    """
    gd99 = float(np.percentile(gd, 99))
    sel = gd > 0.3 * gd99
    out = {"gd99": gd99, "gd_band": float(np.median(gd[sel])) if sel.any() else None}
    for key, q in (("I_band", I), ("rate_strengthening_band", rate_strengthening)):
        if q is not None:
            out[key] = float(np.median(q[sel])) if sel.any() else None
    return out


def band_rates(step):
    """``shear_rates`` of one plow step (csplow.fem.run's Step) with the inertial number and the rate
    strengthening at its quadrature points: I = c_I γ̇/√p from the step's pressure (clamped as the field writer
    clamps it) and I (dμ/dI + K a), the law's own derivative."""
    gd, law = step.state["gd"], step.solver.law
    p = np.maximum(step.problem.disc.pressure(step.state["p"]), 1e-12)
    I = law.inertial(gd, p)
    return shear_rates(gd, I, I * law.dmu_eff_dI(I))


class Recorder:
    """Per step of one run (csplow.fem.run's ``on_step``): the plate force (rho_s g d^2 per unit width, as the
    solver reports it), theta, the band width, the dense share of the shear work (csplow.fem.power: the
    part done in material denser than ``phi_split``) and the flow front at half depth resolved inside the
    elements (csplow.fem.band.resolved_front, in the plate's frame; the lab speed ``threshold``); and the last
    speed profile."""

    def __init__(self, phi_split, threshold, x_max=X_MAX):
        self.phi_split = phi_split  # the dense share of the shear work counts elements denser than this
        self.threshold = threshold
        self.x_max = x_max  # the probe line's end (d): past the fine region where a wide band reaches it
        self.steps = []
        self.profile = None

    def __call__(self, step):
        xs, s = speed_profile(step.problem, step.state["u"], x_max=self.x_max)
        bw = band_width(xs, s, step.theta)
        dense = power_balance(step.solver, step.state, step.phi, self.phi_split)["dense_share"]
        self.steps.append({"F": float(step.info["F_x"]), "theta": float(step.theta),
                           "iterations": int(step.info["iterations"]), "dense_share": dense,
                           "front": resolved_front(xs, s, self.threshold), **band_rates(step), **bw})
        self.profile = (xs, s, float(step.theta))

    def checkpoint_state(self):
        """The record so far, for csplow.fem.run's checkpoints (``--checkpoints``)."""
        prof = None if self.profile is None else [self.profile[0].tolist(), self.profile[1].tolist(), self.profile[2]]
        return {"steps": self.steps, "profile": prof}

    def restore(self, value):
        self.steps = list(value["steps"])
        p = value["profile"]
        self.profile = None if p is None else (np.array(p[0]), np.array(p[1]), p[2])


# ------------------------------------------------------------------------------------------ one run
LAWS = ("local", "filtered", "nonlocal")
CHECKPOINT_EVERY = 0.5  # d of plate travel between the checkpoints of --checkpoints
OSCILLATING = 0.005  # sigma_F / <F> below which a record is steady and its Delta L is no period
QUANTITIES = ("band_width", "F_mean", "sigma_F", "delta_L_d", "band_width_slope")  # with observed orders
# the share of the second half's steps on which a band width must have been measured for it to stand for the run:
# where the flowing region reaches past the probe line's end (x_10 beyond it) a step has no width, and the mean
# over the steps that have one is that of the times the band was short (a loose bed: --probe-to)
COVERAGE_MIN = 0.9


def band_width_coverage(row):
    """The share of the second half's steps with a measured band width (None for a record without widths); a row
    that carries ``band_width_coverage`` (a summary, fem_overnonlocal_transition.measures) gives its own.

    >>> band_width_coverage({"x_d": [0, 1, 2, 3], "w_steps": [0.3, 0.3, None, 0.31]})
    0.5
    """
    if row.get("band_width_coverage") is not None:
        return row["band_width_coverage"]
    x, w = row.get("x_d") or [], row.get("w_steps") or []
    if not w or len(w) != len(x):
        return None
    half = np.asarray(x, dtype=float) >= 0.5 * x[-1]
    ws = np.array([np.nan if v is None else v for v in w], dtype=float)[half]
    return float(np.isfinite(ws).mean())


def scene_for(scene, phi0, h, law, filter_length, distance_d, time_step, max_steps=0, initial_outer=None, top=None,
              overrides=None):
    sc = load_scene(scene).with_values(overrides or {})
    d = sc.plate.depth
    ch = {"model": "fem", "material.phi0": phi0, "fem.mesh_h": h,
          "fem.filter_length": filter_length if law == "filtered" else 0.0,
          "fem.rheology": "nonlocal" if law == "nonlocal" else "local",
          "drag.distance": distance_d * d, "fem.time_step": time_step}
    if max_steps:  # --quick's cap; otherwise a --set fem.max_steps of the user's stands
        ch["fem.max_steps"] = max_steps
    if initial_outer is not None:
        ch["fem.initial_outer"] = initial_outer
    if top is not None:
        ch["fem.top"] = top
    return sc.with_values(ch)


def one(scene, phi0, h, law, filter_length, distance_d, time_step, max_steps=0, initial_outer=None, top=None,
        overrides=None, checkpoints=None, probe_to=X_MAX):
    """One run of the study. ``checkpoints``: a folder for the run's output (fields, checkpoints every
    CHECKPOINT_EVERY d); a run whose folder holds a checkpoint continues from it (``fem.resume``), with the
    record of the uninterrupted run. ``probe_to``: where the speed profile's line ends (d)."""
    from csplow.fem import run

    sc = scene_for(scene, phi0, h, law, filter_length, distance_d, time_step, max_steps, initial_outer, top, overrides)
    if checkpoints is not None:
        sc = sc.with_values({"fem.checkpoint_every": CHECKPOINT_EVERY, "fem.resume": True})
        checkpoints = Path(checkpoints) / f"{law}-phi0-{phi0:g}-h-{h:g}"
    row = {"phi0": phi0, "h": h, "filter_length": filter_length if law == "filtered" else 0.0, "law": law,
           "dt": time_step}
    t0 = time.perf_counter()
    rec = Recorder(0.5 * (phi0 + sc.material.phi_c), sc.fem.band_threshold, probe_to)
    try:
        r = run(sc, out_dir=checkpoints, on_step=parallel.reporting(rec, distance_d))
        row["error"] = None
    except (SimulationError, InputError, FloatingPointError, np.linalg.LinAlgError) as exc:
        r = None
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = time.perf_counter() - t0
    st = rec.steps
    dt = time_step if max_steps else None
    if r is not None:
        x = r.x / sc.plate.depth
        F = r.F_x / sc.force_scale
        row.update(elements=r.cost["elements"], dofs=r.cost["dofs"], steps=r.cost["steps"],
                   iterations=r.cost["nonlinear_iterations"], cpu_s=r.cost["cpu_seconds"],
                   initial_outer=r.extra["initial_outer_updates"],
                   stationary_fraction=(analysis.stationary_fraction(r.t, r.eta_m, sc.plate.speed)
                                        if r.t.size >= analysis.MIN_SAMPLES else None))
    else:
        # the record up to the failure (the run's own dt: at least 16 steps over the drag)
        nst = max(int(math.ceil(distance_d / time_step - 1e-9)), 16)
        dt = distance_d / nst if nst == 16 else time_step
        x = np.arange(len(st)) * dt
        F = np.array([s_["F"] for s_ in st]) / phi0
        row.update(steps=len(st), iterations=int(sum(s_["iterations"] for s_ in st)))
    row["x_d"] = [float(v) for v in x]
    row["F"] = [float(v) for v in F]
    row["theta_deg"] = [s_["theta"] for s_ in st]
    row["w_steps"] = [s_["w"] for s_ in st]
    # the lab frame's resolved front eta~ (d), as fem_transition.py stores it
    row["eta_resolved_d"] = [None if not math.isfinite(s_["front"]) else round(float(xi + s_["front"]), 5)
                             for xi, s_ in zip(x, st)]
    row["dense_share_start"] = st[0]["dense_share"] if st else None
    row["travel_d"] = float(x[-1]) if len(x) else 0.0
    half = np.asarray(x) >= 0.5 * (x[-1] if len(x) else 0.0)
    complete = r is not None
    row["complete"] = complete
    if len(x) >= 2:
        ws = np.array([s_["w"] for s_ in st])[half]
        wsl = np.array([s_["w_slope"] for s_ in st])[half]
        row["band_width"] = float(np.nanmean(ws)) if np.isfinite(ws).any() else None
        row["band_width_std"] = float(np.nanstd(ws)) if np.isfinite(ws).any() else None
        row["band_width_slope"] = float(np.nanmean(wsl)) if np.isfinite(wsl).any() else None
        row["band_width_coverage"] = band_width_coverage(row)
        row["x_band"] = float(np.nanmean(np.array([s_["x_band"] for s_ in st])[half]))
        ds = np.array([s_["dense_share"] for s_ in st])[half]
        row["dense_share"] = [float(np.mean(ds)), float(np.min(ds)), float(np.max(ds))]
        # means over the second half: γ̇ in v/d; I and the rate strengthening from runs that record them
        for k in ("gd99", "gd_band", "I_band", "rate_strengthening_band"):
            vals = [s_[k] for s_, keep in zip(st, half) if keep and s_.get(k) is not None]
            row[k] = float(np.mean(vals)) if vals else None
        row.update(force_statistics(np.asarray(x)[half], np.asarray(F)[half]))
    if rec.profile is not None:
        xs, s, th = rec.profile
        keep = slice(None, None, 4)
        row["profile"] = {"x_d": [round(float(v), 5) for v in xs[keep]], "s": [round(float(v), 5) for v in s[keep]],
                          "theta_deg": th, "x_at_d": row["travel_d"]}
    return row


# ------------------------------------------------------------------------------------------ orders
def force_statistics(x, F):
    """⟨F⟩, σ_F and ΔL (with its crossings) of a window of a force record (x in d), by csplow.analysis; where
    the window cannot be analysed σ_F and ΔL are None and ``analysis_note`` says why."""
    out = {"F_mean": float(np.mean(F))}
    try:
        FD = analysis.drag_force(x, F)
        dL, nc = analysis.oscillation_length(x, FD)
        out.update(sigma_F=analysis.sigma_F(FD), delta_L_d=dL, n_crossings=nc)
    except analysis.AnalysisError as exc:
        out.update(sigma_F=None, delta_L_d=None, n_crossings=0, analysis_note=str(exc))
    return out


def cut_at(row, travel):
    """A run's row as if its drag had stopped at plate travel ``travel`` d: its per-step records cut there and
    ⟨F⟩, σ_F, ΔL taken again over the second half of what is left (:func:`force_statistics`), so that a
    longer run's first part is compared with a shorter run over the same window; complete only where the run
    reached ``travel`` (within a step). What the cut does not recompute (band width, dense share, ALG2
    iterations, CPU) is dropped.

    >>> x = np.linspace(0.0, 6.0, 601)
    >>> row = {"phi0": 0.6, "law": "local", "h": 0.1, "complete": True, "x_d": list(x), "F": list(1.0 + x),
    ...        "iterations": 9000}
    >>> c = cut_at(row, 2.0)
    >>> round(c["F_mean"], 3), c["complete"], c["iterations"], round(cut_at(row, 6.5)["F_mean"], 3)
    (2.5, True, None, 5.5)
    >>> cut_at(row, 6.5)["complete"]
    False
    """
    x = np.asarray(row.get("x_d", ()), float)
    if x.size < 2:
        return {**row, "complete": False}
    n = int(np.searchsorted(x, travel + 1e-9 * max(1.0, travel), side="right"))
    keep = {k: row[k][:n] for k in ("x_d", "F", "theta_deg", "w_steps", "eta_resolved_d") if k in row}
    half = x[:n] >= 0.5 * x[n - 1]
    out = {k: v for k, v in row.items() if k in ("phi0", "h", "law", "filter_length", "dt", "elements", "dofs")}
    out.update(keep, steps=n, travel_d=float(x[n - 1]), iterations=None, cpu_s=None,
               complete=bool(row.get("complete") and x[n - 1] >= travel - 1.01 * (x[1] - x[0])))
    out.update(force_statistics(x[:n][half], np.asarray(row["F"], float)[:n][half]))
    return out


def observed_order(h, q):
    """Richardson order from three levels (h decreasing); None where undefined (non-monotone, flat)."""
    d1, d2 = q[0] - q[1], q[1] - q[2]
    if not (np.isfinite(d1) and np.isfinite(d2)) or d1 == 0 or d2 == 0 or np.sign(d1) != np.sign(d2):
        return None
    R = d1 / d2

    def f(p):
        if abs(p) < 1e-9:
            return math.log(h[0] / h[1]) / math.log(h[1] / h[2]) - R
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - R

    lo, hi = -6.0, 12.0
    if f(lo) * f(hi) > 0:
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def oscillates(row):
    """Whether a complete run's force oscillates (σ_F ≥ OSCILLATING ⟨F⟩) with a period ΔL."""
    return bool(row.get("complete") and row.get("delta_L_d") is not None and row.get("sigma_F") is not None
                and row["sigma_F"] >= OSCILLATING * row["F_mean"])


def convergence(rows, key, size="h"):
    """Orders, log-log slope and the Richardson extrapolation of quantity ``key`` over the complete levels
    (levels of the resolution ``size``: the element size h, or the time step for fem_time_step.py)."""
    ok = [r for r in rows if r.get("complete") and r.get(key) is not None]
    if key == "delta_L_d":  # a period only where the force oscillates (else: crossings of a solver-level wander)
        ok = [r for r in ok if oscillates(r)]
    if key.startswith("band_width"):  # a width measured on too few steps does not stand for its level
        ok = [r for r in ok if band_width_coverage(r) is None or band_width_coverage(r) >= COVERAGE_MIN]
    ok.sort(key=lambda r: -r[size])
    h = [r[size] for r in ok]
    q = [r[key] for r in ok]
    orders = [observed_order(h[k:k + 3], q[k:k + 3]) for k in range(len(ok) - 2)]
    out = {"h": h, "q": q, "orders": orders,
           "changes": [q[k + 1] - q[k] for k in range(len(q) - 1)]}
    if len(ok) >= 2 and all(v > 0 for v in q):
        out["loglog_slope"] = float(np.polyfit(np.log(h), np.log(q), 1)[0])
    if orders and orders[-1] is not None and orders[-1] > 0:
        p, r_ = orders[-1], h[-2] / h[-1]
        out["extrapolated"] = q[-1] + (q[-1] - q[-2]) / (r_**p - 1.0)
    return out


# ------------------------------------------------------------------------------------------ output
def _f(v, fmt):
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)


def _second_half(row):
    x, F = np.asarray(row.get("x_d", ())), np.asarray(row.get("F", ()))
    if x.size < 2:
        return x, F
    half = x >= 0.5 * x[-1]
    return x[half], F[half]


def half_window_sigma(row):
    """σ_F of each half of the analysis window (the third and fourth quarters of the drag): how much
    σ_F moves with the events that fall in the window, its sampling error; () where undefined."""
    x, F = _second_half(row)
    if x.size < 2 * analysis.MIN_SAMPLES:
        return ()
    try:
        return analysis.sigma_F_halves(x, F)
    except analysis.AnalysisError:
        return ()


def event_spacings(row):
    """The plate travel between successive positive-slope crossings of F_D over the second half of a run's
    record, in d (ΔL is their mean; with three or four events per window their spread is ΔL's sampling
    error, which the table shows beside it)."""
    x, F = _second_half(row)
    try:
        FD = analysis.drag_force(x, F)
    except analysis.AnalysisError:
        return np.array([])
    return np.diff(analysis.positive_crossings(x, FD))


def window_errors(row):
    """(SE of σ_F, SE of ΔL/d, m) over the second half of a run's record: the standard errors by
    csplow.analysis's batch means over its m load–release cycles (m − 1 degrees of freedom); the SEs are
    ``None`` where the window holds fewer than two whole cycles, and all three for a record that does not
    oscillate."""
    x, F = _second_half(row)
    if not oscillates(row):
        return None, None, None
    try:
        FD = analysis.drag_force(x, F)
        m = analysis.event_crossings(x, FD).size - 1
        return analysis.sigma_F_standard_error(x, FD), analysis.delta_L_standard_error(x, FD), m
    except analysis.AnalysisError:
        return None, None, None


def mean_force_error(row):
    """(SE of ⟨F⟩, m) over the second half of a complete run's record, by batch means over its m
    load–release cycles (:func:`csplow.analysis.mean_force_standard_error`), whether or not the force
    oscillates: a settings change that moves the mean force is weighed against it; (None, None) below two
    cycles or for an incomplete run. A sawtooth whose every cycle has the same mean has none:

    >>> x = np.linspace(0.0, 3.999, 4000)
    >>> saw = {"complete": True, "x_d": list(x), "F": list(2.0 + 0.1 * np.mod(x, 0.5))}
    >>> mean_force_error(saw), mean_force_error({**saw, "complete": False})
    ((0.0, 2), (None, None))
    """
    if not row.get("complete"):
        return None, None
    x, F = _second_half(row)
    try:
        FD = analysis.drag_force(x, F)
        se = analysis.mean_force_standard_error(x, F, F_D=FD)
        return (None, None) if se is None else (se, analysis.event_crossings(x, FD).size - 1)
    except analysis.AnalysisError:
        return None, None


def welch(change, a, b):
    """(t, p) of a change between two estimates with standard errors and cycle counts a = (SE₁, m₁),
    b = (SE₂, m₂): Welch's t = change/√(SE₁² + SE₂²) with the Welch–Satterthwaite degrees of freedom from
    m₁ − 1 and m₂ − 1, and the two-sided p-value; (None, None) where an error is undefined or both are 0.

    >>> t, p = welch(0.3, (0.1, 5), (0.1, 5))           # ν = 8: t = 2.12, p = 0.067
    >>> round(t, 2), round(p, 3)
    (2.12, 0.067)
    """
    from scipy.stats import t as student

    (s1, m1), (s2, m2) = a, b
    if s1 is None or s2 is None or m1 is None or m2 is None or min(m1, m2) < 2 or s1 ** 2 + s2 ** 2 == 0:
        return None, None
    se2 = s1 ** 2 + s2 ** 2
    nu = se2 ** 2 / (s1 ** 4 / (m1 - 1) + s2 ** 4 / (m2 - 1))
    t = change / math.sqrt(se2)
    return t, float(2 * student.sf(abs(t), nu))


def level_differences(rows, key):
    """For each (φ0, law) with two or more levels whose force oscillates: the change of ``key`` ("sigma_F"
    or "delta_L_d") from each level to the next finer one, with Welch's t and its p-value (:func:`welch`;
    p ≳ 0.05 is a change the windows' few events cannot tell from sampling error). A drift made of steps
    each within the noise shows in the second list: every coarser level against the finest one.
    Returns [(φ0, law, successive [(h_coarse, h_fine, change, t, p), ...], to_finest [...]), ...]."""
    pick = 0 if key == "sigma_F" else 1
    out = []
    for phi0, law in sorted({(r["phi0"], r["law"]) for r in rows}, key=lambda c: (-c[0], c[1])):
        rr = sorted((r for r in rows if r["phi0"] == phi0 and r["law"] == law and oscillates(r)),
                    key=lambda r: -r["h"])

        def step(a, b):
            ea, eb = window_errors(a), window_errors(b)
            change = b[key] - a[key]
            return (a["h"], b["h"], change) + welch(change, (ea[pick], ea[2]), (eb[pick], eb[2]))

        if len(rr) >= 2:
            out.append((phi0, law, [step(a, b) for a, b in zip(rr, rr[1:])], [step(a, rr[-1]) for a in rr[:-2]]))
    return out


def run_key(row):
    """What names a run of a study: (φ0, law, h)."""
    return row["phi0"], row["law"], row["h"]


def brought(entry, row):
    """The stored run ``row`` came into a study with the merge ``entry`` (of its meta's "merged" list): by
    run, or by level in a merge recorded before runs were listed."""
    if "runs" in entry:
        return any(run_key(r) == run_key(row) for r in entry["runs"])
    return row["h"] in entry.get("levels", ())


def run_commit(meta, row):
    """The commit a stored run was made on, as far as its study records it: a merged study's, an earlier
    --add's (by φ0), else the study's own; "?" where none was recorded (a run from an archive)."""
    for mg in meta.get("merged", []):
        if brought(mg, row):
            by_run = [r for r in mg.get("runs", ()) if run_key(r) == run_key(row)]
            return (by_run[0] if by_run else mg).get("commit") or "?"
    early = meta.get("earlier_runs") or {}
    if row["phi0"] in early.get("phi0", ()) and row["law"] in early.get("laws", ()):
        return early.get("commit") or "?"
    return meta.get("commit") or "?"


def compare_markdown(studies, travel=None):
    """The runs (φ0, law, h) that every study in ``studies`` ([(tag, stored json), ...]) holds, one row per
    study: what its settings change (--set, Δt, drag), ⟨F⟩, σ_F ± SE, ΔL ± SE, the cycles m, the ALG2
    iterations and the CPU time, and the change of ⟨F⟩ (± its SE, :func:`mean_force_error`), σ_F and ΔL
    from the first study with Welch's t and p (:func:`welch`). With ``travel`` (in d) every run is first cut
    there (:func:`cut_at`): the window is travel/2 … travel. ``None`` if they share no run."""
    cut = (lambda r: r) if travel is None else (lambda r: cut_at(r, travel))
    keyed = [{(r["phi0"], r["law"], r["h"]): c for r in st["runs"] for c in (cut(r),) if c["complete"]}
             for _, st in studies]
    shared = sorted(set.intersection(*(set(k) for k in keyed)), key=lambda k: (-k[0], k[1], -k[2]))
    if not shared:
        return None
    L = [f"Side by side (`fem_mesh_convergence.py --replot --tag {studies[0][0]} --compare "
         f"{' '.join(t for t, _ in studies[1:])}" + (f" --travel {travel:g}" if travel is not None else "") +
         "`): the same runs in each study, over the second half of the drag" +
         (f" cut at {travel:g} d ({travel / 2:g} … {travel:g} d of travel; ALG2 iterations and CPU left out: they are the whole run's)"
          if travel is not None else "") + "; "
         "F in ρgWd², ΔL in d; SE by batch means over the m load–release cycles of the window; t and p: Welch's "
         "test of the change from the first row of each case (p ≳ 0.05: within the windows' sampling error).", "",
         "| φ0 | law | h/d | study | commit | settings | ⟨F⟩ ± SE | σ_F ± SE | ΔL/d ± SE | m | change of ⟨F⟩ (t; p) "
         "| change of σ_F (t; p) | change of ΔL (t; p) | ALG2 its | CPU [s] |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key in shared:
        rows = [k[key] for k in keyed]
        ref, eref, fref = rows[0], window_errors(rows[0]), mean_force_error(rows[0])
        for (tag, st), r in zip(studies, rows):
            m = st["meta"]
            sets = ", ".join(f"{k} = {v}" for k, v in m.get("overrides", {}).items()) or "defaults"
            dt = f"Δt = {m['dt_per_h']:g} h" if m.get("dt_per_h") else f"Δt = {m.get('dt_d')} d/v"
            se_s, se_l, cyc = window_errors(r)
            se_F, m_F = mean_force_error(r)
            change = r["F_mean"] - ref["F_mean"]
            t, p = welch(change, (se_F, m_F), fref)
            cells = ["—" if r is ref else f"{change:+.4f} ({_f(t, '+.1f')}; {_f(p, '.2g')})"]
            for q, pick in (("sigma_F", 0), ("delta_L_d", 1)):
                if r is ref or r.get(q) is None or ref.get(q) is None or not oscillates(r):
                    cells.append("—")
                    continue
                change = r[q] - ref[q]
                t, p = welch(change, ((se_s, se_l)[pick], cyc), (eref[pick], eref[2]))
                cells.append(f"{change:+.4f} ({_f(t, '+.1f')}; {_f(p, '.2g')})")
            sig = f"{r['sigma_F']:.4f}" + (f" ± {se_s:.4f}" if se_s is not None else "")
            dl = ("—" if r.get("delta_L_d") is None or not oscillates(r) else
                  f"{r['delta_L_d']:.3f}" + (f" ± {se_l:.3f}" if se_l is not None else ""))
            L.append(f"| {key[0]:.4g} | {key[1]} | {key[2]:g} | {tag} | {run_commit(m, r)} | "
                     f"{sets}; {dt}, {m['distance_d']:g} d" + (f" cut at {travel:g} d" if travel is not None else "") +
                     " | "
                     f"{r['F_mean']:.4f}" + (f" ± {se_F:.4f}" if se_F is not None else "") +
                     f" | {sig} | {dl} | {_f(cyc if cyc is not None else m_F, 'd')} | {' | '.join(cells)} | "
                     f"{_f(r.get('iterations'), 'd')} | {_f(r.get('cpu_s'), '.0f')} |")
    return "\n".join(L) + "\n"


def markdown(rows, conv, meta):
    L = [f"FEM mesh convergence ({meta['mode']} mode, `{meta['command']}`), {meta['scene']} scene "
         f"({meta['top']} top" + (f", v = {meta['plate_speed']:.4g} m/s, Fr = v/√(gd) = {meta['froude']:.3g}"
                                  if "plate_speed" in meta else "") + f"), drag {meta['distance_d']:g} d, " + (
             f"Δt = {meta['dt_d']:.4g} d/v" if meta.get("dt_d") is not None else f"Δt = {meta['dt_per_h']:g} h (per level)")
         + ", filter length "
         f"l = {meta['filter_length']:g} d, nonlocal A d_g = {meta['A_dg_d']:.4g} d; "
         "w, w_slope in d (normal to the band, at z = −d/2), F in ρgWd², over the second half of the drag; dense "
         "share: the part of the shear work in material denser than (φ0 + φc)/2 (csplow.fem.power), mean [min, max] "
         "over the second half's steps."
         + (" **Partial: the study is still running or was stopped.**" if meta.get("partial") else ""), "",
         "| φ0 | law | h/d | elements | w | w/h | w_slope | ⟨F⟩ | σ_F ± SE (each half of the window) | ΔL/d ± SE (crossings; spacings) | dense share [min, max] | travel/d | steps "
         "| ALG2 its | wall [s] | outcome |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        w = r.get("band_width")
        out = "ok" if r["complete"] else "failed: " + r["error"].split(";")[0][:110]
        dl = r.get("delta_L_d")
        gaps, halves = event_spacings(r), half_window_sigma(r)
        se_s, se_l, _ = window_errors(r)
        if dl is not None and r["complete"] and not oscillates(r):  # crossings of a wander, no period
            dls = f"steady ({r['n_crossings']} crossings)"
        elif dl is not None:
            dls = (f"{dl:.3f}" + (f" ± {se_l:.3f}" if se_l is not None else "")
                   + f" ({r['n_crossings']}; {', '.join(f'{g:.2f}' for g in gaps)})")
        else:
            dls = f"— ({r.get('n_crossings', 0)} crossing{'s' if r.get('n_crossings', 0) != 1 else ''})"
        ds = r.get("dense_share")
        dss = f"{ds[0]:.3f} [{ds[1]:.3f}, {ds[2]:.3f}]" if ds else "—"
        cov = band_width_coverage(r)
        wcell = _f(w, '.4f') + (f" (on {100 * cov:.0f} % of the steps)" if w is not None and cov is not None
                                and cov < COVERAGE_MIN else "")
        L.append(f"| {r['phi0']:.4g} | {r['law']} | {r['h']:g} | {r.get('elements', '—')} | {wcell} | "
                 f"{_f(None if w is None else w / r['h'], '.2f')} | {_f(r.get('band_width_slope'), '.4f')} | "
                 f"{_f(r.get('F_mean'), '.4f')} | {_f(r.get('sigma_F'), '.4f')}"
                 + (f" ± {se_s:.4f}" if se_s is not None else "") + f" ({', '.join(f'{v:.4f}' for v in halves) or '—'}) | {dls} | {dss} | {r['travel_d']:.2f} | "
                 f"{r['steps']} | {r.get('iterations', '—')} | {r['wall_s']:.0f} | {out} |")
    L += ["", "Observed orders (Richardson, successive triples of complete levels, coarse → fine), log-log slope "
          "α (q ∝ h^α) and the Richardson-extrapolated limit (ΔL only over the levels whose force oscillates, "
          f"σ_F ≥ {100 * OSCILLATING:g} % of ⟨F⟩):", "",
          "| φ0 | law | quantity | levels h/d | successive changes | orders | α | extrapolated |",
          "|---|---|---|---|---|---|---|---|"]
    for c in conv:
        for key, name in (("band_width", "w"), ("F_mean", "⟨F⟩"), ("sigma_F", "σ_F"), ("delta_L_d", "ΔL/d")):
            cv = c.get(key)
            if cv is None:  # outputs written before ΔL had orders
                continue
            if len(cv["h"]) < 2:
                continue
            L.append(f"| {c['phi0']:.4g} | {c['law']} | {name} | {', '.join(f'{v:g}' for v in cv['h'])} | "
                     f"{', '.join(f'{v:+.4f}' for v in cv['changes'])} | "
                     f"{', '.join(_f(o, '.2f') for o in cv['orders']) or '—'} | {_f(cv.get('loglog_slope'), '.2f')} | "
                     f"{_f(cv.get('extrapolated'), '.4f')} |")
    diffs = {key: level_differences(rows, key) for key in ("sigma_F", "delta_L_d")}
    if any(diffs.values()):
        L += ["", "Changes from each level to the next finer one, where both oscillate, with Welch's t = Δq/√(SE₁² + SE₂²) "
              "and its two-sided p-value (SE by batch means over the m load–release cycles of each window, "
              "csplow.analysis.sigma_F_standard_error and delta_L_standard_error, m − 1 degrees of freedom each; "
              "p ≳ 0.05: not distinguishable from the windows' sampling error; with two or three cycles a window "
              "has one or two degrees of freedom, and only a large t is significant):", "",
              "| φ0 | law | quantity | successive levels h/d → h/d: change (t; p) | coarser levels → the finest |",
              "|---|---|---|---|---|"]
        for key, name in (("sigma_F", "σ_F"), ("delta_L_d", "ΔL/d")):
            for phi0, law, steps, to_finest in diffs[key]:
                L.append(f"| {phi0:.4g} | {law} | {name} | " + " | ".join("; ".join(
                    f"{a:g} → {b:g}: {d:+.4f} ({_f(t, '+.1f')}; {_f(p, '.2g')})" for a, b, d, t, p in part) or "—"
                    for part in (steps, to_finest)) + " |")
    return "\n".join(L) + "\n"


def _range_bar(a, x, values, color, lw=1.0, alpha=1.0):
    """A vertical bar at x from the smallest to the largest of ``values`` (a sampling error); none if empty."""
    values = np.asarray(values, dtype=float)
    if values.size:
        a.plot([x, x], [values.min(), values.max()], color=color, lw=lw, alpha=alpha)


def _se_bar(a, x, value, se, color):
    """± one standard error about ``value`` at x, with caps; none where the error is undefined."""
    if se is not None and value is not None:
        a.errorbar([x], [value], yerr=[se], color=color, capsize=3, lw=1.2, ls="none")


def figure(rows, meta, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = sorted({(r["phi0"], r["law"]) for r in rows}, key=lambda c: (-c[0], c[1]))
    palette = {("local", True): "C3", ("local", False): "C0", ("filtered", True): "C1", ("filtered", False): "C2",
               ("nonlocal", True): "C4", ("nonlocal", False): "C9"}
    col = {c: palette[(c[1], c[0] > meta["phi_c"])] for c in cases}
    if len(set(col.values())) < len(cases):  # several φ0 on one side of φc: one colour each
        col = {c: f"C{k}" for k, c in enumerate(cases)}
    mk = {"local": "o", "filtered": "s", "nonlocal": "^"}
    dash = {"local": "-", "filtered": "--", "nonlocal": "-."}
    fig, ax = plt.subplots(2, 3, figsize=(14, 8.2))
    hs = sorted({r["h"] for r in rows})
    for c in cases:
        rr = sorted([r for r in rows if (r["phi0"], r["law"]) == c], key=lambda r: r["h"])
        lab = f"φ0 = {c[0]:.4g}, {c[1]}" + (f" (l = {meta['filter_length']:g} d)" if c[1] == "filtered" else "")
        for k, (key, a) in enumerate((("band_width", ax[0, 0]), ("F_mean", ax[0, 1]), ("sigma_F", ax[0, 2]))):
            ok = [r for r in rr if r["complete"] and r.get(key) is not None]
            a.plot([r["h"] for r in ok], [r[key] for r in ok], marker=mk[c[1]], color=col[c], label=lab,
                   ls=dash[c[1]])
            if key == "sigma_F":  # its sampling error: ± SE (caps) and the two halves of the window (bar)
                for r in ok:
                    _range_bar(a, r["h"], half_window_sigma(r), col[c], lw=0.8, alpha=0.6)
                    _se_bar(a, r["h"], r[key], window_errors(r)[0], col[c])
            bad = [r for r in rr if not r["complete"] and r.get(key) is not None]
            if bad:
                a.plot([r["h"] for r in bad], [r[key] for r in bad], marker="x", ms=9, mew=2, ls="none", color=col[c])
    hh = np.array([min(hs), max(hs)])
    a = ax[0, 0]
    a.plot(hh, 0.8 * hh, "k:", lw=1, label="0.8 h (one element, 90 %–10 %)")
    if "filtered" in meta["laws"]:
        a.axhline(meta["filter_length"], color="grey", lw=0.8, ls="-.", label=f"filter length l = {meta['filter_length']:g} d")
    if "nonlocal" in meta["laws"]:
        a.axhline(meta["A_dg_d"], color="C4", lw=0.8, ls=":", label=f"A d_g = {meta['A_dg_d']:.3g} d")
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xlabel("element size h / d")
    a.set_ylabel("band width w / d (normal, at z = −d/2)")
    a.set_title("(a) band width")
    a.legend(fontsize=7)
    ax[0, 1].set_xlabel("element size h / d")
    ax[0, 1].set_ylabel(r"$\langle F\rangle / \rho g W d^2$ (second half)")
    ax[0, 1].set_title("(b) mean force")
    ax[0, 1].set_xscale("log")
    ax[0, 2].set_xlabel("element size h / d")
    ax[0, 2].set_ylabel(r"$\sigma_F / \rho g W d^2$ (second half, cubic drift removed)")
    ax[0, 2].set_title("(c) σ_F (± SE; bars: each half of the window)", fontsize=10)
    ax[0, 2].set_xscale("log")
    for a in ax[0, 1:]:
        a.legend(fontsize=7)
    dense = max(r["phi0"] for r in rows)
    cmap = plt.get_cmap("viridis")
    # the speed across the band, densest φ0: one panel per law; with one law, one panel per φ0
    shown = [(dense, law) for law in ("local", "nonlocal", "filtered") if law in meta["laws"]][:2]
    oscillating = [c for c in cases if any(oscillates(r) for r in rows if (r["phi0"], r["law"]) == c)]
    if len(shown) == 1 and oscillating:
        # one law whose force oscillates: the period's convergence beside the densest φ0's band profile
        a = ax[1, 1]
        for c in oscillating:
            rr = sorted([r for r in rows if (r["phi0"], r["law"]) == c and oscillates(r)], key=lambda r: r["h"])
            a.plot([r["h"] for r in rr], [r["delta_L_d"] for r in rr], marker=mk[c[1]], color=col[c],
                   label=f"φ0 = {c[0]:.4g}, {c[1]}")
            for r in rr:
                _range_bar(a, r["h"], event_spacings(r), col[c], lw=0.8, alpha=0.6)
                _se_bar(a, r["h"], r["delta_L_d"], window_errors(r)[1], col[c])
        a.set_xscale("log")
        a.set_xlabel("element size h / d")
        a.set_ylabel("ΔL / d (second half)")
        a.set_title("(e) oscillation length (± SE; bars: shortest to longest spacing)", fontsize=10)
        a.legend(fontsize=7)
    elif len(shown) == 1:
        shown = [(phi, shown[0][1]) for phi in sorted({r["phi0"] for r in rows}, reverse=True)][:2]
    if len(shown) == 1 and not oscillating:
        ax[1, 1].set_visible(False)
    for j, (phi_shown, law) in enumerate(shown):
        a = ax[1, j]
        for r in sorted([r for r in rows if r["phi0"] == phi_shown and r["law"] == law], key=lambda r: -r["h"]):
            p = r.get("profile")
            if not p:
                continue
            xs, s = np.array(p["x_d"]), np.array(p["s"])
            xb = r.get("x_band")
            xb = xb if xb is not None and np.isfinite(xb) else 0.0
            sn = math.sin(math.radians(p["theta_deg"])) if np.isfinite(p["theta_deg"]) else 1.0
            cc = cmap(hs.index(r["h"]) / max(len(hs) - 1, 1))
            a.plot((xs - xb) * sn, s, color=cc, label=f"h = {r['h']:g} d" + ("" if r["complete"] else " (failed; last step)"))
        a.set_xlim(-0.4, 0.3)
        a.set_xlabel("normal distance from the band / d (z = −d/2, last step)")
        a.set_ylabel("lab-frame speed / v")
        a.set_title(f"({'de'[j]}) φ0 = {phi_shown:.4g}, {law}: speed across the band", fontsize=10)
        a.legend(fontsize=7)
    a = ax[1, 2]
    for r in sorted([r for r in rows if r["phi0"] == dense], key=lambda r: (r["law"], -r["h"])):
        cc = cmap(hs.index(r["h"]) / max(len(hs) - 1, 1))
        a.plot(r["x_d"], r["F"], color=cc, ls=dash[r["law"]],
               label=f"{r['law']}, h = {r['h']:g}" + ("" if r["complete"] else " ✗"))
    a.set_xlabel("plate travel / d")
    a.set_ylabel(r"$F_x / \rho g W d^2$")
    a.set_title(f"(f) φ0 = {dense:.4g}: force history (" + ", ".join(f"{dash[l_]} {l_}" for l_ in meta["laws"]) + ")")
    a.legend(fontsize=6, ncol=2)
    fig.suptitle(f"FEM plow mesh convergence, {meta['scene']} scene, {meta['top']} top ({meta['mode']} mode)", fontsize=11)
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator, StrMethodFormatter

    for a in ax.ravel():  # the log-h panels: one tick per level (the minor ticks' labels overlap on a narrow range)
        if a.get_xscale() == "log":
            a.xaxis.set_major_locator(FixedLocator(hs))
            a.xaxis.set_major_formatter(StrMethodFormatter("{x:g}"))
            a.xaxis.set_minor_locator(NullLocator())
            a.xaxis.set_minor_formatter(NullFormatter())
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="2 coarse levels, dense phi0, 6 steps (about 80 s on one core)")
    ap.add_argument("--levels", type=float, nargs="+", default=None)
    ap.add_argument("--phi0", type=float, nargs="+", default=None)
    ap.add_argument("--scene", default="paper-bulk", help="shipped scene name or path (default paper-bulk)")
    ap.add_argument("--laws", nargs="+", choices=LAWS, default=None,
                    help="flow rules to compare (default: local filtered nonlocal; --quick: local nonlocal)")
    ap.add_argument("--top", choices=("fixed", "moving"), default=None,
                    help="fem.top for every run (default fixed; --set fem.top=... says the same)")
    ap.add_argument("--filter-length", type=float, default=0.2, help="l in d for the filtered law (> coarsest h)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="scene value for every run, e.g. plate.speed=0.0015 (repeatable; use with --tag)")
    ap.add_argument("--tag", default="", help="suffix of the output names (for a variant made with --set)")
    ap.add_argument("--add", action="store_true",
                    help="keep the existing output's runs of other laws or other phi0 (same scene, top, drag, dt, levels, --set values)")
    ap.add_argument("--distance", type=float, default=2.0, help="drag distance in plate depths")
    ap.add_argument("--time-step", type=float, default=0.1, help="fem.time_step in d/v")
    ap.add_argument("--dt-per-h", type=float, default=None, metavar="C",
                    help="refine the time step with the mesh: fem.time_step = C h on each level (the band's shear "
                         "per step, ~ v dt / h, stays fixed); replaces --time-step")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, one thread each (default 1)")
    ap.add_argument("--checkpoints", metavar="DIR", default=None,
                    help="keep each run's fields and checkpoints (every %g d) in DIR/<law>-phi0-<phi0>-h-<h>: the same "
                         "command run again continues each unfinished run from its last checkpoint (a study that "
                         "outlasts a session), and takes the finished ones from their last" % CHECKPOINT_EVERY)
    ap.add_argument("--probe-to", type=float, default=X_MAX, metavar="X",
                    help="end of the line z = -d/2 along which the band is measured, in d (default %g, where the "
                         "mesh's fine region ends; a wider band, as in a loose bed of a DEM-sized scene, needs more)"
                         % X_MAX)
    ap.add_argument("--replot", action="store_true", help="table, orders and figure again from the stored json")
    ap.add_argument("--merge", action="append", default=[], metavar="TAG",
                    help="with --replot: take in the runs of the study --tag TAG, run with the same settings on "
                         "other levels (a finer level run later at some phi0), for one table, orders and figure "
                         "(repeatable; merging a tag again replaces its runs)")
    ap.add_argument("--compare", nargs="+", default=[], metavar="TAG",
                    help="with --replot: a side-by-side table of the runs (phi0, law, h) that the study --tag and "
                         "the studies TAG ... share, each against the first with Welch's t "
                         "(docs/figures/<stem>_compare.md; for variants made with --set)")
    ap.add_argument("--travel", type=float, default=None, metavar="X",
                    help="with --compare: cut every run at plate travel X d first and compare over X/2 ... X d, so "
                         "that runs of different drags share a window (docs/figures/<stem>_compare_to<X>d.md)")
    a = ap.parse_args(argv)
    if a.travel is not None and not a.compare:
        ap.error("--travel cuts the runs of a --compare table; give it with --replot --compare")
    if a.travel is not None and a.travel <= 0:
        ap.error(f"--travel: a plate travel in d > 0, not {a.travel:g}")
    if (a.merge or a.compare) and not a.replot:
        ap.error("--merge and --compare combine stored studies; give them with --replot")
    if a.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {a.jobs}")
    if not 0.5 <= a.probe_to <= 20.0:
        ap.error(f"--probe-to must lie in [0.5, 20] plate depths, got {a.probe_to}")
    quick = a.quick
    levels = a.levels or ([0.14, 0.1] if quick else [0.14, 0.1, 0.07, 0.05])
    try:
        overrides = parse_assignments(a.overrides)
        sc0 = load_scene(a.scene).with_values(overrides)  # the scene validates every value, fem.top included
    except InputError as exc:
        ap.error(str(exc))
    # the study sets fem.top itself for every run, so a --set of it must not be silently overridden
    top_set = overrides.pop("fem.top", None)
    if top_set is not None and a.top is not None and top_set != a.top:
        ap.error(f"--top {a.top} and --set fem.top={top_set} disagree; give one of them")
    a.top = a.top or top_set or "fixed"
    phi_c = sc0.material.phi_c
    phis = a.phi0 or ([round(phi_c + 0.017, 4)] if quick else [round(phi_c + 0.017, 4), round(phi_c - 0.023, 4)])
    laws = a.laws or (["local", "nonlocal"] if quick else list(LAWS))
    max_steps, initial_outer = (6, 4) if quick else (0, None)
    if a.dt_per_h is not None and a.dt_per_h <= 0:
        ap.error(f"--dt-per-h must be > 0, got {a.dt_per_h}")
    nst = max(int(math.ceil(a.distance / a.time_step - 1e-9)), 16)
    # with --dt-per-h the time step is the level's (dt_d = None: it is not one number)
    dt = None if a.dt_per_h is not None else (a.distance / nst if nst == 16 else a.time_step)
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "csplow"], cwd=ROOT, capture_output=True,
                                    text=True).stdout.strip())
    except OSError:  # pragma: no cover
        commit, dirty = "?", None
    cmd = "python validation/fem_mesh_convergence.py" + (" --quick" if quick else "") + (
        f" --scene {a.scene}" if a.scene != "paper-bulk" else "") + (f" --laws {' '.join(laws)}" if a.laws else "") + (
        f" --filter-length {a.filter_length:g}" if a.filter_length != 0.2 and "filtered" in laws else "") + "".join(
        f" --set {kv}" for kv in a.overrides if not kv.strip().startswith("fem.top")) + (
        f" --top {a.top}" if a.top != "fixed" else "") + (f" --tag {a.tag}" if a.tag else "") + (
        f" --phi0 {' '.join(f'{p:g}' for p in a.phi0)}" if a.phi0 else "") + (
        f" --levels {' '.join(f'{h:g}' for h in a.levels)}" if a.levels else "") + (
        f" --distance {a.distance:g}" if a.distance != 2.0 else "") + (
        f" --time-step {a.time_step:g}" if a.time_step != 0.1 and a.dt_per_h is None else "") + (
        f" --dt-per-h {a.dt_per_h:g}" if a.dt_per_h is not None else "") + (
        f" --probe-to {a.probe_to:g}" if a.probe_to != X_MAX else "")
    meta = {"mode": "quick" if quick else "default", "command": cmd, "levels": levels, "phi0": phis,
            "scene": sc0.name, "top": a.top, "overrides": overrides,
            "plate_speed": sc0.plate.speed, "froude": sc0.plate.speed / math.sqrt(sc0.bed.gravity * sc0.plate.depth), "laws": laws, "phi_c": phi_c,
            "A_dg_d": sc0.material.nonlocal_A * sc0.material.grain_diameter / sc0.plate.depth,
            "filter_length": a.filter_length, "distance_d": a.distance, "dt_d": dt, "dt_per_h": a.dt_per_h,
            "max_steps": max_steps,
            "commit": commit, "csplow_tree_modified": dirty, "z_line_d": Z_LINE, "probe_to_d": a.probe_to,
            "started_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())}
    def study_stem(tag):
        return "fem_mesh_convergence" + ("" if sc0.name == "paper-bulk" else f"_{sc0.name}") + (
            f"_{tag}" if tag else "") + ("_quick" if quick else "")

    stem = study_stem(a.tag)
    if a.replot:
        old = stored_study(ap, stem)
        for tag in a.merge:
            other = stored_study(ap, study_stem(tag))
            try:
                old = merged_study(old, other, tag)
            except ValueError as exc:
                ap.error(f"--merge {tag}: {exc}")
        if a.compare:
            studies = [(a.tag or "(no tag)", old)] + [(tag, stored_study(ap, study_stem(tag))) for tag in a.compare]
            text = compare_markdown(studies, a.travel)
            if text is None:
                ap.error(f"--compare: the studies {', '.join(t for t, _ in studies)} share no run (phi0, law, h)")
            (FIG / f"{stem}_compare{'' if a.travel is None else f'_to{a.travel:g}d'}.md").write_text(text)
            print(text)
            return
        write(stem, old["meta"], old["runs"], old["meta"]["phi0"], with_figure=not old["meta"].get("partial"))
        return
    kept, run_phis, run_laws = [], list(phis), list(laws)
    if a.add and (FIG / f"{stem}.json").exists():
        # checked before any run: the kept runs must be comparable with the new ones
        old = json.loads((FIG / f"{stem}.json").read_text())
        om = old["meta"]
        # outputs from before --scene/--top were paper-bulk runs with its (fixed) top
        om.setdefault("top", "fixed")
        om.setdefault("scene", "paper-bulk")
        om.setdefault("overrides", {})
        om.setdefault("probe_to_d", X_MAX)
        keys = ("distance_d", "dt_d", "dt_per_h", "levels", "top", "scene", "overrides", "probe_to_d")
        if not all(om.get(k) == meta[k] for k in keys):
            ap.error(f"--add: {stem}.json was run with other settings ({ {k: om.get(k) for k in keys} }); "
                     f"this run: { {k: meta[k] for k in keys} }")
        kept = [r for r in old["runs"] if r["law"] not in laws or r["phi0"] not in phis]
        old_laws = om.get("laws", sorted({r["law"] for r in kept}))
        meta["laws"] = [l_ for l_ in LAWS if l_ in set(old_laws) | set(laws)]
        phis = list(om["phi0"]) + [p_ for p_ in phis if p_ not in om["phi0"]]
        meta["phi0"] = phis
        meta["earlier_runs"] = {"commit": om.get("commit"), "started_utc": om.get("started_utc"), "wall_s": om.get("wall_s"),
                                "laws": sorted({r["law"] for r in kept}), "phi0": sorted({r["phi0"] for r in kept})}
        meta["command"] += " --add"
    t_all = time.perf_counter()
    cases = [(phi0, law, h) for phi0 in run_phis for law in run_laws for h in sorted(levels, reverse=True)]

    def finish(rows, partial):
        rows = kept + rows
        rows.sort(key=lambda r: (phis.index(r["phi0"]) if r["phi0"] in phis else 99, LAWS.index(r["law"]), -r["h"]))
        meta["wall_s"] = time.perf_counter() - t_all
        meta["partial"] = partial
        write(stem, meta, rows, phis, with_figure=not partial)

    rows = []
    for r in run_cases(cases, a, max_steps, initial_outer, overrides):
        rows.append(r)
        print(json.dumps({k: v for k, v in r.items() if k not in ("profile", "x_d", "F", "theta_deg", "w_steps")}),
              flush=True)
        if len(rows) < len(cases):
            finish(rows, partial=True)  # a study stopped half-way keeps what it has measured
    finish(rows, partial=False)
    print(f"total wall {meta['wall_s']:.0f} s")


MERGE_KEYS = ("scene", "top", "overrides", "distance_d", "dt_d", "dt_per_h", "laws")  # what a merged study shares


def merged_study(study, other, tag):
    """``study`` (a stored json: meta, runs) with the runs of ``other``, the study ``--tag tag`` run with the
    same settings (:data:`MERGE_KEYS`): one study over all their levels and φ0, its meta saying which run came
    from where and on which commit. A run (φ0, law, h) in both must be the same record (as when ``other``
    was merged into ``study`` before, or the two merged a third); two different records of one run are
    refused. Merging a tag again replaces the runs it brought before.

    >>> m = {"scene": "s", "top": "fixed", "overrides": {}, "distance_d": 8, "dt_d": None, "dt_per_h": 0.25,
    ...      "laws": ["local"], "partial": False}
    >>> run = lambda phi0, h, F=1.0: {"phi0": phi0, "law": "local", "h": h, "F_mean": F}
    >>> a = {"meta": {**m, "levels": [0.1, 0.05], "phi0": [0.6, 0.61]},
    ...      "runs": [run(p, h) for p in (0.6, 0.61) for h in (0.1, 0.05)]}
    >>> b = {"meta": {**m, "levels": [0.035], "phi0": [0.63, 0.6]}, "runs": [run(0.63, 0.035), run(0.6, 0.035)]}
    >>> ab = merged_study(merged_study(a, b, "fine"), b, "fine")
    >>> ab["meta"]["levels"], ab["meta"]["phi0"], [e["tag"] for e in ab["meta"]["merged"]]
    ([0.1, 0.05, 0.035], [0.6, 0.61, 0.63], ['fine'])
    >>> [(r["phi0"], r["h"]) for r in ab["runs"]]
    [(0.6, 0.1), (0.6, 0.05), (0.6, 0.035), (0.61, 0.1), (0.61, 0.05), (0.63, 0.035)]

    A level both hold, at other φ0, and a run both hold with the same record:

    >>> c = {"meta": {**m, "levels": [0.05], "phi0": [0.63, 0.6]}, "runs": [run(0.63, 0.05), run(0.6, 0.05)]}
    >>> [(r["phi0"], r["h"]) for r in merged_study(a, c, "dense")["runs"]]
    [(0.6, 0.1), (0.6, 0.05), (0.61, 0.1), (0.61, 0.05), (0.63, 0.05)]
    >>> merged_study(a, {**c, "runs": [run(0.6, 0.05, F=2.0)]}, "x")
    Traceback (most recent call last):
    ...
    ValueError: runs (phi0, law, h) [(0.6, 'local', 0.05)] are in both studies with other results; merge studies of other runs
    >>> merged_study(a, {**b, "meta": {**b["meta"], "dt_per_h": 0.5}}, "x")
    Traceback (most recent call last):
    ...
    ValueError: it was run with other settings: dt_per_h 0.5 against 0.25
    """
    meta, om = dict(study["meta"]), other["meta"]
    if om.get("partial"):
        raise ValueError("its study is partial (stopped before its last run); finish it first")
    diff = [f"{k} {om.get(k)} against {meta.get(k)}" for k in MERGE_KEYS if om.get(k) != meta.get(k)]
    # studies stored before --probe-to measured along the default line
    if om.get("probe_to_d", X_MAX) != meta.get("probe_to_d", X_MAX):
        diff.append(f"probe_to_d {om.get('probe_to_d', X_MAX)} against {meta.get('probe_to_d', X_MAX)}")
    if diff:
        raise ValueError("it was run with other settings: " + "; ".join(diff))
    earlier = [e for e in meta.get("merged", []) if e["tag"] == tag]
    runs = [r for r in study["runs"] if not any(brought(e, r) for e in earlier)]
    own = {run_key(r): r for r in runs}
    clash = [run_key(r) for r in other["runs"] if run_key(r) in own and own[run_key(r)] != r]
    if clash:
        raise ValueError(f"runs (phi0, law, h) {clash} are in both studies with other results; "
                         "merge studies of other runs")
    meta["merged"] = [e for e in meta.get("merged", []) if e["tag"] != tag] + [
        {"tag": tag, "levels": om["levels"],
         "runs": [{"phi0": r["phi0"], "law": r["law"], "h": r["h"], "commit": run_commit(om, r)}
                  for r in other["runs"]],
         **{k: om.get(k) for k in ("command", "commit", "started_utc", "wall_s")}}]
    meta["levels"] = sorted({r["h"] for r in runs} | set(om["levels"]), reverse=True)
    meta["phi0"] = list(meta["phi0"]) + [p for p in om["phi0"] if p not in meta["phi0"]]
    runs += [r for r in other["runs"] if run_key(r) not in own]
    runs.sort(key=lambda r: (meta["phi0"].index(r["phi0"]), meta["laws"].index(r["law"]), -r["h"]))
    return {"meta": meta, "runs": runs}


def run_cases(cases, a, max_steps, initial_outer, overrides):
    """The runs of the study, one after another or (``--jobs`` > 1) in worker processes of one thread each;
    yields each row as it completes, finest meshes started first."""
    args = [(a.scene, phi0, h, law, a.filter_length, a.distance, a.time_step if a.dt_per_h is None else a.dt_per_h * h,
             max_steps, initial_outer, a.top,
             overrides, None if a.checkpoints is None else str(Path(a.checkpoints).resolve()), a.probe_to)
            for phi0, law, h in cases]
    if a.jobs > 1:
        args.sort(key=lambda arg: arg[2])  # finest meshes first: the longest runs start at once
    for _, row in parallel.completed(one, args, a.jobs):
        yield row


def write(stem, meta, rows, phis, with_figure=True):
    """The study's json, table and (``with_figure``) figure from its rows."""
    laws = meta["laws"]
    conv = []
    for phi0 in phis:
        for law in laws:
            rr = [r for r in rows if r["phi0"] == phi0 and r["law"] == law]
            conv.append({"phi0": phi0, "law": law, **{k: convergence(rr, k) for k in QUANTITIES}})
    write_study(stem, meta, rows, conv, markdown, figure, with_figure)
    if with_figure and len(phis) >= 3 and len(laws) == 1:
        transition_figure(rows, meta, FIG / f"{stem}_phi.png")


def wedge_cycle(meta, phi0):
    """The wedge model's A-B-C cycle for the study's scene at φ0, in ρgWd² and d (csplow.wedge)."""
    from csplow.wedge.model import scene_cycle

    sc = load_scene(meta["scene"]).with_values({**meta.get("overrides", {}), "material.phi0": phi0})
    c = scene_cycle(sc)
    # the wedge works in ½ ρ g W d², ρ = φ0 ρ_s as in the study's force unit
    return {"sigma_F": 0.5 * c.f_std, "delta_L_d": c.delta_L_over_d if c.periodic else None}


def transition_figure(rows, meta, path):
    """σ_F and ΔL against φ0 − φc on each mesh level (± SE with caps; thin bars: σ_F of each half of the
    window, the shortest and longest event spacing), with the wedge's cycle for the same law: the
    transition under refinement."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    phi_c = meta["phi_c"]
    hs = sorted({r["h"] for r in rows}, reverse=True)
    cmap = plt.get_cmap("viridis")
    phis = sorted({r["phi0"] for r in rows})
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.3))
    for k, h in enumerate(hs):
        rr = sorted([r for r in rows if r["h"] == h and r["complete"]], key=lambda r: r["phi0"])
        cc = cmap(0.9 * k / max(len(hs) - 1, 1))  # viridis ends in a yellow too pale on white
        off = (k - 0.5 * (len(hs) - 1)) * 0.0006  # side by side, so that the bars can be told apart
        x = np.array([r["phi0"] - phi_c for r in rr]) + off
        ax[0].plot(x, [r["sigma_F"] for r in rr], "o-", color=cc, label=f"h = {h:g} d, Δt = {rr[0]['dt']:g} d/v")
        for xi, r in zip(x, rr):
            _range_bar(ax[0], xi, half_window_sigma(r), cc, lw=0.8, alpha=0.6)
            _se_bar(ax[0], xi, r["sigma_F"], window_errors(r)[0], cc)
        osc = [(xi, r) for xi, r in zip(x, rr) if oscillates(r)]  # a steady run has crossings, not a period
        ax[1].plot([xi for xi, _ in osc], [r["delta_L_d"] for _, r in osc], "o-", color=cc, label=f"h = {h:g} d")
        for xi, r in osc:
            _range_bar(ax[1], xi, event_spacings(r), cc, lw=0.8, alpha=0.6)
            _se_bar(ax[1], xi, r["delta_L_d"], window_errors(r)[1], cc)
    wedge = [wedge_cycle(meta, p) for p in phis]
    ax[0].plot([p - phi_c for p in phis], [w["sigma_F"] for w in wedge], "k--", marker="s", mfc="none",
               label="wedge model, same μ(φ) (smooth plate)")
    per = [(p, w) for p, w in zip(phis, wedge) if w["delta_L_d"] is not None]
    ax[1].plot([p - phi_c for p, _ in per], [w["delta_L_d"] for _, w in per], "k--", marker="s", mfc="none",
               label="wedge model")
    for a in ax:
        a.axvline(0.0, color="grey", lw=0.8, ls=":")
        a.set_xlabel("φ0 − φc")
        a.legend(fontsize=7)
    ax[0].set_ylabel(r"$\sigma_F / \rho g W d^2$ (second half)")
    ax[0].set_title("(a) force fluctuation (± SE; bars: each half of the window)", fontsize=10)
    ax[1].set_ylabel("ΔL / d (± SE; bars: shortest to longest event spacing)")
    ax[1].set_title("(b) oscillation length", fontsize=10)
    fig.suptitle(f"{meta['laws'][0]} law, {meta['scene']}, Δt = {meta.get('dt_per_h') or meta.get('dt_d')}"
                 + (" h" if meta.get("dt_per_h") else " d/v") + f", {meta['distance_d']:g} d of drag"
                 + "".join(f", {k} = {v:g}" if isinstance(v, (int, float)) else f", {k} = {v}"
                           for k, v in meta.get("overrides", {}).items()), fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def stored_study(ap, stem):
    """The json a study wrote under docs/figures (for --replot); an argparse error, exit code 2, if it has none."""
    path = FIG / f"{stem}.json"
    if not path.exists():
        ap.error(f"--replot: no {stem}.json in {FIG}; run the study first")
    return json.loads(path.read_text())


def write_study(stem, meta, rows, conv, markdown, figure, with_figure=True):
    """A convergence study's json, its table (``markdown(rows, conv, meta)``, printed once the study is
    complete) and, ``with_figure``, its figure (``figure(rows, meta, path)``) under docs/figures."""
    FIG.mkdir(parents=True, exist_ok=True)
    (FIG / f"{stem}.json").write_text(json.dumps({"meta": meta, "runs": rows, "convergence": conv}, indent=1,
                                                 default=lambda o: None))
    md = markdown(rows, conv, meta)
    (FIG / f"{stem}.md").write_text(md)
    if not meta.get("partial"):
        print(md)
    if with_figure:
        figure(rows, meta, FIG / f"{stem}.png")


if __name__ == "__main__":
    main()
