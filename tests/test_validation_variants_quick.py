"""The variant studies of issue 5 (validation/fem_time_step, fem_rate_terms, fem_xi_limit, fem_inertia,
fem_heap, fem_overnonlocal, fem_overnonlocal_transition) run end to end in their --quick modes, each checked for the numbers it exists to produce; the
other scripts' quick runs are in test_validation_quick.py.
"""

import json
import math
import os
import subprocess
import sys
import time

import pytest

from validation_scripts import FIG, ROOT, fresh_json, quick_variants, run_script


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


def test_fem_overnonlocal_quick_gives_the_band_a_width_of_several_elements():
    """The local law and the over-nonlocal strength (ℓ = 0.1 d, m = 2, local dilatancy) on the coarse level,
    16 steps: the local band is about one element wide (w/h = 1.13 measured), while the strength's length
    spreads the softening over ~ ℓ √(m − 1) on each side, so the band spans at least two elements (2.45
    measured) and is at least 1.5 times the local one."""
    runs, _ = quick_variants("fem_overnonlocal", ["local", "m2-local"])
    local, onl = runs["local"], runs["m2-local"]
    assert local["complete"] and onl["complete"]
    assert local["band_width"] / local["h"] < 1.6, local["band_width"]
    assert onl["band_width"] / onl["h"] > 2.0, onl["band_width"]
    assert onl["band_width"] > 1.5 * local["band_width"]


def test_fem_overnonlocal_transition_quick_measures_both_sides_of_phi_c():
    """The over-nonlocal transition study's quick mode (φ0 = 0.58 and 0.63 on h = 0.14 d, 16 steps, run, not
    reused): every measure is written, and each side of φc is where it belongs. The wedge model's cycle exists only
    above φc (μ(φ0) > μ(φc)), with ΔL > 0 there; the dense bed's initial (peak) force is above the loose bed's by
    less than the smooth wedge's peak ratio, F_max(μ(0.63))/F_max(μ(0.58)) = 1.90, since the rough plate's wall
    friction adds to both (measured: 1.62), and by more than 1.3."""
    start = time.time()
    run_script("validation/fem_overnonlocal_transition.py", "--quick")
    doc = fresh_json(FIG / "fem_overnonlocal_transition_quick.json", start)
    assert (FIG / "fem_overnonlocal_transition_quick.png").stat().st_mtime >= start - 1.0
    rows = {r["phi0"]: r for r in doc["rows"]}
    assert sorted(rows) == [0.58, 0.63]
    loose, dense = rows[0.58], rows[0.63]
    assert loose["phi0_minus_phi_c"] < 0 < dense["phi0_minus_phi_c"]
    assert not loose["wedge"]["periodic"] and loose["wedge"]["sigma_F"] == pytest.approx(0.0, abs=1e-12)
    assert dense["wedge"]["periodic"] and dense["wedge"]["delta_L_d"] > 0 and dense["wedge"]["sigma_F"] > 0
    ratio = dense["record"]["F"][0] / loose["record"]["F"][0]
    wedge_ratio = dense["wedge"]["F_max"] / loose["wedge"]["F_max"]
    assert 1.3 < ratio < wedge_ratio, (ratio, wedge_ratio)
    for r in rows.values():
        assert math.isfinite(r["F_mean"]) and r["sigma_F"] >= 0
        assert 0.0 <= r["co_moving_share"] <= 1.0 and 0.0 <= r["stationary_fraction_resolved"] <= 1.0


