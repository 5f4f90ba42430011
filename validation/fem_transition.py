r"""The transition in the continuum: force fluctuations, band renewal and the flow front across φc.

Question (issue 5). Gravish, Umbanhowar & Goldman (PRL 2010) found that the drag force on a plate
changes character at the onset of dilatancy φc = 0.603: below it σ_F is small and nearly constant
and the flowing region ahead of the plate advances and retreats (η "wanders"); above it the force is
periodic, σ_F grows with φ0, the period ΔL grows with φ0 and does not depend on the plate speed
(2–8 cm/s), and the shear band stays put between renewals — η is stationary for more than half of
the drag — while the (θ, F_D) trajectory cycles between the wedge model's curves F(θ; μ(φ0)) and
F(θ; μ(φc)) (their Fig. 5e). Does the critical-state continuum of csplow.fem, with its local law,
produce that transition? Where it does not, this script records the evidence; nothing is tuned.

Method. Time-dependent plow runs of the ``paper-bulk`` scene with the FEM's own defaults (fixed top,
h = 0.1 d, Δt = 0.08 d/v, tolerance 10⁻³), 8 plate depths of drag, for φ0 ∈ {0.58, 0.59, 0.60,
0.603, 0.61, 0.62, 0.63} at v = 4 cm/s, plus v = 2, 6, 8 cm/s at φ0 = 0.62, plus one control run at
φ0 = 0.62 with a smooth plate (plate.wall_friction = 0, the wedge model's assumption). Every record is
analysed by the common analysis (``csplow.analysis.analyze_record``: cubic drift removed, σ_F, ΔL from
positive-slope zero crossings, stationary fraction with the scene's speed, θ–F correlation) over the
window of plate travel x ≥ 2 d (the first band of the initial state has been replaced once by then;
``--quick``: x ≥ 1 d). Alongside, from the same runs:

* η̃, the flow front resolved inside the elements. The model's η (``RunResult.eta_m``) is the largest
  element centroid at half depth whose lab-frame speed exceeds the band threshold (0.1 v), so it moves
  in steps of one element; a front pinned in the material would then read as advancing at v between
  steps of −h, and its per-step stationary fraction would be near 0 however pinned it is. η̃ is the
  outermost point of the line z = −d/2 (1201 probes of the P2 velocity, csplow.fem.band.speed_profile)
  where the lab-frame speed is ≥ 0.1 v, linearly interpolated. Its stationary fraction uses the same
  analysis function and tolerance (|dη/dt| ≤ 0.05 v).
* band renewals: runs of consecutive steps in which the front jumps ahead, in the lab frame faster
  than 2 v, by ≥ 0.2 d in all; their number, mean spacing in plate travel and mean jump. Collapses:
  the same with the front moving backwards in the lab frame (a retreat, not a renewal).
* u_η/v, the lab-frame speed of the front per step outside the renewals and collapses: its median,
  and the shares of the window's steps in which it is carried with the plate (|u_η/v − 1| ≤ 0.1) or
  moves like the wedge model's band pivoting about its fixed surface end (0.3 ≤ u_η/v ≤ 0.7; η at half
  depth moves at v/2 along path B). A band pinned in the material has u_η = 0.
* the wedge model's cycle for the same friction law (``csplow.wedge.model.scene_cycle``: the scene's
  μ = sin φ' converted to the wedge's tan φ'): ΔL, force range F_min(μc)…F_min(μ0), σ_F, θ range
  θ_min(μ0)…θ_max. The wedge ignores wall friction (smooth plate) and picks θ by minimising F.

Forces are in newtons (for the plate's width W) and over ρ g W d² with ρ = φ0 ρ_s (``scene.force_scale``).

Result (2026-12-15, local law; docs/localisation.md "The transition in the continuum"): a periodic
sawtooth with band renewals from φ0 = 0.62 on (none at 0.61), σ_F growing above it, but a minimum of
σ_F at φc with slow wandering below, ΔL falling with φ0 above, ΔL within ±6 % over 4–8 cm/s but longer
at 2 cm/s, and a stationary fraction of 0.00–0.04 at every φ0: the front is carried with the plate or
moves at about v/2, never pinned. With a smooth plate the force and ΔL are the wedge's (1.02×, 0.93×)
while θ stays near 45°, the non-associated continuum's velocity-characteristic angle.

How to run (one run at a time; ~40–160 s each on the default mesh, ~15–25 min in all):

    nice python validation/fem_transition.py            # full: docs/figures/fem_transition.{md,json,png}
    python validation/fem_transition.py --quick         # CI smoke test, ~60-90 s on one core: *_quick.*
    python validation/fem_transition.py --replot        # table and figure again from the stored json
    python validation/fem_transition.py --jobs 2        # two runs at once (one thread each)
    python validation/fem_transition.py --distance 10 --phi0 0.62 --tag 10d   # longer drags: more events
        (beyond 10.7 d the paper's 86 cm bed is too short: add --set bed.length=1.5)
    python validation/fem_transition.py --rheology nonlocal   # the same study with another flow rule
    python validation/fem_transition.py --rheology nonlocal --set plate.depth=0.004096 \
        --set plate.speed=0.009 --tag small-plate                 # ... on the 16-grain plate (ξ resolved)

``--quick``: h = 0.14 d, Δt = 0.125 d/v, 2 d of drag, φ0 ∈ {0.58, 0.62} at 4 cm/s and 0.62 at 8 cm/s.
``--rheology NAME`` is passed to the scene as ``fem.rheology`` only where the installed csplow has that
setting (csplow.fem.settings.SETTINGS); otherwise it is ignored with a message and the local law runs.
A rheology other than the setting's default adds ``_NAME`` to the output names, so the local-law
results are never overwritten. ``--set KEY=VALUE`` (repeatable) changes the scene of every run and needs
``--tag NAME``, which ends the output names; the φ0 sweep then runs at the changed scene's speed and the
speed sweep at ½, 1½ and 2 times it (as 2, 6, 8 cm/s are for 4 cm/s) unless ``--speeds`` names them.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from csplow import analysis, load_scene
from csplow.errors import InputError, SimulationError
from csplow.scene import parse_assignments
from csplow.wedge import model as wedge

import parallel  # validation/parallel.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
SCENE = "paper-bulk"

FULL = {"phi0": [0.58, 0.59, 0.60, 0.603, 0.61, 0.62, 0.63], "speed_factors": [0.5, 1.0, 1.5, 2.0],
        "phi0_speed": 0.62, "distance_d": 8.0, "window_d": 2.0, "settings": {}, "smooth_control": True}
QUICK = {"phi0": [0.58, 0.62], "speed_factors": [1.0, 2.0], "phi0_speed": 0.62, "distance_d": 2.0, "window_d": 1.0,
         "settings": {"fem.mesh_h": 0.14, "fem.time_step": 0.125}, "smooth_control": False}
# the φ0 sweep runs at the scene's speed (paper-bulk: 4 cm/s, the paper's); the speed sweep at the
# speed_factors times it (2-8 cm/s) unless --speeds names them
RENEWAL_JUMP_D = 0.2    # a band renewal moves the front ahead of the plate by at least this (d) ...
RENEWAL_RATE = 1.0      # ... in steps where it outruns the plate (lab-frame speed > 2 v; a collapse: < 0)
PROBES = 1201           # probe points of the velocity along z = -d/2 for the resolved front η̃
STEADY = 0.005         # σ_F below this share of the mean force: a steady record, no oscillation
PAPER_S = 0.004         # width of the paper's stationary-fraction law drawn for reference (not given in
#                         the paper; the value the analysis tests use), centred on the scene's φc


# ------------------------------------------------------------------------------------- measuring
class FrontRecorder:
    """Records η̃ (the front at half depth resolved inside the elements) at every step of a FEM run, as
    csplow.fem.run's per-step callback (``on_step``); the record is in plate depths, in the plate's frame."""

    def __init__(self, threshold):
        self.threshold = threshold
        self.x_front = []

    def __call__(self, step):
        from csplow.fem.band import Z_LINE, resolved_front, speed_profile

        prob = step.problem
        xs, s = speed_profile(prob, step.state["u"], z=Z_LINE, x_max=prob.length - 1e-6, n=PROBES)
        self.x_front.append(resolved_front(xs, s, self.threshold))


def renewals(x_d, ahead_d, jump=RENEWAL_JUMP_D, rate=RENEWAL_RATE):
    """Band renewals in a record of the front's distance ahead of the plate, ``ahead_d``, against plate
    travel ``x_d`` (both in d): maximal runs of steps in which the distance grows faster than ``rate``
    times the plate's own travel (rate 1: the front's lab-frame speed exceeds 2 v), with a total growth
    of at least ``jump``. Called with −ahead_d it finds collapses: runs in which the front moves
    backwards in the lab frame. Returns (start indices, end indices, sizes).

    >>> renewals(0.1 * np.arange(8), np.array([1.0, 0.9, 0.8, 1.3, 1.45, 1.4, 1.3, 1.2]))
    ([2], [4], [0.65])
    """
    dahead, dx = np.diff(ahead_d), np.diff(x_d)
    fast = dahead > rate * dx
    starts, ends, sizes = [], [], []
    n = 0
    while n < fast.size:
        if fast[n]:
            m = n
            while m + 1 < fast.size and fast[m + 1]:
                m += 1
            total = float(ahead_d[m + 1] - ahead_d[n])
            if total >= jump:
                starts.append(n)
                ends.append(m + 1)
                sizes.append(round(total, 12))
            n = m + 1
        else:
            n += 1
    return starts, ends, sizes


def front_measures(record):
    """What the resolved front η̃ does over the analysis window of a stored record.

    Works in plate depths and plate travel (time in d/v, so the plate speed is 1): the stationary
    fraction of η̃ (csplow.analysis, |dη̃/dt| ≤ 0.05 v), the band renewals (forward jumps of the front
    ahead of the plate) and collapses (the same backwards), and the front's lab-frame speed u_η/v per
    step outside the jumps — its median and the shares of time it is carried with the plate
    (|u_η/v − 1| ≤ 0.1) or moves like the wedge's pivoting band (0.3 ≤ u_η/v ≤ 0.7).
    """
    x = np.asarray(record["x_d"], dtype=float)
    eta = np.array([np.nan if e is None else e for e in record["eta_resolved_d"]], dtype=float)
    w = x >= record["window_d"] - 1e-9
    x, eta = x[w], eta[w]
    ok = np.isfinite(eta)
    out = {"eta_resolved_valid_fraction": float(ok.mean())}
    empty = {"stationary_fraction_resolved": None, "renewals": 0, "renewal_x_d": [], "renewal_spacing_d": None,
             "renewal_jump_d": None, "collapses": 0, "collapse_x_d": [], "front_speed_median_v": None,
             "co_moving_share": None, "pivot_like_share": None}
    if ok.sum() < analysis.MIN_SAMPLES:
        return {**out, **empty}
    x, eta = x[ok], eta[ok]
    out["stationary_fraction_resolved"] = analysis.stationary_fraction(x, eta, 1.0)
    ahead = eta - x
    s, e, sizes = renewals(x, ahead)
    cs, ce, _ = renewals(x, -ahead)
    out["renewals"] = len(s)
    out["renewal_x_d"] = [float(x[i]) for i in s]
    out["renewal_spacing_d"] = float(np.mean(np.diff(out["renewal_x_d"]))) if len(s) >= 2 else None
    out["renewal_jump_d"] = float(np.mean(sizes)) if sizes else None
    out["collapses"] = len(cs)
    out["collapse_x_d"] = [float(x[i]) for i in cs]
    rate = np.diff(eta) / np.diff(x)
    quiet = np.ones(rate.size, bool)
    for i, j in zip(s + cs, e + ce):
        quiet[i:j] = False
    out["front_speed_median_v"] = float(np.median(rate[quiet])) if quiet.any() else None
    out["co_moving_share"] = float(np.mean(np.abs(rate - 1.0) <= 0.1))
    out["pivot_like_share"] = float(np.mean((rate >= 0.3) & (rate <= 0.7)))
    return out


def wedge_reference(scene):
    """The wedge model's A-B-C cycle for the scene's friction law, in N, d and degrees."""
    c = wedge.scene_cycle(scene)
    half = 0.5 * scene.force_scale  # the wedge works in units of ½ ρ g W d²
    return {"mu_0_sliding": c.mu_0, "mu_c_sliding": c.mu_c, "periodic": c.periodic,
            "delta_L_over_d": c.delta_L_over_d if c.periodic else None,
            "F_min_N": c.f_trough * half, "F_max_N": c.f_peak * half, "F_mean_N": c.f_mean * half,
            "sigma_F_N": c.f_std * half, "theta_min_deg": math.degrees(c.theta_1),
            "theta_max_deg": math.degrees(c.theta_max)}


# ------------------------------------------------------------------------------------- one run
def base_scene(overrides):
    """The study's scene: paper-bulk with the --set values."""
    return load_scene(SCENE).with_values(overrides or {})


