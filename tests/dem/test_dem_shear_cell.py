"""The shear cell: momentum balance of the measured stress, conventions, and the [material] block."""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from csplow.dem import shear_cell as sc
from csplow.scene import load_scene


def test_pressure_controlled_cell_balances_the_imposed_stress():
    """Sheared at I ~ 0.05: the time-averaged top-wall normal stress equals the imposed P (3 %), and the
    bulk (Love-Weber + kinetic) stress tensor agrees with the wall stresses (s_yy to 10 %, s_xy to 15 %):
    momentum balance across the layer."""
    s, info = sc.build_cell(width=20.0, height=12.0, pressure=20.0, kn=2e4, compress_time=10.0, dt_safety=30.0)
    rows = sc.shear_run(s, info, 0.05, strain=3.0, n_samples=12, sub=4)
    st = sc.steady_state(rows, strain_transient=1.0)
    assert st["wall_syy"] == pytest.approx(20.0, rel=0.03)
    assert st["syy"] == pytest.approx(st["wall_syy"], rel=0.10)
    assert abs(st["sxy"]) == pytest.approx(abs(st["wall_sxy"]), rel=0.15)
    assert 0.1 < st["mu"] < 0.6 and 0.7 < st["phi"] < 0.86


def test_invariants_are_the_continuum_convention():
    """Pure shear stress s_xy = tau on p: tau/p = s_xy/p; a Mohr-Coulomb state at yield has tau/p = sin(phi')."""
    p, tau = sc.invariants(1.0, 1.0, 0.3)
    assert (p, tau) == pytest.approx((1.0, 0.3))
    phi = math.radians(30)
    # principal stresses of a Mohr-Coulomb state at yield: s1/s3 = (1 + sin)/(1 - sin)
    s3 = 1.0
    s1 = s3 * (1 + math.sin(phi)) / (1 - math.sin(phi))
    p, tau = sc.invariants(s1, s3, 0.0)
    assert tau / p == pytest.approx(math.sin(phi), rel=1e-12)


def test_material_block_is_a_valid_scene_material(tmp_path):
    fits = {"mu_s": 0.24, "mu_s_err": 0.004, "mu_2": 0.6, "mu_2_err": 0.1, "I0": 0.2, "I0_err": 0.1, "phi_c": 0.8165,
            "phi_c_err": 0.002, "a": 0.33, "a_err": 0.04, "K": 0.8, "K_err": 0.3, "pressure": 20.0, "kn_over_p": 1000.0}
    material = {"grain_diameter": 256e-6, "grain_density": 2510.0, "phi0": 0.82, "phi_c": 0.8165, "mu_s": 0.24,
                "mu_2": 0.6, "I0": 0.2, "dilatancy_K": 0.8, "phi_eq_slope": 0.33}
    path = sc.write_toml({"material": material, "fits": fits, "points": []}, tmp_path / "m.toml")
    block = tomllib.loads(path.read_text())["material"]
    scene = load_scene("dem-plow").with_values({f"material.{k}": v for k, v in block.items()})
    assert scene.material.phi_c == pytest.approx(0.8165) and scene.material.dilatancy_K == pytest.approx(0.8)


def test_mu_I_fit_recovers_a_known_law():
    I = np.array([0.005, 0.01, 0.02, 0.05, 0.1, 0.2])
    mu = 0.25 + (0.6 - 0.25) / (1 + 0.2 / I)
    fit = sc.fit_mu_I([{"I": i, "mu": m, "mu_err": 1e-3} for i, m in zip(I, mu)])
    assert (fit["mu_s"], fit["mu_2"], fit["I0"]) == pytest.approx((0.25, 0.6, 0.2), rel=1e-4)
    lin = sc.fit_phi_eq([{"I": i, "phi": 0.81 - 0.3 * i, "phi_err": 1e-3} for i in I])
    assert (lin["phi_c"], lin["a"]) == pytest.approx((0.81, 0.3), rel=1e-8)


