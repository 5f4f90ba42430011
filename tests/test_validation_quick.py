"""The validation scripts of issue 5 run end to end in their --quick modes (CI runs every one of them).

Each script is run as a user would (a subprocess from the repository root) and its quick output is
checked for the numbers it exists to produce: finite, and written by this run. Scripts that take
--out write into a temporary folder; the others write their ``*_quick.*`` files under docs/figures/.
"""

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"


def run_script(*args, timeout=1200):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"exit code {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def fresh_json(path, start):
    assert path.exists(), path
    assert path.stat().st_mtime >= start - 1.0, f"{path} was not written by this run"
    return json.loads(path.read_text())


def quick_variants(script, names):
    """Run a variant study's --quick mode; its runs by variant name, after checking they are ``names``."""
    start = time.time()
    run_script(f"validation/{script}.py", "--quick")
    doc = fresh_json(FIG / f"{script}_quick.json", start)
    runs = {r["variant"]: r for r in doc["runs"]}
    assert sorted(runs) == sorted(names)
    return runs, doc


def test_fem_transition_quick_runs_and_writes_finite_sigma_F():
    start = time.time()
    run_script("validation/fem_transition.py", "--quick")
    doc = fresh_json(FIG / "fem_transition_quick.json", start)
    assert doc["rows"], "no runs in the quick json"
    for row in doc["rows"]:
        assert "error" not in row, row.get("error")
        assert row["sigma_F_N"] is not None and math.isfinite(row["sigma_F_N"]), row["phi0"]


def test_fem_mesh_convergence_quick_compares_the_local_and_nonlocal_bands():
    """Both laws on two levels: every run completes with a finite band width and mean force, and the
    nonlocal band is wider than the local one (its length spreads the flow over several elements)."""
    start = time.time()
    run_script("validation/fem_mesh_convergence.py", "--quick")
    doc = fresh_json(FIG / "fem_mesh_convergence_quick.json", start)
    runs = doc["runs"]
    assert {r["law"] for r in runs} == {"local", "nonlocal"}
    for r in runs:
        assert r["complete"], r.get("error")
        assert math.isfinite(r["band_width"]) and math.isfinite(r["F_mean"]), (r["law"], r["h"])
    w = {(r["law"], r["h"]): r["band_width"] for r in runs}
    for h in {r["h"] for r in runs}:
        assert w[("nonlocal", h)] > w[("local", h)], w


def test_stability_map_quick(tmp_path):
    start = time.time()
    run_script("validation/stability_map.py", "--quick", "--out", str(tmp_path))
    doc = fresh_json(tmp_path / "stability_map_quick.json", start)
    assert doc, "empty stability map"


def test_wellposedness_map_quick(tmp_path):
    run_script("validation/wellposedness_map.py", "--quick", "--out", str(tmp_path))
    rows = (tmp_path / "results" / "wellposedness.csv").read_text().splitlines()
    assert len(rows) > 10, rows[:3]


def test_fem_power_budget_quick_closes_the_balance():
    """Both laws on paper-bulk: the budget closes to the solver tolerance and its shares are physical."""
    start = time.time()
    run_script("validation/fem_power_budget.py", "--quick")
    doc = fresh_json(FIG / "fem_power_budget_quick.json", start)
    assert {r["rheology"] for r in doc["rows"]} == {"local", "nonlocal"}
    for r in doc["rows"]:
        assert r["error"] is None, r["error"]
        assert r["residual_max"] < 4e-3, r["residual_max"]
        assert 0.0 <= r["dense_share_min"] <= r["dense_share_max"] <= 1.0
        assert r["lift_share"] > 0 and r["shear_share"] > 0.5


def test_fem_time_step_quick_measures_the_implicit_dilatancy_factor():
    """Two time steps of the resolved band: both complete with finite force and band width, and the band's
    shear rate does not depend on Δt (so the implicit factor K φ0 γ̇ Δt doubles with Δt, within 10 %)."""
    start = time.time()
    run_script("validation/fem_time_step.py", "--quick")
    doc = fresh_json(FIG / "fem_time_step_quick.json", start)
    runs = {r["dt"]: r for r in doc["runs"]}
    assert sorted(runs) == [0.1, 0.2]
    for r in runs.values():
        assert r["complete"], r.get("error")
        assert math.isfinite(r["F_mean"]) and math.isfinite(r["band_width"]), r["dt"]
    ratio = runs[0.2]["implicit_factor_band"] / runs[0.1]["implicit_factor_band"]
    assert 1.8 < ratio < 2.2, ratio


