"""The validation scripts of issue 5 run end to end in their --quick modes (CI runs every one of them).

Each script is run as a user would (tests/validation_scripts.py) and its quick output is checked for the
numbers it exists to produce: finite, and written by this run. The variant studies' quick runs are in
test_validation_variants_quick.py, a file of their own so that the two halves run on two workers.
"""

import json
import math
import os
import subprocess
import sys
import time

import pytest

from csplow import load_scene
from csplow.rheology import dmu_dI, mu_I
from validation_scripts import FIG, ROOT, fresh_json, run_script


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
    nonlocal band is wider than the local one (its length spreads the flow over several elements). The
    band's inertial number is quasi-static-to-dense (0 < I < I_0), and its rate strengthening is the law's
    I (dμ/dI + K a) at that I (monotone in I below I_0, so the median of one is the other at the median,
    to the second half's averaging of a nearly linear function: 3 %)."""
    start = time.time()
    run_script("validation/fem_mesh_convergence.py", "--quick")
    doc = fresh_json(FIG / "fem_mesh_convergence_quick.json", start)
    runs = doc["runs"]
    assert {r["law"] for r in runs} == {"local", "nonlocal"}
    for r in runs:
        assert r["complete"], r.get("error")
        assert math.isfinite(r["band_width"]) and math.isfinite(r["F_mean"]), (r["law"], r["h"])
    m = load_scene("paper-bulk").material
    for r in runs:
        I = r["I_band"]
        assert 0 < I < m.I0, (r["law"], r["h"], I)
        expected = I * (dmu_dI(I, m.mu_s, m.mu_2, m.I0) + m.dilatancy_K * m.phi_eq_slope)
        assert math.isclose(r["rate_strengthening_band"], expected, rel_tol=0.03), (r["law"], r["h"], expected)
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


def test_fem_mesh_convergence_add_refuses_a_study_run_with_other_values():
    """--add keeps a stored study's runs beside the new ones only where they were run alike: a study made with
    --set fem.tolerance=5e-4 (events-dt-tol5e-4-aa5-0.62) is not extended by runs at the default tolerance.
    Exit 2 before any run, the differing settings named, the stored study untouched."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    stored = FIG / "fem_mesh_convergence_events-dt-tol5e-4-aa5-0.62.json"
    mtime = stored.stat().st_mtime
    proc = subprocess.run([sys.executable, "validation/fem_mesh_convergence.py", "--laws", "local", "--levels", "0.07",
                           "--distance", "8", "--dt-per-h", "0.25", "--phi0", "0.6", "--tag",
                           "events-dt-tol5e-4-aa5-0.62", "--add"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
    assert len(errors) == 1 and "other settings" in errors[0] and "fem.tolerance" in errors[0], proc.stderr
    assert stored.stat().st_mtime == mtime


def test_variant_study_reuse_refusal_is_bad_input():
    """A --reuse that cannot be taken (fem_seeded_band's runs are its own: no fem_mesh_convergence json holds
    them) is bad input: exit 2, one error line naming the run and what to do instead, nothing written."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    before = FIG / "fem_seeded_band.json"
    mtime = before.stat().st_mtime if before.exists() else None
    proc = subprocess.run([sys.executable, "validation/fem_seeded_band.py", "--reuse", "--variants", "local-seed30"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
    assert len(errors) == 1 and "local-seed30 is this study's own run" in errors[0], proc.stderr
    assert "without --reuse" in errors[0]
    assert (before.stat().st_mtime if before.exists() else None) == mtime


def test_fem_mesh_convergence_merges_only_studies_run_alike():
    """--replot --merge TAG puts a later study's finer level into a study's table, orders and figure; the
    merge itself (its docstring's examples: levels and φ0 joined, a second merge of the tag replacing its
    runs, other settings refused) and, from the command line, a merge of a study run with another law
    (events-dt-a0: no over-dilation) or without --replot, and a --travel cut without --compare or of no
    length: exit 2, the difference named, nothing written."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-m", "doctest", "-v", "validation/fem_mesh_convergence.py"], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "merged_study" in proc.stdout, proc.stdout[-3000:]
    stored = FIG / "fem_mesh_convergence_events-dt.json"
    mtime = stored.stat().st_mtime
    for args, says in ((["--replot", "--tag", "events-dt", "--merge", "events-dt-a0"],
                        "material.phi_eq_slope"),
                       (["--tag", "events-dt", "--merge", "events-dt-h0.035"], "give them with --replot"),
                       (["--tag", "events-dt", "--compare", "events-dt-h0.035"], "give them with --replot"),
                       (["--replot", "--tag", "events-dt-h0.035", "--compare", "events-dt-a0-h0.05"], "share no run"),
                       (["--replot", "--tag", "events-dt", "--travel", "2"], "give it with --replot --compare"),
                       (["--replot", "--tag", "events-dt", "--compare", "events-dt-h0.035", "--travel", "-1"],
                        "a plate travel in d > 0")):
        proc = subprocess.run([sys.executable, "validation/fem_mesh_convergence.py", *args], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
        assert len(errors) == 1 and says in errors[0] and "Traceback" not in proc.stderr, proc.stderr
    assert stored.stat().st_mtime == mtime


def test_fem_mesh_convergence_checkpoints_continue_a_study(tmp_path):
    """--checkpoints DIR: the same command again takes each finished run from its last checkpoint, the study's
    own per-step record (band width, dense share, front) included, and gives the same rows."""
    args = ("validation/fem_mesh_convergence.py", "--quick", "--laws", "local", "--levels", "0.14", "--tag",
            "checkpointed", "--checkpoints", str(tmp_path))
    out = FIG / "fem_mesh_convergence_checkpointed_quick.json"
    try:
        start = time.time()
        run_script(*args)
        first = fresh_json(out, start)
        assert (tmp_path / "local-phi0-0.62-h-0.14" / "fem_checkpoint.npz").is_file()
        start = time.time()
        run_script(*args)
        again = fresh_json(out, start)
    finally:
        for p in FIG.glob("fem_mesh_convergence_checkpointed_quick.*"):
            p.unlink()
    (a,), (b,) = first["runs"], again["runs"]
    assert a["complete"] and len(a["F"]) == 7
    costs = ("wall_s", "cpu_s")  # the second run's cost adds the reading of the checkpoint
    assert {k: v for k, v in a.items() if k not in costs} == {k: v for k, v in b.items() if k not in costs}


def refused_with(*args, words):
    """Run a validation script that must refuse its input: exit 2, no traceback, one error line naming
    ``words``."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error:" in ln]
    assert len(errors) == 1 and words in errors[0], proc.stderr


@pytest.mark.parametrize("args, words", [
    (["--material", "no/such/material.toml"], "not a readable TOML file"),
    (["--set", "dem.rolling_friction=3"], "dem.rolling_friction"),
])
def test_dem_band_cycle_bad_variant_is_refused_before_anything_runs(tmp_path, args, words):
    """Another contact law for the band-cycle study (--set, --material) is checked before any bed is
    settled: a bad one is exit 2 with one error line naming it, and no run folder is made."""
    out = tmp_path / "runs"
    refused_with("validation/dem_band_cycle.py", "--quick", "--out", str(out), *args, words=words)
    assert not out.exists()


def test_dem_band_cycle_quick_dense_bed_dilates_and_loose_bed_compacts(tmp_path):
    """Both beds of the DEM band-cycle study on an 8-grain plate, with the wedge and the FEM beside them:
    each run finishes its 1.5 d of drag; the bed settled without friction is the denser and dilates where
    the plate passed (ΔA/A_P > 0, the paper's sign above φc) while the one settled with friction 1
    compacts; and the running mean over 0.1 d takes out much of the grain-scale rattling (σ_F smoothed
    < 0.7 σ_F raw over 0.5–1.5 d; 0.56 and 0.38 when written)."""
    start = time.time()
    run_script("validation/dem_band_cycle.py", "--quick", "--continuum", "--out", str(tmp_path), timeout=900)
    doc = fresh_json(FIG / "dem_band_cycle_quick.json", start)
    rows = {r["prep_friction"]: r for r in doc["rows"]}
    assert sorted(rows) == [0.0, 1.0]
    for r in rows.values():
        assert r["finished"] and abs(r["travel_over_d"] - 1.5) < 0.01
        assert r["mean_F_over_rho_g_W_d2"] > 0.5
        assert r["sigma_F_smoothed_over_rho_g_W_d2"] < 0.7 * r["sigma_F_over_rho_g_W_d2"]
    dense, loose = rows[0.0], rows[1.0]
    assert dense["phi0"] > loose["phi0"] + 0.02
    assert dense["delta_A_over_AP"] > 0 > loose["delta_A_over_AP"]
    assert len(list((tmp_path / "mu0" / "dem_snapshots").glob("*.npz"))) >= 8
    # the wedge and the FEM at the beds' φ0: the wedge's cycle grows with φ0 − φc (σ_F ∝ K(φ0 − φc) in
    # the friction contrast), and the FEM dilates the denser bed more, as the DEM does
    cont = {(m["model"], m["prep_friction"]): m for m in doc["continuum"]}
    assert cont[("wedge", 0.0)]["sigma_F_over_rho_g_W_d2"] > 5 * cont[("wedge", 1.0)]["sigma_F_over_rho_g_W_d2"]
    assert cont[("fem", 0.0)]["delta_A_over_AP"] > cont[("fem", 1.0)]["delta_A_over_AP"]
    assert all(m["mean_F_over_rho_g_W_d2"] > 0.5 for m in cont.values())


def test_band_width_dem_fem_quick_nonlocal_band_has_its_own_width(tmp_path):
    """The nonlocal FEM on the DEM band-cycle scene (8-grain plate) at both DEM beds' φ0: on the two
    levels h = 0.14 and 0.1 d the band's width is the law's, not the mesh's (w_x within 5 % between the
    levels, and several elements wide), and the mean force within 2 %; with half the nonlocal amplitude
    (--scan) the band is narrower; the DEM's numbers are carried through unchanged."""
    # a copy of the DEM's quick study: the DEM's own quick test may rewrite it meanwhile
    dem_json = tmp_path / "dem_band_cycle_quick.json"
    dem_json.write_text((FIG / "dem_band_cycle_quick.json").read_text())
    start = time.time()
    run_script("validation/band_width_dem_fem.py", "--quick", "--dem", str(dem_json),
               "--scan", "material.nonlocal_A=0.24", "--scan-level", "0.1", timeout=600)
    doc = fresh_json(FIG / "band_width_dem_fem_quick.json", start)
    dem = {r["phi0"]: r for r in json.loads(dem_json.read_text())["rows"]}
    assert len(doc["rows"]) == len(dem) == 2
    for row in doc["rows"]:
        assert row["dem"]["band_width_x"] == dem[row["phi0"]]["band_width_over_d_mean"]
        coarse, fine = row["fem"]
        assert (coarse["h"], fine["h"]) == (0.14, 0.1) and coarse["complete"] and fine["complete"]
        assert abs(fine["band_width_x"] / coarse["band_width_x"] - 1) < 0.05, (coarse, fine)
        assert fine["band_width_normal"] > 3 * fine["h"], fine
        assert abs(fine["F_mean"] / coarse["F_mean"] - 1) < 0.02, (coarse, fine)
        # half the nonlocal amplitude, a shorter cooperative length: a narrower band at the same bed
        half_A = [m for m in doc["scans"] if m["phi0_minus_phi_c"] == row["phi0_minus_phi_c"]]
        assert len(half_A) == 1 and half_A[0]["value"] == 0.24
        assert half_A[0]["band_width_normal"] < fine["band_width_normal"], (half_A, fine)


@pytest.mark.parametrize("content, words", [
    ("{not json", "not a readable json file"),
    ('{"rows": [{"phi0": 0.8}]}', "not a dem_band_cycle.py study"),
])
def test_band_width_dem_fem_refuses_a_file_that_is_not_a_dem_study(tmp_path, content, words):
    bad = tmp_path / "dem_band_cycle.json"
    bad.write_text(content)
    refused_with("validation/band_width_dem_fem.py", "--dem", str(bad), "--reuse", words=words)


@pytest.mark.parametrize("args, words", [
    (["--set", "material.dilatancy_K=2.5"], "--set needs --tag"),
    (["--set", "plate.depth=0.01", "--tag", "deep"], "only material.* keys"),
    (["--set", "material.dilatancy_K=-1", "--tag", "neg"], "material.dilatancy_K"),
])
def test_band_width_dem_fem_refuses_a_bad_material_variant(args, words):
    """Another material for the continuum (--set) is checked before anything runs: it needs a tag, may
    change the material only (the DEM's scene is what it is), and must be a valid value."""
    refused_with("validation/band_width_dem_fem.py", "--reuse", *args, words=words)


def test_band_width_dem_fem_refuses_the_same_bed_twice(tmp_path):
    """Studies are combined bed by bed: the same study given twice is one clear error, nothing written."""
    study = str(FIG / "dem_band_cycle.json")
    stamps = [p.stat().st_mtime for p in sorted(FIG.glob("band_width_dem_fem.*"))]
    refused_with("validation/band_width_dem_fem.py", "--reuse", "--dem", study, study, words="two beds at the same φ0")
    assert [p.stat().st_mtime for p in sorted(FIG.glob("band_width_dem_fem.*"))] == stamps


def test_dem_dilatancy_quick_dense_bed_is_stronger_and_dilates_at_the_plows_inertial_number():
    """Start-up transients of the densest bed in a 20 × 12 shear cell: at I = 0.002 (the plow's band) the
    bed starts above φ_eq(I) and peaks above the steady μ(I) (0.387 against 0.243 when written), and both
    slopes are resolved (K_ψ, K_μ > 2 standard errors of the fit); --refit of the stored samples gives the
    same slopes; the [material] block it writes is a valid scene material carrying the pooled K_μ."""
    import tomllib

    from csplow.scene import load_scene

    start = time.time()
    run_script("validation/dem_dilatancy.py", "--quick", timeout=300)
    doc = fresh_json(FIG / "dem_dilatancy_quick.json", start)
    run = next(r for r in doc["runs"] if r["I"] == 0.002)
    f = doc["fits"]
    mu_steady = float(mu_I(0.002, f["mu_s"], f["mu_2"], f["I0"]))
    assert run["dphi_peak"] > 0.02 and run["mu_peak"] > mu_steady + 0.05, run
    for key in ("K_psi", "K_mu"):
        assert run[key] > 2 * run[key + "_err"], (key, run[key], run[key + "_err"])
    block = tomllib.loads((FIG / "dem_dilatancy_quick.toml").read_text())["material"]
    scene = load_scene("dem-plow").with_values({f"material.{k}": v for k, v in block.items()})
    assert scene.material.dilatancy_K == round(doc["plow"]["K_mu"], 2)
    run_script("validation/dem_dilatancy.py", "--quick", "--refit")
    again = json.loads((FIG / "dem_dilatancy_quick.json").read_text())
    assert again["by_I"] == doc["by_I"]


def test_dem_dilatancy_refuses_a_file_that_is_not_a_calibration():
    """Refused before anything runs, and the full study's files (which no other test writes) are untouched."""
    stamps = [p.stat().st_mtime for p in sorted(FIG.glob("dem_dilatancy.*"))]
    refused_with("validation/dem_dilatancy.py", "--calibration", str(FIG / "dem_band_cycle.json"),
                 words="not a shear-cell calibration")
    assert [p.stat().st_mtime for p in sorted(FIG.glob("dem_dilatancy.*"))] == stamps


def test_fem_filter_resolution_quick_measures_a_second_order_length_error():
    """The discrete filter's applied length is longer than ℓ (its P0 → P1 → P0 transfers smooth) and its
    amplitude error falls at order 2 between the quick mode's two levels (measured 2.02 and 2.06)."""
    start = time.time()
    run_script("validation/fem_filter_resolution.py", "--quick")
    doc = fresh_json(FIG / "fem_filter_resolution_quick.json", start)
    for name, mode in doc["modes"].items():
        assert all(r["applied_over_ell"] > 1.0 for r in mode["rows"]), name
        assert all(abs(o - 2.0) < 0.2 for o in mode["orders"]), (name, mode["orders"])


def test_fem_band_profile_quick_reads_the_frames_as_the_study_probes_them():
    """fem_band_profile.py --quick: one short run on h = 0.14 d. Its last field frame, read at the vertices and
    interpolated linearly, matches the study's own P2 probe of the same step within 0.05 v (the P1 interpolant of a
    P2 field whose speed falls by ~0.8 v over ~4 elements: h²|s''|/8 ≈ 0.03 v), and the mean profile's crossings
    lie outwards in the order of their levels (90, 50, 10, 1 % of U_in: the speed falls monotonically across the
    band). The loose bed (φ0 = 0.58) compacts where it is sheared and never past φc = 0.603 (the implicit dilatancy
    stops at φ_eq(I) ≤ φc, the MUSCL transport is bounded): the packing's mean over the wedge and over the band's zone
    lies in [φ0, φc], the wedge's above φ0."""
    start = time.time()
    run_script("validation/fem_band_profile.py", "--quick")
    doc = fresh_json(FIG / "fem_band_profile_quick.json", start)
    (row,) = doc["runs"]
    assert row["last_frame_travel_d"] == pytest.approx(0.25, abs=1e-9)
    assert row["last_frame_vs_p2_max"] < 0.05
    assert 0.5 < row["U_in"] < 1.2
    assert row["x_90"] < row["x_50"] < row["x_10"] < row["x_01"]
    assert all(0.58 - 1e-9 <= row[k] <= 0.603 + 1e-9 for k in ("phi_wedge", "phi_band_zone"))
    assert row["phi_wedge"] > 0.58 + 1e-4
    assert (FIG / "fem_band_profile_quick.png").stat().st_mtime >= start - 1.0


@pytest.mark.parametrize("args, words", [
    (["--run", "no-folder", "--tag", "t"], "allowed is LABEL=FOLDER"),
    (["--run", "a=/no/such/run", "--tag", "t"], "no fem_fields.xdmf"),
    (["--quick", "--from", "1.5"], "--from 1.5"),
])
def test_fem_band_profile_refuses_bad_input_and_writes_nothing(args, words):
    refused_with("validation/fem_band_profile.py", *args, words=words)
    assert not list(FIG.glob("fem_band_profile_t.*"))


def test_fem_first_solve_quick_splits_the_plate_force_along_its_depth():
    """fem_first_solve.py --quick: the first solve on h = 0.14 and 0.1 d. The plate load from the surface down,
    F(z), sums the force's own rows, so at the tip it is F0 to round-off; the bed pushes the plate at every depth
    (a passive pressure growing with depth), so F(z) grows monotonically downwards (to 1e-3 F0, the P2
    reaction's interpolation between vertices); its splitting rule, the docstring's example (a uniform
    traction on two P2 edges), is exact; and --compare tabulates the stored study's F0 as it was written."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-m", "doctest", "-v", "validation/fem_first_solve.py"], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "load_from_surface" in proc.stdout, proc.stdout[-3000:]
    start = time.time()
    run_script("validation/fem_first_solve.py", "--quick")
    doc = fresh_json(FIG / "fem_first_solve_quick.json", start)
    assert [r["h"] for r in doc["runs"]] == [0.14, 0.1]
    for r in doc["runs"]:
        assert r["error"] is None, r["error"]
        assert doc["meta"]["z_cuts"][-1] == -1.0
        assert r["load"][-1] == pytest.approx(r["F0"], rel=1e-12)
        assert all(b >= a - 1e-3 * r["F0"] for a, b in zip([0.0, *r["load"]], r["load"])), r["load"]
        # the settling's record: one force per update, stopped on its remainder below the tolerance (or at the cap)
        assert len(r["settle_forces"]) == r["settle_updates"] >= 3
        assert r["settle_updates"] == 1000 or r["settle_remainder"] < doc["meta"]["overrides"]["fem.tolerance"]
    for suffix in (".png", "_settling.png"):
        assert (FIG / f"fem_first_solve_quick{suffix}").stat().st_mtime >= start - 1.0
    # --compare tabulates the stored study as it was written: its F0 on each level
    run_script("validation/fem_first_solve.py", "--compare", "quick", "--tag", "quick")
    table = (FIG / "fem_first_solve_compare_quick.md").read_text()
    assert " | ".join(f"{r['F0']:.4f}" for r in doc["runs"]).replace(" | ", ", ") in table


@pytest.mark.parametrize("args, words", [
    (["--levels", "0.1"], "at least two"),
    (["--quick", "--set", "fem.tolerance=1e-4"], "--tag"),
    (["--quick", "--time-step", "0"], "must be > 0"),
    (["--quick", "--set", "fem.nosuchkey=1", "--tag", "t"], "fem.nosuchkey"),
    (["--compare", "nosuch", "--tag", "t"], "no fem_first_solve_nosuch.json"),
    (["--quick", "--settling", "2", "--tag", "t"], "[3, 1000]"),
    (["--quick", "--settling", "5"], "--tag"),
])
def test_fem_first_solve_refuses_bad_input_and_writes_nothing(args, words):
    refused_with("validation/fem_first_solve.py", *args, words=words)
    assert not list(FIG.glob("fem_first_solve_t.*")) and not list(FIG.glob("fem_first_solve_compare_t.*"))
    assert not list(FIG.glob("fem_first_solve_t_settling.*"))
