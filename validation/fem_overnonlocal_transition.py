"""The transition across φc with the over-nonlocal strength, on more than one mesh level.

The over-nonlocal strength (μ_eff of m φ̄ + (1 − m) φ, m = 2, ℓ = 0.05 d, tan ψ on the transported φ;
fem_overnonlocal.py) is the first continuum law here whose force events come with a band many elements wide.
Does its transition survive refinement? σ_F small and nearly constant below φc, growing with φ0 above; ΔL
growing with φ0; the band pinned in the material between renewals (η stationary for more than half of the drag);
the (θ, F) trajectory cycling between the wedge model's curves F(θ; μ(φ0)) and F(θ; μ(φc)) (the paper's Fig. 5e).
Each run is fem_mesh_convergence.py's plow (the paper's law on the 16-grain plate, fixed top, Δt = h/4, 6 d of
drag, converged solves: tolerance 5·10⁻⁴, Anderson m = 5), taken from the study json that holds it (``RUNS``:
tag per level, checked against this study's settings). Measured over the second half of the drag (x ≥ 3 d), as
fem_mesh_convergence.py measures: ⟨F⟩, σ_F (with the sampling error of csplow.analysis's batch means and each
half), ΔL and its spacings, the θ range; from the resolved front η̃ (the record's ``eta_resolved_d``), as
fem_transition.py measures: its stationary fraction, the renewals (forward jumps ≥ 0.2 d), the median lab-frame
speed of the front between them and the share of steps it is carried with the plate. Beside each run, the wedge
model's cycle for the same friction law (fem_transition.wedge_reference). Forces in ρgWd² (ρ = φ0 ρ_s), lengths
in d. See docs/localisation.md "The over-nonlocal transition on two levels" and "The φ transport's own diffusion".

    nice python validation/fem_overnonlocal_transition.py [--quick] [--replot] [--transport muscl | muscl-exponential]
        [--dt-per-h C | --time-step DT]

Writes docs/figures/fem_overnonlocal_transition.{json,md,png} (--quick: ..._quick.*, two φ0 on h = 0.14 d,
16 steps, run here rather than taken from the studies; --transport muscl: ..._muscl.*, the runs made with the
second-order φ transport, fem.transport = "muscl", on up to four levels, with the observed orders at the φ0 run
on three or more; --dt-per-h 0.125 or 0.0625: ..._dt0.125.* or ..._dt0.0625.*, the runs made with Δt = h/8 or h/16
instead of h/4; --transport muscl --time-step 0.0021875: ..._dtfix0.0021875.*, the runs made with one Δt = 0.0021875 d/v
on every level (the dilatancy's implicit factor K φ0 γ̇ Δt ≤ 0.08 in the band); --transport muscl-exponential: ..._muscl-exponential.*, the runs made with the exponential dilatancy
step, fem.dilatancy_step = "exponential", whose time-step figure draws the implicit step's runs on the same levels
dashed). At Δt = 0.0021875 d/v the table also weighs ``REPLICATES``, runs made twice with the same settings
(round-off apart): the rms of their changes in their own errors is the factor by which a window's batch-means
errors understate the march's run-to-run spread. Changes between levels are weighed by Welch's t on the runs' load–release cycles, and ΔL carries
the error of the mean spacing between events, because a 3 d window holds only two to seven events. At Δt = h/4 the
table also gives the time-step convergence at φ0 = 0.63 on each level run at more than one Δt (the ``CHECKS``), and
..._timestep.png draws σ_F, ΔL and ⟨F⟩ there against Δt, one line per level.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from csplow import analysis, load_scene
from csplow.errors import InputError

import fem_transition as ft
import variant_runs  # validation/variant_runs.py, beside this script
from fem_mesh_convergence import (COVERAGE_MIN, band_width_coverage, convergence, event_spacings, half_window_sigma,
                                  one, oscillates, welch)
from fem_time_step import implicit_factor

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
ELL, M = 0.05, 2.0  # the filter's length (d) and weight
DISTANCE, DT_PER_H = 6.0, 0.25
PLATE = {"plate.depth": 0.004096, "plate.speed": 0.009}  # 16 grains deep, the paper's Froude number
LAW = {"fem.tolerance": 5e-4, "fem.anderson": 5, "fem.max_iterations": 20000, "fem.filter_weight": M,
       "fem.filter_dilatancy": "local"}


def fixed(dt_d):
    """A time step held at ``dt_d`` d/v on every level: a key of ``RUNS`` and a time of ``CHECKS`` beside Δt/h.

    >>> fixed(0.0021875)
    ('dt_d', 0.0021875)
    """
    return ("dt_d", float(dt_d))


# the studies that hold the runs, per φ transport (fem.transport), time step (Δt/h) and mesh level h/d (each run:
# its φ0 in the study)
RUNS = {"upwind": {0.25: {0.1: ["onl-m2-local-l0.05"], 0.07: ["onl-m2-local-l0.05-h0.07"],
                          0.05: ["onl-m2-local-l0.05-phi0", "onl-m2-local-l0.05-levels"],
                          0.035: ["onl-m2-local-l0.05-phi0-h0.035b", "onl-m2-local-l0.05-phi0-h0.035",
                                  "onl-m2-local-l0.05-h0.035"]}},
        "muscl": {0.25: {0.1: ["onl-m2-local-l0.05-muscl-coarse"], 0.07: ["onl-m2-local-l0.05-muscl-coarse"],
                         0.05: ["onl-m2-local-l0.05-muscl-phi0", "onl-m2-local-l0.05-muscl-h0.05"],
                         0.035: ["onl-m2-local-l0.05-muscl-phi0-h0.035", "onl-m2-local-l0.05-muscl-phi0-h0.035b",
                                 "onl-m2-local-l0.05-muscl-h0.035"]},
                  0.125: {0.1: ["onl-m2-local-l0.05-muscl-dt0.125-coarse"],
                          0.07: ["onl-m2-local-l0.05-muscl-dt0.125-coarse"],
                          0.05: ["onl-m2-local-l0.05-muscl-dt0.125"],
                          0.035: ["onl-m2-local-l0.05-muscl-dt0.125-h0.035"]},
                  # h = 0.07 d's Δt = h/16 is the fixed-Δt run at 0.004375 d/v
                  0.0625: {0.1: ["onl-m2-local-l0.05-muscl-dt0.0625-h0.1"],
                           0.07: ["onl-m2-local-l0.05-muscl-dtfix0.004375-h0.07"],
                           0.05: ["onl-m2-local-l0.05-muscl-dt0.0625"],
                           0.035: ["onl-m2-local-l0.05-muscl-dt0.0625-h0.035"]},
                  # one small Δt on every level (K φ0 γ̇ Δt ≤ 0.08 in the band): the transition without the time
                  # step's error
                  # (φ0 = 0.58: the runs again with the probe line to 2.9 d, -h0.07-phi0d, -h0.05-phi0e and
                  # -h0.035-phi0e, where the first ones measured the loose band on a fifth of the steps)
                  fixed(0.0021875): {0.07: [("onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.07-phi0", (0.61, 0.62)),
                                            "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.07-phi0d",
                                            "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.07-phi0b",
                                            "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.07-phi0c",
                                            "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.07"],
                                     0.05: ["onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.05-phi0",
                                            "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.05-phi0e",
                                            "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.05-phi0c",
                                            "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.05-phi0d",
                                            "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.05"],
                                     # h = 0.035 d's Δt = h/16 is this Δt
                                     0.035: ["onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.035-phi0",
                                             "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.035-phi0e",
                                             "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.035-phi0c",
                                             "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.035-phi0d",
                                             "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.035-phi0f",
                                             "onl-m2-local-l0.05-muscl-dt0.0625-h0.035"],
                                     # the loose bed (φ0 = 0.58) on a fourth level
                                     0.025: ["onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.025-phi0"]},
                  # φ0 = 0.63 on four levels at the Δt where h = 0.035 d's force and band are those of half of it
                  fixed(0.004375): {0.07: ["onl-m2-local-l0.05-muscl-dtfix0.004375-h0.07"],
                                    0.05: ["onl-m2-local-l0.05-muscl-dtfix0.004375-h0.05"],
                                    0.035: ["onl-m2-local-l0.05-muscl-dt0.125-h0.035"],
                                    0.025: ["onl-m2-local-l0.05-muscl-dtfix0.004375-h0.025"]}},
        # the exponential dilatancy step (fem.dilatancy_step): the time step's share that is the implicit rule's
        "muscl-exponential": {0.25: {0.05: ["onl-m2-local-l0.05-muscl-exp-h0.05"]}}}
# Replicates: pairs of studies with the same settings whose runs at (h, φ0) differ only in round-off (the second
# run of each pair was made after ALG2's operators changed at the 1e-7 level, with a longer probe line, which is read
# after each step and never fed back): the march's own path sensitivity against the batch-means errors
REPLICATES = {"muscl": {fixed(0.0021875): [
    (0.07, 0.58, "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.07-phi0", "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.07-phi0d"),
    (0.05, 0.58, "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.05-phi0b", "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.05-phi0e"),
    (0.035, 0.58, "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.035-phi0b",
     "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.035-phi0e")]}}
REPLICATED = ("F_mean", "sigma_F", "delta_L_d")
# at φ0 = 0.63: the plate speed (2 and 8 cm/s on the paper's 8 cm plate at its Froude number) and the time step
# (Δt/h, or fixed(Δt in d/v) for one Δt on every level)
CHECKS = {"upwind": [("v = 4.5 mm/s", "onl-m2-local-l0.05-v0.0045", {"plate.speed": 0.0045}, DT_PER_H),
                     ("v = 18 mm/s", "onl-m2-local-l0.05-v0.018", {"plate.speed": 0.018}, DT_PER_H),
                     ("Δt = h/8", "onl-m2-local-l0.05-dt0.125", {}, 0.125),
                     ("Δt = h/8", "onl-m2-local-l0.05-dt0.125-h0.035", {}, 0.125)],
          "muscl": [("v = 4.5 mm/s", "onl-m2-local-l0.05-muscl-v0.0045", {"plate.speed": 0.0045}, DT_PER_H),
                    ("v = 18 mm/s", "onl-m2-local-l0.05-muscl-v0.018", {"plate.speed": 0.018}, DT_PER_H),
                    ("Δt = h/8", "onl-m2-local-l0.05-muscl-dt0.125", {}, 0.125),
                    ("Δt = h/16", "onl-m2-local-l0.05-muscl-dt0.0625", {}, 0.0625),
                    ("Δt = h/8", "onl-m2-local-l0.05-muscl-dt0.125-coarse", {}, 0.125),
                    ("Δt = h/8", "onl-m2-local-l0.05-muscl-dt0.125-h0.035", {}, 0.125),
                    # h = 0.035 d's Δt = h/8 on the coarser levels: the mesh's error at one Δt
                    ("Δt = 0.004375 d/v", "onl-m2-local-l0.05-muscl-dtfix0.004375-h0.07", {}, fixed(0.004375)),
                    ("Δt = 0.004375 d/v", "onl-m2-local-l0.05-muscl-dtfix0.004375-h0.05", {}, fixed(0.004375)),
                    ("Δt = h/16", "onl-m2-local-l0.05-muscl-dt0.0625-h0.1", {}, 0.0625),
                    ("Δt = h/16", "onl-m2-local-l0.05-muscl-dt0.0625-h0.035", {}, 0.0625),
                    # h = 0.035 d's Δt = h/16 on the coarser levels
                    ("Δt = 0.0021875 d/v", "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.07", {}, fixed(0.0021875)),
                    ("Δt = 0.0021875 d/v", "onl-m2-local-l0.05-muscl-dtfix0.0021875-h0.05", {}, fixed(0.0021875)),
                    # the plate speed at that Δt
                    ("v = 4.5 mm/s", "onl-m2-local-l0.05-muscl-dtfix0.0021875-v0.0045-h0.07", {"plate.speed": 0.0045},
                     fixed(0.0021875)),
                    ("v = 18 mm/s", "onl-m2-local-l0.05-muscl-dtfix0.0021875-v0.018-h0.07", {"plate.speed": 0.018},
                     fixed(0.0021875))],
          "muscl-exponential": [("Δt = h/8", "onl-m2-local-l0.05-muscl-exp-dt0.125-h0.05", {}, 0.125)]}
# the schemes' settings beyond LAW; a scheme named base-variant is drawn against its base's runs (REFERENCE)
SCHEMES = {"upwind": {}, "muscl": {"fem.transport": "muscl"},
           "muscl-exponential": {"fem.transport": "muscl", "fem.dilatancy_step": "exponential"}}
REFERENCE = {"muscl-exponential": "muscl"}
QUICK = {"phi0": [0.58, 0.63], "h": 0.14, "steps": 16}
WINDOW = 0.5  # the analysis window starts at this share of the drag (fem_mesh_convergence's second half)


def scene(phi0):
    return load_scene("paper-bulk").with_values({**PLATE, "material.phi0": phi0})


def _law(transport):
    """The law's settings for a scheme of ``SCHEMES`` (the upwind runs predate fem.transport and hold its default
    by leaving it out; the implicit dilatancy step likewise)."""
    return {**LAW, **SCHEMES[transport]}


def scheme_label(transport):
    """The scheme in words, for titles.

    >>> scheme_label("muscl"), scheme_label("muscl-exponential")
    ('muscl φ transport', 'muscl φ transport, exponential dilatancy step')
    """
    base, _, step = transport.partition("-")
    return f"{base} φ transport" + (f", {step} dilatancy step" if step else "")


def _want(transport="upwind", **changes):
    """The study settings a run must have been made with, its time step apart (``_time_step_of``)."""
    return {"scene": "paper-bulk", "top": "fixed", "distance_d": DISTANCE,
            "filter_length": ELL, "overrides": variant_runs.as_floats({**PLATE, **_law(transport), **changes})}


def _time_step_of(time, h):
    """The time step Δt/(d/v) on level ``h`` of ``time``: Δt/h, or fixed(Δt) for one Δt on every level.

    >>> _time_step_of(0.0625, 0.07), _time_step_of(fixed(0.004375), 0.05)
    (0.004375, 0.004375)
    """
    return time[1] if isinstance(time, tuple) else time * h


def time_label(time):
    """The time step of ``time`` in words, for titles.

    >>> time_label(0.25), time_label(fixed(0.0021875))
    ('Δt = 0.25 h', 'Δt = 0.0021875 d/v')
    """
    return f"Δt = {time[1]:g} d/v" if isinstance(time, tuple) else f"Δt = {time:g} h"


def _meta_time(meta):
    """The time step a study's meta was run with (``time_label``'s argument)."""
    return fixed(meta["time_step_d"]) if meta.get("time_step_d") else meta.get("dt_per_h", DT_PER_H)


def _study_rows(tag, want, time, h=None):
    """The complete runs of study ``tag`` (on level ``h`` if given), after checking that it ran as ``want`` with
    the time step ``time`` (checked run by run, so that a level's Δt = C h may come from a study run at one fixed
    Δt)."""
    path = FIG / f"fem_mesh_convergence_{tag}.json"
    if not path.exists():
        raise variant_runs.Refused(f"{path.name} is missing: run its study (the command in docs/localisation.md)")
    doc = json.loads(path.read_text())
    got = {k: doc["meta"].get(k) for k in want}
    if got != want:
        raise variant_runs.Refused(f"{path.name} was run with {got}, this study needs {want}")
    rows = [r for r in doc["runs"] if r.get("complete") and r["law"] == "filtered" and (h is None or r["h"] == h)]
    wrong = [r for r in rows if not math.isclose(r["dt"], _time_step_of(time, r["h"]), rel_tol=1e-9)]
    if wrong:
        raise variant_runs.Refused(f"{path.name} ran h = {wrong[0]['h']:g} d at Δt = {wrong[0]['dt']:g} d/v, this "
                                   f"study needs {_time_step_of(time, wrong[0]['h']):g}")
    return [{**r, "reused_from": f"{path.name} ({doc['meta']['command']})"} for r in rows]


def stored_runs(transport="upwind", time=DT_PER_H):
    """Every complete run of ``RUNS[transport][time]`` (Δt/h or fixed(Δt)), checked against this study's law,
    plate, drag and time step. An entry (tag, φ0s) takes that study's runs at those φ0 alone (a φ0 that a later
    study ran again, with its band measured further out)."""
    rows = [r for h, tags in RUNS[transport][time].items() for entry in tags
            for r in _study_rows(entry if isinstance(entry, str) else entry[0], _want(transport), time, h)
            if isinstance(entry, str) or r["phi0"] in entry[1]]
    return sorted(rows, key=lambda r: (-r["h"], r["phi0"]))


def check_runs(transport="upwind", time=DT_PER_H):
    """The runs of ``CHECKS[transport]`` at φ0 = 0.63, each labelled: those that vary the plate speed at the
    study's time step ``time`` and, for the study at Δt = h/4, the time-step series (at another time step they
    are the study's own rows)."""
    return [{**r, "check": label} for label, tag, changes, c in CHECKS[transport]
            if (c == time and changes) or (time == DT_PER_H and not changes)
            for r in _study_rows(tag, _want(transport, **changes), c)]


