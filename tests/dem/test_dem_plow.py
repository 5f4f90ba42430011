"""The DEM plow behind the model contract: units, beds, spill rule, checkpoint/resume (tiny, fast scenes)."""

import math

import numpy as np
import pytest

from csplow.dem import prep
from csplow.dem import run as dem_run
from csplow.errors import InputError
from csplow.scene import load_scene

DG = 256e-6


def tiny(**changes):
    """A ~250-grain plow: plate 5 d_g deep, dragged 4 d_g at 0.5 sqrt(g d_g), soft grains, coarse step."""
    base = {
        "plate.depth": 5 * DG, "plate.thickness": 2 * DG, "drag.distance": 4 * DG, "bed.length": 0.1,
        "bed.depth": 0.01, "plate.speed": 0.5 * math.sqrt(9.81 * DG), "drag.sample_rate": 2000.0,
        "bed.spill_height": 2 * DG, "dem.kn": 5.0e3, "dem.dt_safety": 20.0, "dem.bed_ahead": 2.0,
        "dem.bed_behind": 0.6,
    }
    base.update(changes)
    return load_scene("dem-plow").with_values(base)


def test_run_fills_the_contract_in_si_units(tmp_path):
    s = tiny()
    r = dem_run(s, out_dir=tmp_path)
    n = len(r.t)
    assert n > 10 and r.F_x.shape == r.F_z.shape == r.eta_m.shape == (n,)
    # t and x consistent with the plate speed (SI), samples at the requested rate (to one time step)
    assert r.x[-1] == pytest.approx(s.plate.speed * r.t[-1], rel=1e-9)
    assert np.diff(r.t).mean() == pytest.approx(1 / s.drag.sample_rate, rel=0.05)
    assert r.x[-1] >= s.drag.distance * (1 - 1e-9)
    # the plate is pushed back: mean resisting force positive, of the order of rho g W d^2 (0.2 .. 10)
    scale = r.extra["force_scale_rho_g_W_d2_N"]
    assert 0.2 < r.F_x.mean() / scale < 10
    assert r.cost["particles"] > 100 and r.cost["steps"] > 0 and r.cost["threads"] == 1
    for key in ("phi0_achieved", "froude_grain", "kn_grain_units", "plate_depth_grains"):
        assert key in r.extra
    assert r.extra["plate_depth_grains"] == pytest.approx(5.0)
    assert r.delta_A_over_AP is not None and math.isfinite(r.delta_A_over_AP)
    assert all(p.startswith(str(tmp_path)) for p in r.files)


def test_killed_then_resumed_run_gives_a_bit_identical_force_record(tmp_path):
    """A run stopped after 17 samples (checkpoint every 5) and resumed reproduces the uninterrupted record
    exactly, its grain snapshots (every 5 samples: three taken before the kill) included."""
    s = tiny(**{"dem.checkpoint_every": 5 / 2000.0, "dem.resume": True, "dem.snapshot_every": 0.25})
    full = dem_run(s, out_dir=tmp_path / "full")
    from csplow.dem.plow import run as plow_run

    with pytest.raises(KeyboardInterrupt):
        plow_run(s, out_dir=tmp_path / "cut", _abort_after_samples=17)
    with np.load(tmp_path / "cut" / "dem_checkpoint.npz") as ck:
        ids_at_resume = ck["ids"].copy()
    resumed = dem_run(s, out_dir=tmp_path / "cut")
    assert len(resumed.t) == len(full.t)
    assert np.array_equal(resumed.F_x, full.F_x) and np.array_equal(resumed.F_z, full.F_z)
    assert np.array_equal(resumed.t, full.t) and np.array_equal(resumed.eta_m, full.eta_m)
    # the beds re-sort their grains in memory (engine.REORDER_EVERY): the resumed part of the run
    # did re-sort, and it re-sorted exactly as the uninterrupted run (same final slots and state)
    with np.load(tmp_path / "full" / "dem_final.npz") as a, np.load(tmp_path / "cut" / "dem_final.npz") as b:
        assert not np.array_equal(a["ids"], ids_at_resume)
        for k in ("ids", "P", "kind", "nj", "hist", "whist"):
            assert np.array_equal(a[k], b[k]), k
    with np.load(tmp_path / "full" / "dem_snapshots.npz") as a, np.load(tmp_path / "cut" / "dem_snapshots.npz") as b:
        assert sorted(a.files) == sorted(b.files) and "s3_vx" in a.files
        samples = [int(a[f"s{i}_sample"]) for i in range(sum(k.endswith("_sample") for k in a.files))]
        assert samples == list(range(5, len(full.t) + 1, 5))
        for k in a.files:
            assert np.array_equal(a[k], b[k]), k
        # the plate's front in the snapshot is where the plate has been driven to: x_front0 + v t
        v_gu = s.plate.speed / math.sqrt(9.81 * DG)
        t_gu = full.t[samples[-1] - 1] / math.sqrt(DG / 9.81)
        x0 = a["s0_x_plate"] - v_gu * full.t[4] / math.sqrt(DG / 9.81)
        assert float(a[f"s{len(samples) - 1}_x_plate"]) == pytest.approx(float(x0) + v_gu * t_gu, rel=1e-9)


def test_bed_is_deterministic_for_a_seed_and_changes_with_it():
    kw = dict(spread=0.17, kn=5e3, gn=60.0, dt=1e-3, mu_prep=0.5, mu_run=0.5, mu_wall=0.5, sides="walls",
              max_time=15.0)
    a, ia = prep.rain_bed(15.0, 6.0, seed=4, **kw)
    b, ib = prep.rain_bed(15.0, 6.0, seed=4, **kw)
    c, ic = prep.rain_bed(15.0, 6.0, seed=5, **kw)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y) and ia["phi0"] == ib["phi0"]
    assert not np.array_equal(a.rad[: min(a.n, c.n)], c.rad[: min(a.n, c.n)])


def test_unreachable_phi0_is_refused_with_the_range():
    lo, hi = min(prep.PHI_MAP["phi0"]), max(prep.PHI_MAP["phi0"])
    with pytest.raises(InputError, match=rf"material.phi0 = 0.9 .*\[{lo:.3f}, {hi:.3f}\]"):
        prep.prep_friction_for(0.9)
    mu = prep.prep_friction_for(0.5 * (lo + hi))
    assert min(prep.PHI_MAP["prep_friction"]) <= mu <= max(prep.PHI_MAP["prep_friction"])


def test_spill_rule_removes_material_lifted_ahead_of_the_plate(tmp_path):
    """A spill height below the heap removes grains; a spill height above the bed removes none, and
    keeping the heap raises the mean force (more weight on the wedge)."""
    low = dem_run(tiny(**{"bed.spill_height": 0.5 * DG}))
    high = dem_run(tiny(**{"bed.spill_height": 5e-3}))
    assert low.extra["n_spilled"] > 0 and high.extra["n_spilled"] == 0
    assert high.F_x.mean() > low.F_x.mean()


def test_resume_refuses_a_checkpoint_of_another_scene(tmp_path):
    from csplow.dem.plow import run as plow_run

    s = tiny(**{"dem.checkpoint_every": 5 / 2000.0, "dem.resume": True})
    with pytest.raises(KeyboardInterrupt):
        plow_run(s, out_dir=tmp_path, _abort_after_samples=6)
    other = s.with_values({"plate.speed": 0.4 * math.sqrt(9.81 * DG)})
    with pytest.raises(InputError, match="different scene"):
        dem_run(other, out_dir=tmp_path)