def test_mu_I_fit_that_does_not_saturate_stays_a_valid_friction():
    """A cell that never reaches μ(I)'s plateau (rolling resistance: μ still rising at I = 0.1) drives μ_2
    to the fit's bound; the bound is 0.99, so that the block is still a scene material (μ = sin φ' < 1)."""
    I = np.array([0.004, 0.009, 0.016, 0.045, 0.085, 0.106])
    mu = 0.39 + 1.0 * I
    fit = sc.fit_mu_I([{"I": i, "mu": m, "mu_err": 5e-3} for i, m in zip(I, mu)])
    assert fit["mu_2"] == pytest.approx(0.99, abs=1e-6)
    load_scene("dem-plow").with_values({"material.mu_s": round(fit["mu_s"], 4), "material.mu_2": round(fit["mu_2"], 4),
                                        "material.I0": round(fit["I0"], 4)})


def synthetic_startup(K_psi, K_mu, *, phi_eq=0.816, mu_eq=0.24, phi_start=0.848, noise=(0.0, 0.0), seed=0):
    """Start-up samples (γ, φ, μ) of a bed that follows the critical-state law exactly (dφ/dγ = −φ K_ψ (φ − φ_eq),
    μ = μ_eq + K_μ (φ − φ_eq)) after an elastic loading over γ < 0.05, with Gaussian noise on φ and μ."""
    rng = np.random.default_rng(seed)
    g = np.linspace(0.0125, 2.0, 80)
    phi = phi_eq / (1 - (1 - phi_eq / phi_start) * np.exp(-K_psi * phi_eq * np.maximum(g - 0.05, 0.0)))
    mu = (mu_eq + K_mu * (phi - phi_eq)) * np.minimum(g / 0.05, 1.0)
    phi = phi + noise[0] * rng.standard_normal(len(g))
    mu = mu + noise[1] * rng.standard_normal(len(g))
    return g, phi, mu


def test_startup_fits_recover_both_slopes_with_honest_errors():
    """A transient with the noise of the 40 × 20 cell at I = 0.002 (σ_φ = 0.002, σ_μ = 0.025 per sample, as
    in its steady tail) and an elastic loading before the peak. Over 40 seeds the fits recover K_ψ = 10 and
    K_μ = 4 within 5 % on average: the loading is left out, and K_μ is not biased low by the noise in φ.
    Each run's quoted error is its scatter over the seeds (ratio 0.7–1.4; 1.01 and 0.88 when written)."""
    fits = [sc.startup_fits(*synthetic_startup(10.0, 4.0, noise=(0.002, 0.025), seed=k), 0.816, 0.24)
            for k in range(40)]
    for key, true in (("K_psi", 10.0), ("K_mu", 4.0)):
        v = np.array([f[key] for f in fits])
        err = np.median([f[key + "_err"] for f in fits])
        assert v.mean() == pytest.approx(true, rel=0.05), (key, v.mean())
        assert 0.7 < err / v.std(ddof=1) < 1.4, (key, err, v.std(ddof=1))
    # the peak is found where the loading ends (γ = 0.05), up to four samples late (the noise in μ)
    assert all(0.05 <= f["gamma_peak"] <= 0.05 + 4 * 0.025 for f in fits)


def test_quick_calibration_reproduces_the_full_cells_friction_and_critical_state(tmp_path):
    """calibrate(quick=True) end to end (a 20 × 16 cell, three inertial numbers, strain 4): its μ_s and φc
    agree with the full 40 × 20 calibration shipped in docs/figures/dem_material.json (μ_s 0.239 ± 0.004,
    φc 0.8165 ± 0.0017) within 0.03 and 0.01 (the small cell's own scatter; 0.232 and 0.823 when written),
    and it writes a [material] block that is a valid scene material."""
    import json

    full = json.loads((Path(__file__).resolve().parents[2] / "docs" / "figures" / "dem_material.json").read_text())
    res = sc.calibrate(load_scene("dem-plow"), quick=True, out=tmp_path / "m.toml")
    assert res["fits"]["mu_s"] == pytest.approx(full["fits"]["mu_s"], abs=0.03)
    assert res["fits"]["phi_c"] == pytest.approx(full["fits"]["phi_c"], abs=0.01)
    block = tomllib.loads((tmp_path / "m.toml").read_text())["material"]
    load_scene("dem-plow").with_values({f"material.{k}": v for k, v in block.items()})