def replicate_pairs(transport="upwind", time=DT_PER_H):
    """The measures of each pair of ``REPLICATES[transport][time]``: [(first, second), ...]."""
    out = []
    for h, phi0, *tags in REPLICATES.get(transport, {}).get(time, []):
        pair = [[r for r in _study_rows(t, _want(transport), time, h) if r["phi0"] == phi0] for t in tags]
        if not all(pair):
            raise variant_runs.Refused(f"replicate at h = {h:g} d, φ0 = {phi0:g}: {tags} do not both hold that run")
        out.append(tuple(measures(rs[0]) for rs in pair))
    return out


def _replicate_t(a, b, key):
    """(b − a) of ``key`` in the two runs' combined standard errors; None where either is undefined or both are 0."""
    se = [a.get(f"{key}_se"), b.get(f"{key}_se")]
    if a.get(key) is None or b.get(key) is None or None in se or se[0] ** 2 + se[1] ** 2 == 0:
        return None
    return (b[key] - a[key]) / math.sqrt(se[0] ** 2 + se[1] ** 2)


def replicate_spread(pairs):
    """The replicates' changes in their combined batch-means errors, t = Δq / √(SE₁² + SE₂²), for ``REPLICATED``:
    if the errors held the run-to-run spread, t would scatter as a unit normal, so the rms of the t over n pairs
    and quantities is the factor by which the errors understate it, with a 95 % interval from χ²_n; and the
    two-sided p-value of χ²_n = Σ t² against 1.

    >>> a = {"F_mean": 1.0, "F_mean_se": 0.1, "sigma_F": 0.1, "sigma_F_se": 0.01, "delta_L_d": 0.2, "delta_L_d_se": 0.1}
    >>> b = {"F_mean": 1.2, "F_mean_se": 0.0, "sigma_F": 0.12, "sigma_F_se": 0.0, "delta_L_d": 0.4, "delta_L_d_se": 0.0}
    >>> r = replicate_spread([(a, b)])
    >>> [round(t, 6) for t in r["t"]], round(r["rms_t"], 6), r["n"]
    ([2.0, 2.0, 2.0], 2.0, 3)
    """
    from scipy.stats import chi2

    ts = [t for a, b in pairs for k in REPLICATED if (t := _replicate_t(a, b, k)) is not None]
    n = len(ts)
    if n == 0:
        return {"t": [], "n": 0, "rms_t": None, "rms_t_95": None, "p": None}
    q = float(np.sum(np.square(ts)))
    return {"t": ts, "n": n, "rms_t": math.sqrt(q / n),
            "rms_t_95": [math.sqrt(q / chi2.ppf(0.975, n)), math.sqrt(q / chi2.ppf(0.025, n))],
            "p": float(2 * min(chi2.sf(q, n), chi2.cdf(q, n)))}