def test_fem_overnonlocal_transition_refuses_a_time_step_without_runs():
    """--dt-per-h picks the stored runs made with Δt = C h; the upwind transport has none at h/8: exit 2 before
    anything is read or written, one error line naming the value and the allowed ones."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "validation/fem_overnonlocal_transition.py", "--dt-per-h", "0.125"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
    assert len(errors) == 1 and "--dt-per-h 0.125" in errors[0] and "allowed: --dt-per-h 0.25" in errors[0], proc.stderr
    assert not list(FIG.glob("fem_overnonlocal_transition_dt0*"))
    # one Δt on every level: --time-step, refused likewise where no study holds it, the allowed ones named
    proc = subprocess.run([sys.executable, "validation/fem_overnonlocal_transition.py", "--transport", "muscl",
                           "--time-step", "0.001"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert len(errors) == 1 and "--time-step 0.001" in errors[0] and "--time-step 0.0021875" in errors[0], proc.stderr
    assert not list(FIG.glob("fem_overnonlocal_transition_muscl_dtfix0.001*"))


def test_fem_overnonlocal_transition_checks_each_runs_time_step(tmp_path, monkeypatch):
    """A level's Δt = C h is checked run by run, so that it may come from a study made at one fixed Δt: such a
    run is taken where its Δt is C h to round-off, and a run at any other Δt is refused, naming the level, its Δt
    and the one needed."""
    monkeypatch.syspath_prepend(str(ROOT / "validation"))
    import fem_overnonlocal_transition as fot
    import variant_runs

    monkeypatch.setattr(fot, "FIG", tmp_path)
    want = fot._want("muscl")
    meta = {**want, "dt_d": 0.004375, "dt_per_h": None, "command": "python validation/fem_mesh_convergence.py …"}
    runs = [{"h": 0.07, "dt": 0.004375, "law": "filtered", "complete": True, "phi0": 0.63},
            {"h": 0.05, "dt": 0.004375, "law": "filtered", "complete": True, "phi0": 0.63}]
    (tmp_path / "fem_mesh_convergence_fixed.json").write_text(json.dumps({"meta": meta, "runs": runs}))
    taken = fot._study_rows("fixed", want, 0.0625, 0.07)  # 0.0625 × 0.07 = 0.004375 (to round-off)
    assert [r["h"] for r in taken] == [0.07]
    with pytest.raises(variant_runs.Refused, match=r"h = 0.05 d at Δt = 0.004375 d/v, this study needs 0.003125"):
        fot._study_rows("fixed", want, 0.0625, 0.05)
    assert fot._study_rows("fixed", want, fot.fixed(0.004375))[1]["h"] == 0.05


def test_fem_overnonlocal_transition_keeps_the_dilatancy_steps_apart(tmp_path, monkeypatch):
    """The exponential dilatancy step's scheme takes only runs made with fem.dilatancy_step = "exponential", and
    the implicit scheme only runs without it: a study of the other step is refused, naming what it was run with."""
    monkeypatch.syspath_prepend(str(ROOT / "validation"))
    import fem_overnonlocal_transition as fot
    import variant_runs

    monkeypatch.setattr(fot, "FIG", tmp_path)
    runs = [{"h": 0.05, "dt": 0.0125, "law": "filtered", "complete": True, "phi0": 0.63}]
    for scheme in ("muscl", "muscl-exponential"):
        meta = {**fot._want(scheme), "dt_d": None, "dt_per_h": 0.25, "command": "python validation/…"}
        (tmp_path / f"fem_mesh_convergence_{scheme}.json").write_text(json.dumps({"meta": meta, "runs": runs}))
    assert fot._want("muscl-exponential")["overrides"]["fem.dilatancy_step"] == "exponential"
    assert "fem.dilatancy_step" not in fot._want("muscl")["overrides"]
    for scheme, other in (("muscl", "muscl-exponential"), ("muscl-exponential", "muscl")):
        assert fot._study_rows(scheme, fot._want(scheme), 0.25)[0]["h"] == 0.05
        with pytest.raises(variant_runs.Refused, match="was run with .*this study needs"):
            fot._study_rows(other, fot._want(scheme), 0.25)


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


def test_fem_seeded_band_quick_lets_the_seeded_band_go():
    """The nonlocal law (ξ resolved) from the uniform bed and from a bed with a critical-state band seeded at
    30°, 16 steps on the coarse level: the weaker band lowers the collapse load of the initial state (every
    point of the seeded bed is at most as strong as the uniform one's), and the two records then close in on
    each other (the end gap under a quarter of the start gap): the plow forgets the band it was given. At the
    start the seeded band takes part of the shear work (the dense share below the uniform bed's), but the
    resolved flow front is carried with the plate for most of the record (co-moving share above 0.5) and
    never stays in the material (stationary fraction below 0.5, the paper's pinned band's mark)."""
    runs, _ = quick_variants("fem_seeded_band", ["nonlocal-seed30", "nonlocal-uniform"])
    uniform, seeded = runs["nonlocal-uniform"], runs["nonlocal-seed30"]
    assert uniform["complete"] and seeded["complete"]
    assert seeded["F"][0] < uniform["F"][0]
    assert abs(seeded["F"][-1] - uniform["F"][-1]) < 0.25 * (uniform["F"][0] - seeded["F"][0])
    assert seeded["dense_share_start"] < uniform["dense_share_start"]
    assert seeded["front_early"]["co_moving_share"] > 0.5
    assert seeded["front_all"]["stationary_fraction_resolved"] < 0.5


def test_replicate_spread_weighs_the_changes_between_identical_runs():
    """fem_overnonlocal_transition.replicate_spread: its docstring's example (three changes of two errors each:
    rms t = 2), and on the stored replicates (the loose bed run twice on each of three levels, differing only in
    round-off) the changes' t are those of the two runs' own numbers, Δq/√(SE₁² + SE₂²), to 1e-12, and their rms
    lies inside its own χ² interval."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-m", "doctest", "validation/fem_overnonlocal_transition.py",
                           "validation/fem_band_profile.py"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:]
    sys.path.insert(0, str(ROOT / "validation"))
    try:
        import fem_overnonlocal_transition as ot
    finally:
        sys.path.pop(0)
    pairs = ot.replicate_pairs("muscl", ot.fixed(0.0021875))
    assert [(a["h"], a["phi0"]) for a, _ in pairs] == [(0.07, 0.58), (0.05, 0.58), (0.035, 0.58)]
    spread = ot.replicate_spread(pairs)
    a, b = pairs[0]
    t0 = (b["F_mean"] - a["F_mean"]) / math.hypot(a["F_mean_se"], b["F_mean_se"])
    assert spread["t"][0] == pytest.approx(t0, abs=1e-12)
    lo, hi = spread["rms_t_95"]
    assert spread["n"] == 9 and lo < spread["rms_t"] < hi