def scene_for(phi0, speed, mode, rheology_change, wall_friction=None):
    sc = base_scene(mode.get("overrides"))
    d = sc.plate.depth
    ch = {"model": "fem", "material.phi0": phi0, "plate.speed": speed, "drag.distance": mode["distance_d"] * d,
          **mode["settings"], **rheology_change}
    if wall_friction is not None:
        ch["plate.wall_friction"] = wall_friction
    return sc.with_values(ch)


def one(phi0, speed, mode, rheology_change, wall_friction=None):
    """One FEM plow run and its analysis; a run that fails is reported, not hidden."""
    from csplow.fem import run

    sc = scene_for(phi0, speed, mode, rheology_change, wall_friction)
    d, v = sc.plate.depth, sc.plate.speed
    row = {"phi0": phi0, "phi0_minus_phi_c": phi0 - sc.material.phi_c, "speed_m_s": speed,
           "wall_friction": sc.plate.wall_friction, "force_scale_N": sc.force_scale,
           "wedge": wedge_reference(sc)}
    t0, c0 = time.perf_counter(), time.process_time()
    fr = FrontRecorder(sc.fem.band_threshold)
    try:
        r = run(sc, on_step=parallel.reporting(fr, sc.drag.distance / sc.plate.depth))
    except (SimulationError, InputError, FloatingPointError, np.linalg.LinAlgError) as exc:
        row.update(error=f"{type(exc).__name__}: {str(exc)[:300]}", wall_s=time.perf_counter() - t0,
                   steps_done=len(fr.x_front))
        return row
    row.update(wall_s=time.perf_counter() - t0, cpu_s=time.process_time() - c0, steps=r.cost["steps"],
               iterations=r.cost["nonlinear_iterations"], elements=r.cost["elements"], dofs=r.cost["dofs"])
    if len(fr.x_front) != r.x.size:  # pragma: no cover - the plow measures the band once per recorded step
        raise RuntimeError(f"front recorded at {len(fr.x_front)} steps, the force at {r.x.size}")
    eta_res = r.x + np.asarray(fr.x_front) * d
    whole = analysis.summarize(r)
    row["whole_record"] = {k: whole[k] for k in ("mean_force_N", "sigma_F_N", "delta_L_over_d",
                                                 "stationary_fraction", "theta_mean_deg", "theta_F_correlation")}
    row["delta_A_over_AP"] = r.delta_A_over_AP
    w = r.x >= (mode["window_d"] - 1e-9) * d
    rec = analysis.Record(r.t[w], r.x[w], r.F_x[w], r.F_z[w], r.theta_deg[w], r.eta_m[w])
    a = analysis.analyze_record(rec, d, sc.plate.width, v, bulk_density=sc.bulk_density, gravity=sc.bed.gravity)
    row.update({k: a[k] for k in ("mean_force_N", "sigma_F_N", "F_D_min_N", "F_D_max_N", "delta_L_over_d",
                                  "n_positive_crossings", "stationary_fraction", "theta_mean_deg",
                                  "theta_F_correlation", "mean_force_over_rho_g_W_d2", "sigma_F_over_rho_g_W_d2")})
    crossings = analysis.positive_crossings(rec.x, analysis.drag_force(rec.x, rec.F_x))
    gaps = np.diff(crossings) / d
    # how regular the oscillation is: the spread of the periods (0 for a strict period)
    row["period_cv"] = float(gaps.std() / gaps.mean()) if gaps.size >= 2 else None
    row["theta_range_deg"] = [float(r.theta_deg[w].min()), float(r.theta_deg[w].max())]
    row["record"] = {"x_d": np.round(r.x / d, 5).tolist(), "F_N": np.round(r.F_x, 5).tolist(),
                     "theta_deg": np.round(r.theta_deg, 3).tolist(), "eta_d": np.round(r.eta_m / d, 5).tolist(),
                     "eta_resolved_d": [None if not np.isfinite(e) else round(float(e), 5) for e in eta_res / d],
                     "window_d": mode["window_d"]}
    row.update(front_measures(row["record"]))
    return row


