"""The command line: outputs of a run, analysis of a lab record, and bad input refused cleanly."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from csplow.cli import main


def csplow(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "csplow", *args], capture_output=True, text=True, cwd=cwd)


def test_run_writes_the_common_outputs(tmp_path):
    out = tmp_path / "bulk"
    assert main(["run", "paper-bulk", "--out", str(out), "--quiet"]) == 0
    files = {p.name for p in out.iterdir()}
    assert {"forces.csv", "summary.json", "force.png", "theta_force.png"} <= files
    assert not any(f.startswith(".") for f in files)                 # no temporary left behind
    with (out / "forces.csv").open() as fh:
        header = next(csv.reader(fh))
    assert header[:5] == ["t_s", "x_m", "F_x_N", "F_z_N", "theta_deg"]
    s = json.loads((out / "summary.json").read_text())
    for key in ("model", "mean_force_N", "sigma_F_N", "delta_L_m", "delta_A_over_AP", "stationary_fraction",
                "theta_mean_deg", "cpu_seconds", "scene", "version"):
        assert key in s
    assert s["model"] == "wedge" and s["delta_A_over_AP"] is None           # the wedge cannot give it
    assert s["scene"]["material"]["phi0"] == 0.619
    data = np.loadtxt(out / "forces.csv", delimiter=",", skiprows=1)
    assert data.shape == (2501, 6) and data[-1, 1] == pytest.approx(0.5)


def test_set_overrides_reach_the_run(tmp_path):
    out = tmp_path / "loose"
    assert main(["run", "paper-bulk", "--out", str(out), "--set", "material.phi0=0.59", "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["scene"]["material"]["phi0"] == 0.59 and s["sigma_F_N"] == 0.0 and s["delta_L_m"] is None


@pytest.mark.parametrize(
    "args, words",
    [
        (["run", "no-such-scene"], "shipped:"),
        (["run", "paper-bulk", "--set", "material.phi0=1.5"], "material.phi0"),
        (["run", "paper-bulk", "--set", "plate.sped=1"], "did you mean 'plate.speed'"),
        (["run", "paper-bulk", "--set", "plate.depth=0.5"], "deeper than bed.depth"),
        (["run", "paper-bulk", "--model", "lbm"], "invalid choice"),
        # refused by the model itself, after the runner has made --out: the folder is removed again
        (["run", "paper-bulk", "--model", "fem", "--set", "fem.creep_dilates=false"], "needs fem.rheology"),
        (["analyze", "missing.csv", "--depth", "0.08"], "cannot be read"),
        (["analyze", "f.csv"], "--depth"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, words):
    r = csplow(*args, "--out", "o", cwd=tmp_path) if args[0] == "run" else csplow(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert words in r.stderr and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "runs").exists()


def test_non_empty_out_is_refused(tmp_path):
    (tmp_path / "keep.txt").write_text("precious")
    r = csplow("run", "paper-bulk", "--out", str(tmp_path))
    assert r.returncode == 2 and "not an empty folder" in r.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def lab_record(path, period=0.05, nan_at=None, header="t_s,x_m,F_x_N,F_z_N", noise=0.0):
    x = np.linspace(0, 0.5, 2001)
    F = 4 + 0.5 * np.mod(x / period, 1.0) + 0.8 * x**2 + noise * np.random.default_rng(7).normal(size=x.size)
    if nan_at is not None:
        F[nan_at] = np.nan
    np.savetxt(path, np.column_stack([x / 0.04, x, F, 0 * x]), delimiter=",", header=header, comments="")


def test_analyze_reproduces_a_known_period(tmp_path):
    lab_record(tmp_path / "lab.csv")
    out = tmp_path / "res"
    assert main(["analyze", str(tmp_path / "lab.csv"), "--depth", "0.08", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["delta_L_m"] == pytest.approx(0.05, rel=0.03)   # 10 periods: cubic-detrend bias ~ 1/N^2
    assert s["sigma_F_N"] == pytest.approx(0.5 / np.sqrt(12), rel=0.02)
    assert (out / "force.png").stat().st_size > 10_000


def test_analyze_smooth_finds_the_period_under_grain_noise(tmp_path):
    """A 5 cm sawtooth of height 0.5 N under white noise of s.d. 0.5 N: the plain crossings are the noise's
    (ΔL a few samples); the running mean over 1 cm (noise left: 0.5/√40 = 0.08 N) with a hysteresis of
    0.1 N gives back the period to 4 %, and the autocorrelation finds it to 3 %."""
    lab_record(tmp_path / "lab.csv", noise=0.5)
    assert main(["analyze", str(tmp_path / "lab.csv"), "--depth", "0.08", "--out", str(tmp_path / "raw")]) == 0
    raw = json.loads((tmp_path / "raw" / "summary.json").read_text())
    assert raw["delta_L_m"] < 0.01 and raw["smoothing_window_m"] == 0.0
    assert main(["analyze", str(tmp_path / "lab.csv"), "--depth", "0.08", "--smooth", "0.01", "--hysteresis", "0.1",
                 "--out", str(tmp_path / "smooth")]) == 0
    s = json.loads((tmp_path / "smooth" / "summary.json").read_text())
    assert s["smoothing_window_m"] == 0.01
    assert s["delta_L_m"] == pytest.approx(0.05, rel=0.04)
    assert s["dominant_period_m"] == pytest.approx(0.05, rel=0.03) and s["autocorrelation_peak"] > 0.5
    assert s["mean_force_N"] == pytest.approx(raw["mean_force_N"], rel=1e-3)
    r = csplow("analyze", "lab.csv", "--depth", "0.08", "--smooth", "-1", cwd=tmp_path)
    assert r.returncode == 2 and "smoothing window" in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "lab-analysis").exists()


@pytest.mark.parametrize("kind, words", [("nan", "non-finite"), ("header", "missing column")])
def test_analyze_refuses_bad_records(tmp_path, kind, words):
    if kind == "nan":
        lab_record(tmp_path / "f.csv", nan_at=100)
    else:
        lab_record(tmp_path / "f.csv", header="time,pos,force,fz")
    r = csplow("analyze", "f.csv", "--depth", "0.08", cwd=tmp_path)
    assert r.returncode == 2 and words in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "f-analysis").exists()


def test_scenes_and_help():
    r = csplow("scenes")
    assert r.returncode == 0 and "paper-bulk" in r.stdout and "retaining-wall" in r.stdout
    assert csplow("--help").returncode == 0 and "analyze" in csplow("--help").stdout
    r = csplow("show", "paper-bulk", "--set", "material.phi0=0.6")
    assert r.returncode == 0 and "phi0 = 0.6\n" in r.stdout


def test_quiet_when_not_on_a_terminal(tmp_path):
    # CI and pipes: no progress bar, nothing on stderr
    r = csplow("run", "paper-bulk", "--out", str(tmp_path / "o"))
    assert r.returncode == 0 and r.stderr == "" and "mean F_D" in r.stdout


def test_progress_bar_follows_the_terminal():
    from csplow.progress import progress_bar

    assert progress_bar(10, "x", enabled=False).disable
    assert not progress_bar(10, "x", enabled=True).disable


@pytest.mark.parametrize(
    "args, words",
    [
        (["run", "paper-bulk", "--resume", "--out", "."], "only the dem and fem models"),
        (["run", "paper-bulk", "--model", "fem", "--resume", "--out", "."], "holds no fem_checkpoint.npz"),
        (["run", "dem-plow", "--resume"], "needs --out"),
        (["run", "dem-plow", "--resume", "--out", "."], "holds no dem_checkpoint.npz"),
        (["calibrate", "dem-plow", "--out", "exists.toml"], "exists; choose a new file"),
        (["calibrate", "dem-plow", "--out", "nowhere/m.toml"], "does not exist"),
    ],
)
def test_resume_and_calibrate_refuse_bad_requests(tmp_path, args, words):
    (tmp_path / "exists.toml").write_text("")
    r = csplow(*args, cwd=tmp_path)
    assert r.returncode == 2 and words in r.stderr and r.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exists.toml"]