def replicates_markdown(pairs):
    if not pairs:
        return []
    L = ["", "Replicates: the same run twice, differing only in round-off (ALG2's operators at 1e-7, a probe line read "
         "after each step); t = the change in the two runs' combined batch-means errors:", "",
         "| h/d | φ0 | runs | ⟨F⟩ | t | σ_F | t | ΔL/d | t |", "|---|---|---|---|---|---|---|---|---|"]
    spread = replicate_spread(pairs)
    for a, b in pairs:
        cells = [f"{_f(a.get(k), spec)} → {_f(b.get(k), spec)} | {_f(_replicate_t(a, b, k), '+.1f')}"
                 for k, spec in zip(REPLICATED, (".3f", ".4f", ".2f"))]
        tags = [r["reused_from"].split(" (")[0].replace("fem_mesh_convergence_", "").replace(".json", "") for r in (a, b)]
        L.append(f"| {a['h']:g} | {a['phi0']:g} | {tags[0]} → {tags[1]} | " + " | ".join(cells) + " |")
    if spread["n"]:
        lo, hi = spread["rms_t_95"]
        L += ["", f"Over the {spread['n']} changes the rms of t is {spread['rms_t']:.2f} (95 % interval {lo:.2f}–{hi:.2f}; "
              f"χ² against unit errors p = {spread['p']:.3f}): the batch-means errors of one window understate the "
              f"spread between runs by that factor, and a change between levels is beyond the march's path "
              f"sensitivity only where its t exceeds about 2 × {spread['rms_t']:.2f} = {2 * spread['rms_t']:.1f}."]
    return L