def rheology_change(name):
    """({'fem.rheology': name}, output suffix) where this csplow's FEM has that setting, else ({}, '')."""
    if name is None:
        return {}, ""
    from csplow.fem.settings import SETTINGS

    if "rheology" not in SETTINGS:
        print(f"note: this csplow's FEM has no 'fem.rheology' setting; --rheology {name} is ignored and the "
              "local law runs", file=sys.stderr)
        return {}, ""
    return {"fem.rheology": name}, ("" if name == SETTINGS["rheology"].default else f"_{name}")


# ------------------------------------------------------------------------------------- writing
def _f(v, fmt):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def window_record(r):
    """(x/d, F [N]) of a row's stored record over its analysis window, or None where it has no record."""
    rec = r.get("record")
    if not rec:
        return None
    x, F = np.asarray(rec["x_d"]), np.asarray(rec["F_N"])
    w = x >= rec["window_d"] - 1e-9
    return x[w], F[w]


def sigma_halves(r):
    """σ_F [N] of each half of the analysis window (its sampling error, csplow.analysis.sigma_F_halves), from the
    stored record (so that --replot gives it for studies run before it was measured); () where undefined."""
    xF = window_record(r)
    try:
        return () if xF is None else analysis.sigma_F_halves(*xF)
    except analysis.AnalysisError:
        return ()