def test_fem_rate_terms_quick_times_the_events_of_two_laws():
    """The scene's law and a = 0 on the coarse level: both complete with a finite force, the rate
    strengthening reported for each is the analytic (μ_2 − μ_s)/I_0 + K a (1.81 and 0.93 for paper-bulk,
    to 1e-12), and every drop listed is at least the threshold and lies within the record."""
    runs, doc = quick_variants("fem_rate_terms", ["a0", "scene"])
    m = {"mu_s": 0.545, "mu_2": 0.805, "I0": 0.279, "K": 4.38, "a": 0.2}  # csplow/scenes/paper-bulk.toml
    slope = (m["mu_2"] - m["mu_s"]) / m["I0"]
    assert runs["scene"]["rate_sensitivity"] == pytest.approx([slope + m["K"] * m["a"], m["a"]], abs=1e-12)
    assert runs["a0"]["rate_sensitivity"] == pytest.approx([slope, 0.0], abs=1e-12)
    for r in runs.values():
        assert r["complete"] and math.isfinite(r["F_mean"]), r["variant"]
        e = r["events"]
        assert all(s >= doc["meta"]["drop"] for s in e["drops_size"])
        assert all(0.0 <= x <= r["travel_d"] for x in e["drops_x"])
        assert e["quiet_d"] <= r["travel_d"] + 1e-9


def test_fem_xi_limit_quick_gives_the_local_band_back_with_the_discontinuous_fluidity():
    """The local law and the nonlocal law at A/100 with the vertex (P1) and the P1-DG fluidity on the
    coarse level (16 steps): all complete with a finite force; the DG band is within 50 % of the local
    one's width and under 0.6 of the vertex fluidity's (at ξ ≪ h the DG limit is the local law element
    by element, the vertex fluidity spreads the band over ~3 elements; measured on the initial state in
    tests/fem/test_localisation.py), and both nonlocal forces are within 5 % of the local law's."""
    runs, doc = quick_variants("fem_xi_limit", ["dg-A/100", "local", "p1-A/100"])
    for r in runs.values():
        assert r["complete"] and math.isfinite(r["F_mean"]), r["variant"]
        assert all(s >= doc["meta"]["drop"] for s in r["events"]["drops_size"])
        assert r["F_mean"] == pytest.approx(runs["local"]["F_mean"], rel=0.05), r["variant"]
    w = {k: r["band_width"] for k, r in runs.items()}
    assert w["dg-A/100"] < 1.5 * w["local"], w
    assert w["dg-A/100"] < 0.6 * w["p1-A/100"], w


def test_fem_inertia_quick_adds_a_small_positive_force():
    """The local law on the coarse level (16 steps) without and with the physical inertia (Fr² = 0.002): the
    plate must supply the momentum of the material it sets moving, so the mean force rises, and by less than
    the convective stress of a band no narrower than one element, Fr² d/h of the weight scale (1.4 % here)."""
    runs, _ = quick_variants("fem_inertia", ["local", "local-inertia1"])
    quasi_static, inertial = runs["local"], runs["local-inertia1"]
    assert quasi_static["complete"] and inertial["complete"]
    from csplow import load_scene

    sc = load_scene("paper-bulk").with_values({"plate.depth": 0.004096, "plate.speed": 0.009})  # the script's plate
    froude2, h = sc.plate.speed**2 / (sc.bed.gravity * sc.plate.depth), quasi_static["h"]
    rise = inertial["F_mean"] / quasi_static["F_mean"] - 1.0
    assert 0.0 < rise < froude2 / h, rise


def test_fem_heap_quick_loads_the_wedge_with_its_heap():
    """The local law with the fixed top and under a heap capped at d/4, 16 steps: both start from the same flat
    bed (their first forces agree to 1 %; only the domain's length differs), and the heap that builds on the
    moving top is a surcharge on the wedge, so the mean force rises, by less than a full d/4 surcharge on a
    Rankine wedge would give, (1 + d/4 / d)² − (1/4)² = 1.5 times."""
    runs, _ = quick_variants("fem_heap", ["cap-d/4", "fixed"])
    flat, heap = runs["fixed"], runs["cap-d/4"]
    assert flat["complete"] and heap["complete"]
    assert abs(heap["F"][0] / flat["F"][0] - 1.0) < 0.01, (heap["F"][0], flat["F"][0])
    rise = heap["F_mean"] / flat["F_mean"] - 1.0
    assert 0.0 < rise < 0.5, rise


def test_fem_mesh_convergence_refuses_two_tops():
    """--top and --set fem.top name the same setting: when they disagree the study stops before running
    anything (exit 2, the two values named) instead of letting one silently override the other."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "validation/fem_mesh_convergence.py", "--top", "fixed", "--set",
                           "fem.top=moving", "--tag", "refused"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert "--top fixed and --set fem.top=moving disagree" in proc.stderr
    assert not list(FIG.glob("fem_mesh_convergence_refused*"))