def quick_runs(transport="upwind", time=DT_PER_H):
    return [one("paper-bulk", p, QUICK["h"], "filtered", ELL, DISTANCE, _time_step_of(time, QUICK["h"]), QUICK["steps"], 4,
                "fixed", {**PLATE, **_law(transport)}) for p in QUICK["phi0"]]


def measures(r):
    """The transition's measures of one stored run (see the module docstring), beside the wedge's cycle."""
    sc = scene(r["phi0"])
    x, F, theta = (np.asarray(r[k], dtype=float) for k in ("x_d", "F", "theta_deg"))
    w = x >= WINDOW * x[-1] - 1e-9
    out = {"phi0": r["phi0"], "h": r["h"], "phi0_minus_phi_c": r["phi0"] - sc.material.phi_c,
           "F_mean": r["F_mean"], "F_initial": float(F[0]), "F_max": float(F[w].max()), "F_min": float(F[w].min()),
           "sigma_F": r["sigma_F"],
           "sigma_F_halves": list(half_window_sigma(r)),
           "delta_L_d": r["delta_L_d"] if oscillates(r) else None,
           "spacings_d": event_spacings(r).tolist() if oscillates(r) else [],
           "theta_range_deg": [float(theta[w].min()), float(theta[w].max())],
           "band_width": r["band_width"], "band_width_coverage": band_width_coverage(r),
           "cpu_s": r["cpu_s"], "elements": r["elements"],
           "reused_from": r.get("reused_from"), "travel_d": float(x[-1]), "dt": r["dt"], "check": r.get("check"),
           "implicit_factor_band": implicit_factor(sc.material.dilatancy_K, r["phi0"], r.get("gd_band"), r["dt"]),
           # the band's median I and rate strengthening I (dμ/dI + K a), from runs that record them
           "I_band": r.get("I_band"), "rate_strengthening_band": r.get("rate_strengthening_band"),
           "complete": True}
    try:
        FD = analysis.drag_force(x[w], F[w])
        out["sigma_F_se"] = analysis.sigma_F_standard_error(x[w], FD)
        out["F_mean_se"] = analysis.mean_force_standard_error(x[w], F[w])
        out["cycles"] = analysis.event_crossings(x[w], FD).size - 1  # the batches of the errors
        # the band width's error by the same batch means over the cycles as ⟨F⟩'s (steps where it was measured)
        wb = np.asarray(r["w_steps"], dtype=float)[w]
        ok = np.isfinite(wb)
        out["band_width_se"] = (analysis.mean_force_standard_error(x[w][ok], wb[ok], F_D=FD[ok])
                                if ok.sum() >= analysis.MIN_SAMPLES else None)
        out["delta_L_d_se"] = analysis.delta_L_standard_error(x[w], FD) if oscillates(r) else None
    except analysis.AnalysisError:
        out["sigma_F_se"] = out["F_mean_se"] = out["cycles"] = out["band_width_se"] = out["delta_L_d_se"] = None
    fm = ft.front_measures({"x_d": r["x_d"], "eta_resolved_d": r["eta_resolved_d"], "window_d": WINDOW * x[-1]})
    out.update({k: fm[k] for k in ("stationary_fraction_resolved", "renewals", "renewal_spacing_d",
                                   "front_speed_median_v", "co_moving_share", "eta_resolved_valid_fraction")})
    out["wedge"] = wedge_cycle(r["phi0"])
    out["record"] = {"x_d": r["x_d"], "F": r["F"], "theta_deg": r["theta_deg"]}
    return out


def _no_record(r):
    """A run's measures without its force record (kept once, in ``rows``)."""
    return {k: v for k, v in r.items() if k != "record"}


def _f(v, fmt):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def _sigma_cell(r):
    halves = ", ".join(f"{s:.4f}" for s in r["sigma_F_halves"]) or "—"
    return f"{r['sigma_F']:.4f} ± {_f(r['sigma_F_se'], '.4f')} ({halves})"


def _mean_cell(r):
    return f"{r['F_mean']:.3f}" + (f" ± {r['F_mean_se']:.3f}" if r.get("F_mean_se") is not None else "")


def _delta_L_cell(r):
    if not r["delta_L_d"]:
        return "steady"
    se = f" ± {r['delta_L_d_se']:.2f}" if r.get("delta_L_d_se") is not None else ""
    return f"{r['delta_L_d']:.2f}{se} ({', '.join(f'{g:.2f}' for g in r['spacings_d'])})"


def _width_cell(r):
    cov = r.get("band_width_coverage")
    if r["band_width"] is None:
        return "— (on no step)"
    return (f"{r['band_width']:.3f}" + (f" ± {r['band_width_se']:.3f}" if r.get("band_width_se") is not None else "")
            + (f" (on {100 * cov:.0f} % of the steps)" if cov is not None and cov < COVERAGE_MIN else ""))