def standard_errors(r):
    """(SE of σ_F [N], SE of ΔL/d) over the analysis window by csplow.analysis's batch means over its
    load–release cycles, from the stored record (as :func:`sigma_halves`); None where the window holds fewer
    than two whole cycles or the record does not oscillate."""
    xF = window_record(r)
    if xF is None or not oscillating(r):
        return None, None
    try:
        FD = analysis.drag_force(*xF)
        return analysis.sigma_F_standard_error(xF[0], FD), analysis.delta_L_standard_error(xF[0], FD)
    except analysis.AnalysisError:
        return None, None


def _pm(v, se, fmt):
    """``v ± se`` (``v`` alone where the error is undefined)."""
    return _f(v, fmt) + ("" if se is None or v is None else f" ± {format(se, fmt)}")


def table(rows):
    head = ("| φ0 | φ0−φc | v [cm/s] | plate | F_D [N] | F_D/ρgWd² | σ_F [N] ± SE (each half of the window) | σ_F/ρgWd² "
            "| ΔL/d ± SE (crossings; period CV) | renewals: n, spacing/d, jump/d; collapses | θ mean [range] (°) "
            "| r(θ, F) | stationary fraction η / η̃ | u_η/v: median; co-moving / pivot-like share "
            "| wall / CPU s, steps, ALG2 its |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        plate = "smooth" if r["wall_friction"] == 0 else f"tan δ = {r['wall_friction']:g}"
        lead = f"| {r['phi0']:.3f} | {r['phi0_minus_phi_c']:+.3f} | {100 * r['speed_m_s']:.3g} | {plate} |"
        if "error" in r:
            lines.append(lead + f" failed after {r['steps_done']} steps: {r['error'][:120]} |" + " |" * 10)
            continue
        se_s, se_l = standard_errors(r)
        lines.append(
            lead + f" {r['mean_force_N']:.4g} | {r['mean_force_over_rho_g_W_d2']:.3f} | {_pm(r['sigma_F_N'], se_s, '.3g')} "
            f"({', '.join(f'{v:.3g}' for v in sigma_halves(r)) or '—'}) | {r['sigma_F_over_rho_g_W_d2']:.4f} | "
            f"{_pm(r['delta_L_over_d'], se_l, '.2f')} ({r['n_positive_crossings']}; "
            f"{_f(r['period_cv'], '.2f')}) | {r['renewals']}, {_f(r['renewal_spacing_d'], '.2f')}, "
            f"{_f(r['renewal_jump_d'], '.2f')}; {r['collapses']} | {r['theta_mean_deg']:.1f} "
            f"[{r['theta_range_deg'][0]:.1f}, {r['theta_range_deg'][1]:.1f}] | {_f(r['theta_F_correlation'], '+.2f')} | "
            f"{_f(r['stationary_fraction'], '.2f')} / {_f(r['stationary_fraction_resolved'], '.2f')} | "
            f"{_f(r['front_speed_median_v'], '.2f')}; {_f(r['co_moving_share'], '.2f')} / "
            f"{_f(r['pivot_like_share'], '.2f')} | {r['wall_s']:.0f} / {r['cpu_s']:.0f}, {r['steps']}, "
            f"{r['iterations']} |")
    return lines


def wedge_table(rows):
    head = ("| φ0 | v [cm/s] | plate | ΔL/d FEM / wedge | F_D range [N] FEM / wedge | σ_F [N] FEM / wedge "
            "| θ range (°) FEM / wedge | mean F_D [N] FEM / wedge |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        if "error" in r:
            continue
        wg = r["wedge"]
        plate = "smooth" if r["wall_friction"] == 0 else f"tan δ = {r['wall_friction']:g}"
        lines.append(
            f"| {r['phi0']:.3f} | {100 * r['speed_m_s']:.3g} | {plate} | {_f(r['delta_L_over_d'], '.2f')} / "
            f"{_f(wg['delta_L_over_d'], '.2f')} | {r['F_D_min_N']:.4g}–{r['F_D_max_N']:.4g} / "
            f"{wg['F_min_N']:.4g}–{wg['F_max_N']:.4g} | {r['sigma_F_N']:.3g} / {wg['sigma_F_N']:.3g} | "
            f"{r['theta_range_deg'][0]:.1f}–{r['theta_range_deg'][1]:.1f} / {wg['theta_min_deg']:.1f}–"
            f"{wg['theta_max_deg']:.1f} | {r['mean_force_N']:.4g} / {wg['F_mean_N']:.4g} |")
    return lines


def write(doc, stem, with_figure=True):
    """The json, the markdown table and (``with_figure``) the figure of ``doc``; a partial doc (a sweep still
    running: ``meta["partial"]``) gets its json and table, so that a stopped sweep keeps its finished runs."""
    FIG.mkdir(parents=True, exist_ok=True)
    (FIG / f"{stem}.json").write_text(json.dumps(doc, indent=1))
    m = doc["meta"]
    text = [f"FEM transition study ({m['mode']} mode, `{m['command']}`; {m['date']}, csplow {m['version']}, "
            f"{m['code']}; law: {m['rheology']}). Analysis window: plate travel x ≥ {m['window_d']:g} d of "
            f"{m['distance_d']:g} d. φc = {m['phi_c']}.", "", *table(doc["rows"]), "",
            "The wedge model's cycle for the same friction law (csplow.wedge.model.scene_cycle; smooth plate):", "",
            *wedge_table(doc["rows"]), ""]
    if m.get("partial"):
        text.insert(1, f"\n**Partial: {len(doc['rows'])} of {m['runs_planned']} runs finished.**")
    (FIG / f"{stem}.md").write_text("\n".join(text))
    if with_figure:
        print("\n".join(text))
        plot(doc, FIG / f"{stem}.png")


def plot(doc, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in doc["rows"] if "error" not in r]
    phi_c = doc["meta"]["phi_c"]
    v_ref = doc["meta"].get("v_ref", 0.04)  # outputs from before --set ran at paper-bulk's 4 cm/s
    overrides = doc["meta"].get("overrides", {})
    sweep = sorted((r for r in rows if r["speed_m_s"] == v_ref and r["wall_friction"] > 0), key=lambda r: r["phi0"])
    smooth = [r for r in rows if r["wall_friction"] == 0]
    speeds = sorted((r for r in rows if r["phi0"] == doc["meta"]["phi0_speed"] and r["wall_friction"] > 0),
                    key=lambda r: r["speed_m_s"])
    base = base_scene(overrides)
    grid = np.linspace(min([0.578] + [r["phi0"] for r in rows]), max([0.632] + [r["phi0"] for r in rows]), 121)
    wedge_grid = [wedge_reference(base.with_values({"material.phi0": p})) for p in grid]
    dphi = grid - phi_c

    fig, ax = plt.subplots(3, 3, figsize=(15, 13.5))
    a = ax[0, 0]
    a.plot(dphi, [w["sigma_F_N"] for w in wedge_grid], "k-", lw=1, label="wedge cycle (closed form)")
    a.plot([r["phi0_minus_phi_c"] for r in sweep], [r["sigma_F_N"] for r in sweep], "o-", color="C0",
           label=f"FEM, tan δ = {base.plate.wall_friction:g}, {100 * v_ref:.3g} cm/s")
    if smooth:
        a.plot([r["phi0_minus_phi_c"] for r in smooth], [r["sigma_F_N"] for r in smooth], "s", color="C3",
               label="FEM, smooth plate")
    a.axvline(0, color="grey", lw=0.5, ls="--")
    a.set_xlabel(r"$\phi_0-\phi_c$")
    a.set_ylabel(r"$\sigma_F$ [N]")
    a.set_title(r"(a) force fluctuations $\sigma_F$")
    a.legend(fontsize=8)

    a = ax[0, 1]
    a.plot(dphi, [w["delta_L_over_d"] if w["periodic"] else np.nan for w in wedge_grid], "k-", lw=1,
           label="wedge cycle")
    a.plot([r["phi0_minus_phi_c"] for r in sweep], [r["delta_L_over_d"] or np.nan for r in sweep], "-",
           color="C0", lw=1)
    osc = [oscillating(r) for r in sweep]
    a.plot([r["phi0_minus_phi_c"] for r, o in zip(sweep, osc) if o],
           [r["delta_L_over_d"] or np.nan for r, o in zip(sweep, osc) if o], "o", color="C0",
           label=r"FEM $\Delta L$ (force crossings)")
    a.plot([r["phi0_minus_phi_c"] for r, o in zip(sweep, osc) if not o],
           [r["delta_L_over_d"] or np.nan for r, o in zip(sweep, osc) if not o], "o", mfc="none", color="C0",
           label=rf"... where $\sigma_F$ < {100 * STEADY:g} % of $F_D$ (no oscillation)")
    a.plot([r["phi0_minus_phi_c"] for r in sweep], [r["renewal_spacing_d"] or np.nan for r in sweep], "^--",
           color="C2", label="FEM band-renewal spacing")
    if smooth:
        a.plot([r["phi0_minus_phi_c"] for r in smooth], [r["delta_L_over_d"] or np.nan for r in smooth], "s",
               color="C3", label=r"FEM smooth plate, $\Delta L$")
    a.axvline(0, color="grey", lw=0.5, ls="--")
    a.set_xlabel(r"$\phi_0-\phi_c$")
    a.set_ylabel(r"$\Delta L / d$")
    a.set_ylim(0, 1.5 * max([1.0] + [r["delta_L_over_d"] for r in sweep if r["delta_L_over_d"]]))
    a.set_title(r"(b) oscillation length $\Delta L$")
    a.legend(fontsize=7, loc="upper right")

    a = ax[0, 2]
    a.plot(grid, analysis.stationary_fraction_law(grid, phi_c, PAPER_S), "k-", lw=1,
           label=f"paper's law, $\\phi_c$ = {phi_c}, s = {PAPER_S} (illustrative)")
    a.plot([r["phi0"] for r in sweep], [r["stationary_fraction"] for r in sweep], "o-", color="C0",
           label=r"FEM, $\eta$ (element front)")
    a.plot([r["phi0"] for r in sweep], [_nan(r["stationary_fraction_resolved"]) for r in sweep], "v-", color="C1",
           label=r"FEM, $\tilde\eta$ (resolved front)")
    a.plot([r["phi0"] for r in sweep], [_nan(r["co_moving_share"]) for r in sweep], "x:", color="C4",
           label=r"FEM share of time the front moves with the plate ($u_\eta \approx v$)")
    a.plot([r["phi0"] for r in sweep], [_nan(r["pivot_like_share"]) for r in sweep], "+:", color="C5",
           label=r"FEM share like the wedge's pivoting band ($u_\eta \approx v/2$)")
    a.axhline(0.5, color="grey", lw=0.5)
    a.axvline(phi_c, color="grey", lw=0.5, ls="--")
    a.set_xlabel(r"$\phi_0$")
    a.set_ylabel(r"share of the drag time")
    a.set_ylim(-0.05, 1.6)
    a.set_title(r"(c) is the flow front pinned?")
    a.legend(fontsize=7, loc="upper left")

    loose = sweep[0] if sweep else None
    # the dense example is the φ0 of the speed sweep and the smooth-plate control, so all three compare
    dense = next((r for r in sweep if r["phi0"] == doc["meta"]["phi0_speed"]), sweep[-1] if sweep else None)
    for a, r, tag in ((ax[1, 0], loose, "(d) loose"), (ax[1, 1], dense, "(e) dense")):
        if r is None:
            a.set_visible(False)
            continue
        points = trajectory(a, r, tag, smooth[0] if (smooth and r is dense) else None, overrides)
        fig.colorbar(points, ax=a, pad=0.01, fraction=0.04, label="plate travel x / d")

    a = ax[1, 2]
    if speeds:
        vs = [100 * r["speed_m_s"] for r in speeds]
        a.plot(vs, [_nan(r["delta_L_over_d"]) for r in speeds], "o-", color="C0", label=r"FEM $\Delta L$")
        a.plot(vs, [_nan(r["renewal_spacing_d"]) for r in speeds], "^--", color="C2", label="FEM renewal spacing")
        wl = speeds[0]["wedge"]["delta_L_over_d"]
        if wl:
            a.axhline(wl, color="k", lw=1, label="wedge cycle (no speed in it)")
        a.set_ylim(0, 1.25 * max([wl or 0] + [v for r in speeds for v in (r["delta_L_over_d"], r["renewal_spacing_d"])
                                               if v is not None]))
        a2 = a.twinx()
        a2.plot(vs, [r["sigma_F_N"] for r in speeds], "s:", color="C3", label=r"FEM $\sigma_F$ (right)")
        a2.set_ylabel(r"$\sigma_F$ [N]", color="C3")
        a2.set_ylim(bottom=0)
        h1, l1 = a.get_legend_handles_labels()
        h2, l2 = a2.get_legend_handles_labels()
        a.legend(h1 + h2, l1 + l2, fontsize=8, loc="lower right")
    a.set_xlabel("plate speed v [cm/s]")
    a.set_ylabel(r"$\Delta L / d$")
    a.set_title(rf"(f) speed, $\phi_0$ = {doc['meta']['phi0_speed']}")

    records(ax[2, 0], ax[2, 1], sweep, smooth, phi_c)

    a = ax[2, 2]
    a.plot(grid, [w["F_mean_N"] for w in wedge_grid], "k-", lw=1, label="wedge, cycle mean (smooth plate)")
    a.fill_between(grid, [w["F_min_N"] for w in wedge_grid], [w["F_max_N"] for w in wedge_grid], color="k",
                   alpha=0.12, lw=0, label="wedge, force range")
    a.errorbar([r["phi0"] for r in sweep], [r["mean_force_N"] for r in sweep], yerr=[r["sigma_F_N"] for r in sweep],
               fmt="o-", color="C0", capsize=3, label=r"FEM, tan δ = 0.3 (bars: $\sigma_F$)")
    if smooth:
        a.errorbar([r["phi0"] for r in smooth], [r["mean_force_N"] for r in smooth],
                   yerr=[r["sigma_F_N"] for r in smooth], fmt="s", color="C3", capsize=3, label="FEM, smooth plate")
    a.axvline(phi_c, color="grey", lw=0.5, ls="--")
    a.set_xlabel(r"$\phi_0$")
    a.set_ylabel(r"mean $F_D$ [N]")
    a.set_title(r"(i) mean drag force")
    a.legend(fontsize=8)
    fig.suptitle(f"FEM plow across $\\phi_c$ ({doc['meta']['mode']}, law: {doc['meta']['rheology']}; "
                 f"paper-bulk" + "".join(f", {k} = {v}" for k, v in overrides.items())
                 + f", h = {doc['meta']['mesh_h']:g} d, window x ≥ {doc['meta']['window_d']:g} d)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _nan(v):
    return np.nan if v is None else v


def oscillating(r):
    """Whether the record oscillates at all: σ_F at least STEADY of the mean force (else its ΔL is the
    period of a wander far below any force event and means little)."""
    return r["sigma_F_N"] >= STEADY * r["mean_force_N"]


def records(a_force, a_front, sweep, smooth, phi_c):
    """(g) F_D against plate travel and (h) the resolved front's distance ahead of the plate, η̃ − x,
    for a few runs (offset for legibility). In (h) a band pinned in the material falls with slope −1,
    the wedge's pivoting band (η at half depth moving at v/2) with slope −½, a co-moving front is flat."""
    pick = [r for r in sweep if r["phi0"] in (min(p["phi0"] for p in sweep), 0.603, 0.61, 0.62, 0.63)]
    pick += smooth[:1]
    palette = iter(["C0", "C1", "C2", "C4", "C9", "C5"])
    # the records' offset: 0.4 ρgWd² (1.5 N on paper-bulk), so that a smaller plate's mN records show
    offset = 0.4 * (pick[0]["force_scale_N"] if pick else 3.8)
    for k, r in enumerate(pick):
        rec = r["record"]
        x = np.asarray(rec["x_d"])
        w = x >= rec["window_d"] - 1e-9
        FD = analysis.drag_force(x[w], np.asarray(rec["F_N"])[w])
        lab = rf"$\phi_0$ = {r['phi0']}" + (", smooth" if r["wall_friction"] == 0 else "")
        col = "C3" if r["wall_friction"] == 0 else next(palette)
        a_force.plot(x[w], FD - FD.mean() + offset * k, color=col, lw=1, label=lab)
        eta = np.array([np.nan if e is None else e for e in rec["eta_resolved_d"]])
        a_front.plot(x[w], eta[w] - x[w] + 1.0 * k, color=col, lw=1, label=lab)
    a_force.set_xlabel("plate travel x / d")
    a_force.set_ylabel(rf"$F_D - \langle F_D\rangle$ [N], offset by {offset:.3g} N")
    a_force.set_title(r"(g) force records")
    a_force.set_ylim(top=a_force.get_ylim()[1] + offset)
    a_force.legend(fontsize=7, loc="upper left", ncol=3)
    x0, x1 = a_front.get_xlim()
    y0 = a_front.get_ylim()[1] + 1.2
    a_front.set_ylim(top=y0 + 0.2)
    for slope, ls, lab in ((-1.0, "--", "pinned in the material"), (-0.5, ":", "wedge's pivoting band")):
        a_front.plot([x0 + 0.3, x0 + 1.3], [y0, y0 + slope], "k", ls=ls, lw=1, label=lab)
    a_front.set_xlabel("plate travel x / d")
    a_front.set_ylabel(r"front ahead of the plate $(\tilde\eta - x)/d$, offset by 1")
    a_front.set_title(r"(h) flow front at half depth, plate frame")
    a_front.legend(fontsize=7, loc="lower right", ncol=2)


def trajectory(a, r, tag, smooth=None, overrides=None):
    """(θ, F_D) of one run over the wedge curves F(θ; μ(φ0)) and F(θ; μ(φc)) and the wedge's own cycle."""
    sc = base_scene(overrides).with_values({"material.phi0": r["phi0"]})
    half = 0.5 * sc.force_scale
    wg = r["wedge"]
    th = np.radians(np.linspace(10, 60, 400))
    for mu, col, lab in ((wg["mu_0_sliding"], "r", r"\phi_0"), (wg["mu_c_sliding"], "b", r"\phi_c")):
        F = wedge.force(th, mu) * half
        a.plot(np.degrees(th), np.where(F < 40, F, np.nan), col, lw=1,
               label=rf"wedge $F(\theta;\mu({lab}))$, $\mu$ = {mu:.3f}")
    if wg["periodic"]:
        c = wedge.cycle(wg["mu_0_sliding"], wg["mu_c_sliding"])
        path_b = np.linspace(c.theta_1, c.theta_max, 50)
        loop_t = np.degrees(np.concatenate([[c.theta_1], path_b, [c.theta_1]]))
        loop_F = np.concatenate([[c.f_peak], wedge.force(path_b, c.mu_c), [c.f_peak]]) * half
        a.plot(loop_t, loop_F, "k-", lw=2.5, alpha=0.4, label="wedge A-B-C cycle")
    else:
        a.plot(wg["theta_min_deg"], wg["F_max_N"], "k*", ms=12, alpha=0.6, label="wedge steady state")
    for run, col, lab in ((r, "C0", rf"FEM $\phi_0$ = {r['phi0']}, tan δ = {r['wall_friction']:g}"),
                          (smooth, "C3", "FEM, smooth plate")):
        if run is None:
            continue
        rec = run["record"]
        x, F, theta = (np.asarray(rec[k]) for k in ("x_d", "F_N", "theta_deg"))
        w = x >= rec["window_d"] - 1e-9
        FD = analysis.drag_force(x[w], F[w])
        a.plot(theta[w], FD, "-", color=col, lw=0.6, alpha=0.7)
        points = a.scatter(theta[w], FD, c=x[w], cmap="viridis", s=9, zorder=3)
        a.plot([], [], "-", color=col, label=lab)
    a.set_xlabel(r"band angle $\theta$ [°]")
    a.set_ylabel(r"$F_D$ [N]")
    a.set_xlim(15, 55)
    a.set_ylim(0.85 * wg["F_min_N"], max(1.15 * max(r["F_D_max_N"], smooth["F_D_max_N"] if smooth else 0),
                                          1.2 * wg["F_max_N"]))
    a.set_title(f"{tag}: $\\phi_0$ = {r['phi0']}")
    a.legend(fontsize=7, loc="upper left")
    return points


# ------------------------------------------------------------------------------------- main
def plan(mode):
    """(φ0, speed, wall friction or None) of every run: the φ0 sweep, the speed sweep, the smooth control."""
    v_ref = mode["v_ref"]
    runs = [(p, v_ref, None) for p in mode["phi0"]]
    runs += [(mode["phi0_speed"], v, None) for v in mode["speeds"] if v != v_ref]
    if mode["smooth_control"]:
        runs.append((mode["phi0_speed"], v_ref, 0.0))
    return runs


def code_version():
    """Where the csplow that ran comes from: the repository's HEAD (and whether csplow/ differs from it),
    or the path of another copy (e.g. a snapshot put first on PYTHONPATH)."""
    import csplow

    pkg = Path(csplow.__file__).resolve().parent
    if pkg != ROOT / "csplow":
        return f"csplow imported from {pkg}"
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "csplow"], cwd=ROOT, capture_output=True,
                               text=True).stdout.strip()
        return "git " + head.stdout.strip() + (" (csplow/ modified)" if dirty else "")
    except OSError:
        return "git unknown"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="coarse mesh, 2 d of drag, 3 runs (CI): *_quick.*")
    ap.add_argument("--rheology", default=None,
                    help="fem.rheology for every run, where this csplow has that setting (else ignored)")
    ap.add_argument("--phi0", type=float, nargs="+", default=None, help="packing fractions of the sweep")
    ap.add_argument("--speeds", type=float, nargs="+", default=None, help="plate speeds (m/s) of the speed sweep")
    ap.add_argument("--replot", action="store_true", help="rewrite the table and figure from the stored json")
    ap.add_argument("--distance", type=float, default=None,
                    help="drag distance in d (default 8; the window stays x >= 2 d): longer drags, more events")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="scene value for every run, e.g. plate.depth=0.004096 (repeatable; use with --tag)")
    ap.add_argument("--tag", default="", help="suffix of the output names (for a variant made with --set)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, one thread each (default 1)")
    a = ap.parse_args(argv)
    if a.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {a.jobs}")
    import csplow

    mode = dict(QUICK if a.quick else FULL)
    try:
        overrides = parse_assignments(a.overrides)
    except InputError as exc:
        ap.error(str(exc))
    if overrides and not a.tag:
        ap.error("--set changes the scene: name the variant with --tag, so the default results are kept")
    mode["overrides"] = overrides
    try:
        mode["v_ref"] = base_scene(overrides).plate.speed
    except InputError as exc:
        ap.error(str(exc))
    if a.phi0:
        mode["phi0"] = a.phi0
    if a.distance is not None:
        if not a.distance > 2 * mode["window_d"]:
            ap.error(f"--distance must exceed twice the window start ({2 * mode['window_d']:g} d), got {a.distance:g}")
        mode["distance_d"] = a.distance
    mode["speeds"] = a.speeds or [round(f * mode["v_ref"], 6) for f in mode["speed_factors"]]
    change, suffix = rheology_change(a.rheology)
    # --quick never overwrites the full results, nor a variant the default ones
    stem = "fem_transition" + ("_quick" if a.quick else "") + suffix + (f"_{a.tag}" if a.tag else "")
    if a.replot:
        doc = json.loads((FIG / f"{stem}.json").read_text())
        for row in doc["rows"]:
            if "record" in row:
                row.update(front_measures(row["record"]))
        write(doc, stem, with_figure=not doc["meta"].get("partial"))
        return 0
    try:
        base = scene_for(mode["phi0"][0], mode["v_ref"], mode, change)
    except InputError as exc:  # e.g. a --rheology the installed FEM does not know: one line, exit code 2
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cmd = "python validation/fem_transition.py" + (" --quick" if a.quick else "") + \
        (f" --rheology {a.rheology}" if change else "") + "".join(f" --set {kv}" for kv in a.overrides) + \
        (f" --tag {a.tag}" if a.tag else "") + (f" --phi0 {' '.join(f'{p:g}' for p in a.phi0)}" if a.phi0 else "") + \
        (f" --speeds {' '.join(f'{v:g}' for v in a.speeds)}" if a.speeds else "") + \
        (f" --distance {a.distance:g}" if a.distance is not None else "")
    meta = {"mode": "quick" if a.quick else "full", "command": cmd,
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "version": csplow.__version__,
            "code": code_version(), "rheology": getattr(base.fem, "rheology", "local"),
            "phi_c": base.material.phi_c, "mesh_h": base.fem.mesh_h, "time_step_d": base.fem.time_step,
            "distance_d": mode["distance_d"], "window_d": mode["window_d"], "phi0_speed": mode["phi0_speed"],
            "stationary_tolerance_v": 0.05, "band_threshold_v": base.fem.band_threshold,
            "overrides": overrides, "v_ref": mode["v_ref"], "plate_depth_m": base.plate.depth}
    runs = plan(mode)
    rows = [None] * len(runs)
    t_all = time.perf_counter()
    for k, row in parallel.completed(one, [(phi0, v, mode, change, mu_w) for phi0, v, mu_w in runs], a.jobs):
        rows[k] = row
        brief = {k: row.get(k) for k in ("phi0", "speed_m_s", "wall_friction", "mean_force_N", "sigma_F_N",
                                         "delta_L_over_d", "stationary_fraction", "stationary_fraction_resolved",
                                         "renewals", "front_speed_median_v", "wall_s", "error")}
        print(json.dumps(brief), flush=True)
        done = [r for r in rows if r is not None]
        if len(done) < len(rows):
            write({"meta": {**meta, "partial": True, "runs_planned": len(rows)}, "rows": done}, stem,
                  with_figure=False)
    meta["total_wall_s"] = time.perf_counter() - t_all
    write({"meta": meta, "rows": rows}, stem)
    return 1 if any("error" in r for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