def _coverage(r):
    """The share of the steps with a band width (1 for a run that does not record it)."""
    cov = band_width_coverage(r)
    return 1.0 if cov is None else cov


def _stationary_cell(r):
    """η̃'s stationary share, with the share of the window on which the front was found where it is short of
    COVERAGE_MIN (beyond the probe line's end the front is not found, and the share is that of the rest)."""
    found = r.get("eta_resolved_valid_fraction")
    return _f(r["stationary_fraction_resolved"], ".3f") + (
        f" (front found on {100 * found:.0f} %)" if found is not None and found < COVERAGE_MIN else "")


def _z(a, b, key):
    """|change| of ``key`` between runs a and b in their combined standard errors (``key``_se), with Welch's
    two-sided p-value on the runs' cycles (fem_mesh_convergence.welch); "—" without errors."""
    t, pv = (None, None) if a.get(key) is None or b.get(key) is None else welch(
        b[key] - a[key], (a.get(f"{key}_se"), a.get("cycles")), (b.get(f"{key}_se"), b.get("cycles")))
    return "—" if t is None else f"{abs(t):.1f} ({pv:.2f})"


def markdown(rows, meta, checks=(), replicates=()):
    L = [f"The over-nonlocal transition ({meta['mode']} mode, `{meta['command']}`): the paper's law on the 16-grain "
         f"plate, μ_eff of {M:g} φ̄ − {M - 1:g} φ with ℓ = {ELL:g} d, tan ψ on φ, "
         f"{scheme_label(meta.get('transport', 'upwind'))}, fixed top, {time_label(_meta_time(meta))}, "
         f"{DISTANCE:g} d; measured over x ≥ {WINDOW:g} of the drag. σ_F ± its batch-means error (each half of the "
         "window); ΔL ± its error (the spacings' s/√m, csplow.analysis) with the spacings of the crossings; the band "
         "width w ± its batch-means error; η̃: the resolved front at half depth (stationary share, "
         "renewals n (spacing), median lab-frame speed u_η/v between them, share carried with the plate). Wedge: the "
         "wedge model's cycle for the same friction law (smooth plate). Forces in ρgWd², lengths in d.", "",
         "| h/d | φ0 | φ0 − φc | ⟨F⟩ ± SE | σ_F ± SE (halves) | ΔL ± SE (spacings) | w ± SE | "
         "θ range (°) | "
         "η̃ stationary | renewals | u_η/v; carried | wedge σ_F | wedge ΔL | wedge F range | CPU s |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        wg = r["wedge"]
        ren = f"{r['renewals']}" + (f" ({r['renewal_spacing_d']:.2f})" if r["renewal_spacing_d"] else "")
        L.append(f"| {r['h']:g} | {r['phi0']:g} | {r['phi0_minus_phi_c']:+.3f} | {_mean_cell(r)} | "
                 f"{_sigma_cell(r)} | {_delta_L_cell(r)} | {_width_cell(r)} | "
                 f"{r['theta_range_deg'][0]:.1f}–{r['theta_range_deg'][1]:.1f} | "
                 f"{_stationary_cell(r)} | {ren} | "
                 f"{_f(r['front_speed_median_v'], '.2f')}; {_f(r['co_moving_share'], '.2f')} | "
                 f"{wg['sigma_F']:.3f} | {_f(wg['delta_L_d'], '.2f')} | {wg['F_min']:.2f}–{wg['F_max']:.2f} | "
                 f"{r['cpu_s']:.0f} |")
    L += ["", "Between levels, at the φ0 both have (finer over coarser; t: the change in combined standard errors, p: "
          "Welch's two-sided p-value with each run's cycles less one as its degrees of freedom):", "",
          "| φ0 | levels h/d | ⟨F⟩ change | t (p) | σ_F ratio | t (p) | ΔL ratio | t (p) | w ratio | t (p) |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for a, b in level_pairs(rows):
        dl = _f(b["delta_L_d"] / a["delta_L_d"], ".2f") if a["delta_L_d"] and b["delta_L_d"] else "—"
        L.append(f"| {a['phi0']:g} | {a['h']:g} → {b['h']:g} | {100 * (b['F_mean'] / a['F_mean'] - 1):+.1f} % | "
                 f"{_z(a, b, 'F_mean')} | {b['sigma_F'] / max(a['sigma_F'], 1e-12):.2f} | {_z(a, b, 'sigma_F')} | "
                 f"{dl} | {_z(a, b, 'delta_L_d')} | " + (
                     f"{b['band_width'] / a['band_width']:.2f} | {_z(a, b, 'band_width')} |"
                     if min(_coverage(a), _coverage(b)) >= COVERAGE_MIN and a["band_width"] and b["band_width"] else
                     f"— (measured on {100 * _coverage(a):.0f} %, {100 * _coverage(b):.0f} % of the steps) | — |"))
    L += replicates_markdown(replicates)
    L += orders_markdown(rows)
    L += timestep_markdown(rows, checks)
    L += fixed_step_markdown(rows, checks)
    if checks:
        at = time_label(_meta_time(meta))
        L += ["", "At φ0 = 0.63, the plate speed (4.5 and 18 mm/s: 2 and 8 cm/s on the paper's plate at its Froude "
              "number; the runs above: 9 mm/s)" + (f" and the time step (the runs above: {at})"
                                                   if _meta_time(meta) == DT_PER_H else f", at {at}")
              + ", beside the run they vary:",
              "", "| run | h/d | Δt/(d/v) | K φ0 γ̇ Δt | ⟨F⟩ ± SE | σ_F ± SE (halves) | ΔL ± SE (spacings) | "
              "η̃ stationary | renewals | band I | I (dμ/dI + K a) |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
        listed = []
        for c in checks:
            base = [r for r in rows if r["phi0"] == c["phi0"] and r["h"] == c["h"] and r not in listed]
            listed += base
            for r, label in [(b, f"reference (9 mm/s, {at})") for b in base] + [(c, c["check"])]:
                L.append(f"| {label} | {r['h']:g} | {r['dt']:g} | {_f(r.get('implicit_factor_band'), '.3f')} | "
                         f"{_mean_cell(r)} | {_sigma_cell(r)} | "
                         f"{_delta_L_cell(r)} | {_f(r['stationary_fraction_resolved'], '.3f')} | {r['renewals']} | "
                         f"{_f(r.get('I_band'), '.4f')} | {_f(r.get('rate_strengthening_band'), '.3f')} |")
    L += ["", "Runs taken from the fem_mesh_convergence studies:", ""]
    L += sorted({f"- {r['reused_from']}" for r in list(rows) + list(checks) if r.get("reused_from")})
    return "\n".join(L) + "\n"


def orders_markdown(rows):
    """Observed orders and extrapolated limits at each φ0 run on three levels or more."""
    multi = sorted({r["phi0"] for r in rows if sum(q["phi0"] == r["phi0"] for q in rows) >= 3})
    if not multi:
        return []
    L = ["", "Observed orders (Richardson, fem_mesh_convergence.observed_order, on successive triples of levels; — "
         "where the changes alternate in sign) and the limit extrapolated from the finest triple:", "",
         "| φ0 | quantity | h/d | values | changes | orders | extrapolated |", "|---|---|---|---|---|---|---|"]
    for p in multi:
        rs = [r for r in rows if r["phi0"] == p]
        for key, name in (("F_initial", "F at x = 0 (solved before any transport)"), ("F_mean", "⟨F⟩"),
                          ("F_max", "F max (the loaded band)"), ("F_min", "F min (after a renewal)"),
                          ("sigma_F", "σ_F"), ("delta_L_d", "ΔL/d"), ("band_width", "w/d")):
            c = convergence(rs, key)
            if len(c["q"]) < 2:
                continue
            L.append(f"| {p:g} | {name} | {', '.join(f'{h:g}' for h in c['h'])} | "
                     f"{', '.join(f'{q:.3f}' for q in c['q'])} | {', '.join(f'{d:+.3f}' for d in c['changes'])} | "
                     f"{', '.join(_f(o, '.2f') for o in c['orders']) or '—'} | {_f(c.get('extrapolated'), '.3f')} |")
    return L


def _phi0_063_runs(rows, checks):
    """The runs at φ0 = 0.63 and the plate's own speed (9 mm/s), rows and time-step checks alike."""
    return [{**r, "complete": True} for r in list(rows) + list(checks)
            if r["phi0"] == 0.63 and not (r.get("check") or "").startswith("v")]


def _sequence_lines(label, rs, size):
    """Table lines for ⟨F⟩, σ_F, ΔL and w over the runs ``rs`` ordered by ``size`` ("h" or "dt"): the values
    ± their errors, the changes, the observed orders and the Richardson limit (fem_mesh_convergence.convergence)."""
    L = []
    for key, name in (("F_mean", "⟨F⟩"), ("sigma_F", "σ_F"), ("delta_L_d", "ΔL/d"), ("band_width", "w/d")):
        c = convergence(rs, key, size=size)
        if len(c["q"]) < 2:
            continue
        by = {r[size]: r for r in rs}
        vals = ", ".join(f"{q:.3f}" + (f" ± {by[v][key + '_se']:.3f}" if by[v].get(key + "_se") is not None else "")
                         for v, q in zip(c["h"], c["q"]))
        L.append(f"| {label} | {name} | {', '.join(f'{v:g}' for v in c['h'])} | {vals} | "
                 f"{', '.join(f'{d:+.3f}' for d in c['changes'])} | "
                 f"{', '.join(_f(o, '.2f') for o in c['orders']) or '—'} | {_f(c.get('extrapolated'), '.3f')} |")
    return L


def timestep_markdown(rows, checks):
    """Time-step convergence at φ0 = 0.63 and the plate's own speed, on each level run at more than one Δt:
    the values at each Δt and, from three, the observed order in Δt (Richardson, as for h)."""
    runs = _phi0_063_runs(rows, checks)
    levels = sorted({r["h"] for r in runs if sum(q["h"] == r["h"] for q in runs) >= 2}, reverse=True)
    if not levels:
        return []
    L = ["", "Time-step convergence at φ0 = 0.63 (9 mm/s), on each level run at more than one Δt (orders in Δt as "
         "for h; — for fewer than three steps or changes that alternate in sign):", "",
         "| h/d | quantity | Δt/(d/v) | values | changes | order | extrapolated to Δt → 0 |",
         "|---|---|---|---|---|---|---|"]
    for h in levels:
        L += _sequence_lines(f"{h:g}", [r for r in runs if r["h"] == h], "dt")
    return L


def fixed_step_markdown(rows, checks):
    """The mesh's own convergence at φ0 = 0.63 (9 mm/s): the levels run at one and the same Δt, with the orders."""
    runs = _phi0_063_runs(rows, checks)
    steps = sorted({round(r["dt"], 9) for r in runs}, reverse=True)
    groups = [(dt, [r for r in runs if round(r["dt"], 9) == dt]) for dt in steps]
    groups = [(dt, rs) for dt, rs in groups if len({r["h"] for r in rs}) >= 2]
    if not groups:
        return []
    L = ["", "The mesh at one Δt, φ0 = 0.63 (9 mm/s): the levels run at the same time step, with the observed orders "
         "in h (— where the changes alternate in sign or for two levels):", "",
         "| Δt/(d/v) | quantity | h/d | values | changes | order | extrapolated to h → 0 |",
         "|---|---|---|---|---|---|---|"]
    for dt, rs in groups:
        L += _sequence_lines(f"{dt:g}", rs, "h")
    return L


def level_pairs(rows):
    """(coarser, finer) pairs of successive levels at each φ0 run on more than one."""
    by = {}
    for r in rows:
        by.setdefault(r["phi0"], []).append(r)
    pairs = []
    for p in sorted(by):
        rs = sorted(by[p], key=lambda r: -r["h"])
        pairs += list(zip(rs[:-1], rs[1:]))
    return pairs


def figure(rows, path, transport="upwind", time=DT_PER_H):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(12, 9))
    levels = sorted({r["h"] for r in rows}, reverse=True)
    sc = scene(0.63)
    grid = np.linspace(0.575, 0.635, 61)
    wedge_grid = [wedge_cycle(p) for p in grid]
    dphi = grid - sc.material.phi_c
    a = ax[0, 0]
    a.plot(dphi, [w["sigma_F"] for w in wedge_grid], "k-", lw=1, label="wedge cycle, same law")
    for k, h in enumerate(levels):
        rs = [r for r in rows if r["h"] == h]
        a.errorbar([r["phi0_minus_phi_c"] for r in rs], [r["sigma_F"] for r in rs],
                   yerr=[r["sigma_F_se"] or 0.0 for r in rs], fmt="o-", color=f"C{k}", capsize=3,
                   label=f"FEM, over-nonlocal, h = {h:g} d")
    a.axvline(0.0, color="grey", lw=0.8, ls=":")
    a.set_xlabel(r"$\phi_0 - \phi_c$")
    a.set_ylabel(r"$\sigma_F$ / ρgWd² (second half)")
    a.set_title(r"(a) force fluctuations across $\phi_c$")
    a.legend(fontsize=8)
    a = ax[0, 1]
    a.plot(dphi, [w["delta_L_d"] if w["periodic"] else np.nan for w in wedge_grid], "k-", lw=1, label="wedge cycle")
    for k, h in enumerate(levels):
        rs = [r for r in rows if r["h"] == h and r["delta_L_d"]]
        a.plot([r["phi0_minus_phi_c"] for r in rs], [r["delta_L_d"] for r in rs], "o-", color=f"C{k}",
               label=f"FEM, h = {h:g} d (mean spacing of the crossings)")
        for r in rs:
            a.plot([r["phi0_minus_phi_c"]] * len(r["spacings_d"]), r["spacings_d"], ".", color=f"C{k}", alpha=0.5)
    a.axvline(0.0, color="grey", lw=0.8, ls=":")
    a.set_xlabel(r"$\phi_0 - \phi_c$")
    a.set_ylabel(r"$\Delta L$ / d")
    a.set_ylim(bottom=0.0)
    a.set_title(r"(b) the period $\Delta L$ (dots: each spacing)")
    a.legend(fontsize=8)
    a = ax[1, 0]
    for k, h in enumerate(levels):
        rs = [r for r in rows if r["h"] == h]
        xs = [r["phi0_minus_phi_c"] for r in rs]
        a.plot(xs, [r["stationary_fraction_resolved"] for r in rs], "o-", color=f"C{k}",
               label=f"η̃ stationary, h = {h:g} d")
        a.plot(xs, [r["co_moving_share"] for r in rs], "s--", color=f"C{k}", mfc="white",
               label=f"η̃ carried with the plate, h = {h:g} d")
    a.axhline(0.5, color="k", lw=0.8, ls=":")
    a.axvline(0.0, color="grey", lw=0.8, ls=":")
    a.annotate("the paper: stationary share rises through 50 % at φc", (0.0, 0.52), fontsize=8)
    a.set_xlabel(r"$\phi_0 - \phi_c$")
    a.set_ylabel("share of the window's steps")
    a.set_ylim(-0.02, 1.02)
    a.set_title("(c) the front: pinned (stationary) or carried")
    a.legend(fontsize=7)
    dense = max(rows, key=lambda r: (r["phi0"], -r["h"]))
    trajectory(ax[1, 1], dense)
    fig.suptitle(f"FEM plow, paper's law on the 16-grain plate, over-nonlocal strength (ℓ = {ELL:g} d, m = {M:g}, "
                 f"local dilatancy, {scheme_label(transport)}, {time_label(time)}):\nthe transition on {len(levels)} "
                 "levels")
    fig.tight_layout()
    fig.savefig(path, dpi=150, format="png")
    plt.close(fig)


def timestep_figure(rows, checks, path, transport="upwind", reference=None):
    """σ_F, ΔL, ⟨F⟩ and the loaded band's peak force at φ0 = 0.63 (9 mm/s) against Δt, one line per level: where
    the time step's error ends and the mesh's begins. ``reference``: (scheme, its rows and checks), drawn dashed on
    the same levels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    runs = _phi0_063_runs(rows, checks)
    levels = sorted({r["h"] for r in runs}, reverse=True)
    # with a reference the lines differ by their dilatancy step alone (a scheme without one is the implicit)
    step = f", {transport.partition('-')[2] or 'implicit'} step" if reference else ""
    lines = [(k, h, [r for r in runs if r["h"] == h], "o-", f"h = {h:g} d{step}") for k, h in enumerate(levels)]
    if reference:
        name, ref_rows, ref_checks = reference
        ref = _phi0_063_runs(ref_rows, ref_checks)
        lines += [(k, h, [r for r in ref if r["h"] == h], "s--",
                   f"h = {h:g} d, {name.partition('-')[2] or 'implicit'} step") for k, h in enumerate(levels)]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6))
    for k, h, rs, fmt, label in lines:
        rs = sorted(rs, key=lambda r: r["dt"])
        dt = [r["dt"] for r in rs]
        style = {"color": f"C{k}", "capsize": 3, "fmt": fmt, "label": label, "mfc": "white" if fmt[0] == "s" else None}
        ax[0].errorbar(dt, [r["sigma_F"] for r in rs], yerr=[r.get("sigma_F_se") or 0.0 for r in rs], **style)
        dl = [(r["dt"], r["delta_L_d"], r.get("delta_L_d_se") or 0.0) for r in rs if r["delta_L_d"]]
        if dl:
            x, y, err = zip(*dl)
            ax[1].errorbar(x, y, yerr=err, **style)
        ax[2].errorbar(dt, [r["F_mean"] for r in rs], yerr=[r.get("F_mean_se") or 0.0 for r in rs], **style)
        ax[2].plot(dt, [r["F_max"] for r in rs], "^:", color=f"C{k}", mfc="white")
    for a, name in zip(ax, (r"$\sigma_F$ / ρgWd²", r"$\Delta L$ / d", r"⟨F⟩ (●) and F max (△) / ρgWd²")):
        a.set_xscale("log")
        a.set_xticks([0.002, 0.004, 0.008, 0.016])
        a.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # the minor labels collide
        a.set_xlabel(r"time step $\Delta t$ / (d/v)")
        a.set_ylabel(name)
        a.legend(fontsize=8)
    ax[0].set_title(r"(a) the renewals' size")
    ax[1].set_title(r"(b) their spacing (± its error)")
    ax[2].set_title("(c) the mean force and the loaded band's peak")
    ax[1].set_ylim(bottom=0.0)
    fig.suptitle(f"FEM plow, over-nonlocal strength (ℓ = {ELL:g} d, m = {M:g}), {scheme_label(transport)}, φ0 = 0.63: "
                 "the time step and the mesh (second half of 6 d)")
    fig.tight_layout()
    fig.savefig(path, dpi=150, format="png")
    plt.close(fig)


def wedge_cycle(phi0):
    """The wedge model's cycle for the law at ``phi0`` (fem_transition.wedge_reference), forces in ρgWd²; ``raw``:
    fem_transition's own dict, in N."""
    sc = scene(phi0)
    wg = ft.wedge_reference(sc)
    s = sc.force_scale
    return {"periodic": wg["periodic"], "delta_L_d": wg["delta_L_over_d"], "sigma_F": wg["sigma_F_N"] / s,
            "F_min": wg["F_min_N"] / s, "F_max": wg["F_max_N"] / s, "F_mean": wg["F_mean_N"] / s,
            "theta_deg": [wg["theta_min_deg"], wg["theta_max_deg"]], "raw": wg}


def trajectory(a, r):
    """(d): fem_transition's (θ, F_D) panel for one run (its record in N, the wedge's curves for its φ0)."""
    sc = scene(r["phi0"])
    x = np.asarray(r["record"]["x_d"])
    F = np.asarray(r["record"]["F"]) * sc.force_scale
    w = x >= WINDOW * x[-1] - 1e-9
    run = {"phi0": r["phi0"], "wedge": r["wedge"]["raw"], "wall_friction": sc.plate.wall_friction,
           "F_D_max_N": float(analysis.drag_force(x[w], F[w]).max()),
           "record": {"x_d": x.tolist(), "F_N": F.tolist(), "theta_deg": r["record"]["theta_deg"],
                      "window_d": WINDOW * x[-1]}}
    points = ft.trajectory(a, run, f"(d) h = {r['h']:g} d", overrides=PLATE)
    a.figure.colorbar(points, ax=a, label="plate travel x / d")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help=f"φ0 = {QUICK['phi0']} on h = {QUICK['h']} d, "
                   f"{QUICK['steps']} steps, run here")
    p.add_argument("--replot", action="store_true", help="table and figure again from the stored json")
    p.add_argument("--transport", choices=sorted(RUNS), default="upwind",
                   help="the scheme of the runs: the φ transport (fem.transport; default upwind), with "
                        "'-exponential' the exponential dilatancy step (fem.dilatancy_step)")
    p.add_argument("--dt-per-h", type=float, default=DT_PER_H, metavar="C",
                   help=f"the runs made with Δt = C h (default {DT_PER_H:g}; per transport: "
                   + "; ".join(f"{t}: {', '.join(f'{c:g}' for c in RUNS[t] if not isinstance(c, tuple))}"
                               for t in sorted(RUNS)) + ")")
    p.add_argument("--time-step", type=float, default=None, metavar="DT",
                   help="the runs made with one Δt = DT d/v on every level, instead of Δt = C h (per transport: "
                   + "; ".join(f"{t}: {', '.join(f'{c[1]:g}' for c in RUNS[t] if isinstance(c, tuple))}"
                               for t in sorted(RUNS) if any(isinstance(c, tuple) for c in RUNS[t])) + ")")
    a = p.parse_args(argv)
    time_ = a.dt_per_h if a.time_step is None else fixed(a.time_step)
    if time_ not in RUNS[a.transport]:
        option = f"--dt-per-h {a.dt_per_h:g}" if a.time_step is None else f"--time-step {a.time_step:g}"
        allowed = ", ".join(f"--time-step {c[1]:g}" if isinstance(c, tuple) else f"--dt-per-h {c:g}"
                            for c in RUNS[a.transport])
        print(f"error: {option}: no runs of the {a.transport} transport at {time_label(time_)}; allowed: {allowed}",
              file=sys.stderr)
        return 2
    dt_tag = ("" if a.dt_per_h == DT_PER_H else f" --dt-per-h {a.dt_per_h:g}") if a.time_step is None \
        else f" --time-step {a.time_step:g}"
    stem = FIG / ("fem_overnonlocal_transition" + ("" if a.transport == "upwind" else f"_{a.transport}")
                  + dt_tag.replace(" --dt-per-h ", "_dt").replace(" --time-step ", "_dtfix")
                  + ("_quick" if a.quick else ""))

    def out(ext):  # the stem's name holds Δt's decimal point, which Path.with_suffix would take for a suffix
        return stem.with_name(stem.name + ext)

    t0, started = time.perf_counter(), time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())
    try:
        if a.replot:
            if not out(".json").exists():
                raise variant_runs.Refused(f"--replot: {stem.name}.json is missing; run the study first")
            doc = json.loads(out(".json").read_text())
        else:
            runs = quick_runs(a.transport, time_) if a.quick else stored_runs(a.transport, time_)
            failed = [r for r in runs if r.get("error")]
            if failed:
                raise InputError(f"run at φ0 = {failed[0]['phi0']} failed: {failed[0]['error']}")
            rows = [measures(r) for r in runs]
            checks = [] if a.quick else [measures(r) for r in check_runs(a.transport, time_)]
            replicates = [] if a.quick else replicate_pairs(a.transport, time_)
            base = REFERENCE.get(a.transport)
            reference = None if a.quick or base is None or not checks else {
                "transport": base, "rows": [measures(r) for r in stored_runs(base) if r["h"] in {c["h"] for c in checks}],
                "checks": [measures(r) for r in check_runs(base) if r["h"] in {c["h"] for c in checks}]}
            doc = {"meta": {"mode": "quick" if a.quick else "full", "transport": a.transport,
                            "command": "python validation/fem_overnonlocal_transition.py" + (" --quick" if a.quick else "")
                            + ("" if a.transport == "upwind" else f" --transport {a.transport}") + dt_tag,
                            "filter_length": ELL, "filter_weight": M, "distance_d": DISTANCE, "dt_per_h": None if a.time_step is not None else a.dt_per_h,
                            "time_step_d": a.time_step,
                            "wall_s": time.perf_counter() - t0, "started_utc": started},
                   "rows": rows, "checks": checks, "replicates": [[_no_record(r) for r in p] for p in replicates],
                   **({"reference": reference} if reference else {})}
    except (variant_runs.Refused, InputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = doc["rows"]
    md = markdown(rows, doc["meta"], doc.get("checks", []), doc.get("replicates", []))
    ref = doc.get("reference")
    if ref:
        md += "\n".join(["", "", f"The same levels with the {scheme_label(ref['transport'])} (implicit dilatancy step), "
                          "for comparison:"] + timestep_markdown(ref["rows"], ref["checks"])) + "\n"
    FIG.mkdir(parents=True, exist_ok=True)
    figure(rows, out(".png.tmp"), doc["meta"].get("transport", "upwind"), _meta_time(doc["meta"]))
    out(".png.tmp").replace(out(".png"))
    if doc.get("checks") and _meta_time(doc["meta"]) == DT_PER_H:
        timestep_figure(rows, doc["checks"], out("_timestep.png.tmp"), doc["meta"].get("transport", "upwind"),
                        (ref["transport"], ref["rows"], ref["checks"]) if ref else None)
        out("_timestep.png.tmp").replace(out("_timestep.png"))
    if not a.replot:
        out(".json.tmp").write_text(json.dumps(doc, indent=1))
        out(".json.tmp").replace(out(".json"))
    out(".md.tmp").write_text(md)
    out(".md.tmp").replace(out(".md"))
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
