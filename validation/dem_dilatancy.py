"""The dilatancy slope K at the plow's inertial number, measured twice: by how fast a dense bed dilates
(K_ψ) and by how much stronger it is (K_μ).

    NUMBA_NUM_THREADS=1 python validation/dem_dilatancy.py [--quick] [--calibration docs/figures/dem_material.json]
        [--inertial-numbers 0.001 0.002 0.005 0.01 0.02] [--seeds 1 2 3] [--set dem.rolling_friction=0.4 --tag TAG]

The shear-cell calibration (validation/dem_calibrate.py) measures μ(I) and φ_eq(I) in steady shear at
I = 0.005 … 0.2, and K from start-up transients at the one inertial number I = 0.02. The plow's band runs
at I ≈ 0.001–0.005 (printed below, from the 32-grain band-cycle scene), and K sets both halves of the
law's density dependence: μ_eff = μ(I) + K (φ − φ_eq) and tan ψ = K (φ − φ_eq). This study shears beds
compacted at friction 0 (the densest) and 0.2 from rest at each I, on several seeds, and fits each run
(csplow.dem.shear_cell.startup_fits):

- K_ψ from the relaxation of the window's φ after the stress peak, dφ/dγ = −φ K_ψ (φ − φ_eq(I));
- K_μ from μ − μ(I) = K_μ (φ − φ_eq(I)) over the same samples.

φ_eq(I) and μ(I) are the calibration's fits (``--calibration``, the JSON that dem_calibrate.py writes beside
its TOML). Means ± standard errors over the runs (those that start at least 0.005 above φ_eq) per I.

Outputs docs/figures/dem_dilatancy[_TAG][_quick].{json,md,png,toml}, the .toml being the calibration's
[material] block with K = K_μ at the plow's inertial numbers. ``--quick``: two inertial numbers, one
seed, a 20 × 12 cell, strain 1 (CI, about a minute). ``--refit`` runs nothing: it fits the stored
transients of the output JSON again (against ``--calibration``) and rewrites the four files.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "validation"))

FIG = REPO / "docs" / "figures"
FIT_KEYS = ("mu_s", "mu_2", "I0", "phi_c", "a", "K")


class BadInput(Exception):
    pass


def read_calibration(path: Path) -> dict:
    """The steady fits of a dem_calibrate.py JSON, checked."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise BadInput(f"--calibration {path}: cannot be read as JSON ({exc.__class__.__name__}); expected the "
                       "JSON that validation/dem_calibrate.py writes beside its TOML") from None
    fits = doc.get("fits") if isinstance(doc, dict) else None
    missing = [k for k in FIT_KEYS if not isinstance(fits, dict) or not isinstance(fits.get(k), (int, float))]
    if missing:
        raise BadInput(f"--calibration {path}: not a shear-cell calibration (no fits {', '.join(missing)}); "
                       "expected the JSON that validation/dem_calibrate.py writes beside its TOML")
    return fits


def plow_band_inertial_number(widths_over_d=(0.4, 1.5)):
    """I = (v/w) d_g / sqrt(p/ρ_s) at half depth of the 32-grain band-cycle scene, for band widths w."""
    import dem_band_cycle

    sc = dem_band_cycle.scene_for(0.0, False)
    d, v, m = sc.plate.depth, sc.plate.speed, sc.material
    p = m.phi0 * m.grain_density * sc.bed.gravity * d / 2
    return [v / (w * d) * m.grain_diameter / math.sqrt(p / m.grain_density) for w in widths_over_d]


def material_block(calibration: Path, plow: dict) -> str:
    """The calibration's [material] block with K = K_μ at the plow's inertial numbers (TOML text)."""
    block = dict(json.loads(Path(calibration).read_text()).get("material") or {})
    lo, hi = plow["I_range"]
    block["dilatancy_K"] = round(plow["K_mu"], 2)
    lines = [f"# The [material] block of {Path(calibration).name}, with the dilatancy slope measured at the plow's",
             f"# inertial numbers (validation/dem_dilatancy.py): K = K_mu = {plow['K_mu']:.2f} +- {plow['K_mu_err']:.2f} "
             f"over I = {lo:g}-{hi:g}",
             f"# ({plow['n_beds']} bed{'s' if plow['n_beds'] != 1 else ''}; K_psi = {plow['K_psi']:.2f} +- {plow['K_psi_err']:.2f}). The law has one K for both.",
             "[material]"]
    return "\n".join(lines + [f"{k} = {v!r}" for k, v in block.items()]) + "\n"


def pm(value, err, digits=2) -> str:
    """'v ± e', or 'v' alone where there is no error (a single run)."""
    return f"{value:.{digits}f} ± {err:.{digits}f}" if np.isfinite(err) else f"{value:.{digits}f}"


def table(res, I_band, calibrated_K) -> str:
    lines = [f"Start-up transients in the DEM shear cell (cell {res['cell'][0]:g} × {res['cell'][1]:g} d_g, "
             f"p = {res['pressure']:g} ρ_s g d_g, strain {res['strain']:g}); K_ψ from the relaxation of φ, K_μ from "
             f"μ − μ(I) against φ − φ_eq(I); mean ± standard error over the runs. The calibration's K = "
             f"{calibrated_K:.3f} (at I = 0.02). The plow's band: I ≈ {min(I_band):.4f}–{max(I_band):.4f}.", "",
             "| I | runs | φ − φ_eq at the peak | μ at the peak | K_ψ | K_μ | K_μ / K_ψ | p's variation |",
             "|---|---|---|---|---|---|---|---|"]
    for I, e in res["by_I"].items():
        resolved = e["K_psi"] > 2 * e["K_psi_err"] if np.isfinite(e["K_psi_err"]) else e["K_psi"] > 0.1
        ratio = f"{e['K_mu'] / e['K_psi']:.2f}" if resolved else "—"
        lines.append(f"| {float(I):g} | {e['n_runs']} | {e['dphi_peak']:+.4f} | {pm(e['mu_peak'], e['mu_peak_err'], 3)} "
                     f"| {pm(e['K_psi'], e['K_psi_err'])} | {pm(e['K_mu'], e['K_mu_err'])} | {ratio} "
                     f"| {100 * e['p_cv']:.0f} % |")
    pl = res["plow"]
    lines += ["", f"Over the plow's I = {pl['I_range'][0]:g}–{pl['I_range'][1]:g} (each bed's mean over these I, then "
              f"mean ± standard error over {pl['n_beds']} bed{'s' if pl['n_beds'] != 1 else ''}): **K_ψ = {pm(pl['K_psi'], pl['K_psi_err'])}, K_μ = "
              f"{pm(pl['K_mu'], pl['K_mu_err'])}**; the [material] block with K = K_μ is in the .toml beside this file."]
    lines += ["", "Per run:", "", "| I | prep friction | seed | φ − φ_eq at the peak | strain at the peak | K_ψ | K_μ |",
              "|---|---|---|---|---|---|---|"]
    for r in res["runs"]:
        lines.append(f"| {r['I']:g} | {r['prep_friction']:g} | {r['seed']} | {r['dphi_peak']:+.4f} | {r['gamma_peak']:.3f} "
                     f"| {pm(r['K_psi'], r['K_psi_err'])} | {pm(r['K_mu'], r['K_mu_err'])} |")
    return "\n".join(lines) + "\n"


def figure(res, I_band, calibrated_K, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from csplow.dem.shear_cell import steady_law

    fits = res["fits"]
    Is = sorted({r["I"] for r in res["runs"]})
    densest = min(r["prep_friction"] for r in res["runs"])
    cmap = plt.get_cmap("viridis")
    fig, ax = plt.subplots(1, 3, figsize=(13.5, 4.0))
    for k, I in enumerate(Is):
        col = cmap(k / max(len(Is) - 1, 1))
        phi_eq, mu_eq = steady_law(fits, I)
        dense = [r for r in res["runs"] if r["I"] == I and r["prep_friction"] == densest]
        for j, r in enumerate(dense):
            g = np.array(r["strain"])
            ax[0].plot(g, np.array(r["phi"]) - phi_eq, ".", ms=2.5, color=col, label=f"I = {I:g}" if j == 0 else None)
            sel = g >= r["gamma_peak"]
            ax[1].plot(np.array(r["phi"])[sel] - phi_eq, np.array(r["mu"])[sel] - mu_eq, ".", ms=2.5, color=col,
                       label=f"I = {I:g}" if j == 0 else None)
        e = res["by_I"][I]
        if np.isfinite(e["K_psi"]):
            gg = np.linspace(0, max(res["strain"], 0.1), 200)
            r0 = dense[0]
            p0 = phi_eq + r0["dphi_start_fit"]
            rel = phi_eq / (1 - (1 - phi_eq / p0) * np.exp(-e["K_psi"] * phi_eq * gg))
            ax[0].plot(gg + r0["gamma_peak"], rel - phi_eq, "-", color=col, lw=1.2)
        x = np.linspace(-0.01, 0.045, 10)
        ax[1].plot(x, e["K_mu"] * x, "-", color=col, lw=1.2)
    ax[0].axhline(0, color="k", lw=0.6)
    ax[0].set(xlabel="shear strain γ", ylabel="φ − φ_eq(I)", title="(a) the densest bed dilates (lines: K_ψ fit)")
    ax[0].set_xlim(0, min(1.0, res["strain"]))
    ax[0].legend(fontsize=8)
    x = np.linspace(-0.01, 0.045, 10)
    ax[1].plot(x, calibrated_K * x, "k--", lw=1, label=f"the calibration's K = {calibrated_K:.2f}")
    ax[1].set(xlabel="φ − φ_eq(I)", ylabel="μ − μ(I)", title="(b) and is stronger (after the peak; lines: K_μ)")
    ax[1].legend(fontsize=8)
    for key, mk, lab in (("K_psi", "o", "K_ψ (dilation)"), ("K_mu", "s", "K_μ (strength)")):
        y = [res["by_I"][I][key] for I in Is]
        ye = [res["by_I"][I][key + "_err"] for I in Is]
        ax[2].errorbar(Is, y, yerr=ye, fmt=mk + "-", capsize=3, label=lab)
    ax[2].axhline(calibrated_K, color="k", ls="--", lw=1, label="the calibration's K (at I = 0.02)")
    ax[2].axvspan(min(I_band), max(I_band), color="0.85", label="the plow's band")
    ax[2].set(xscale="log", xlabel="inertial number I", ylabel="K", title="(c) K against I")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 inertial numbers, 1 seed, a small cell (CI)")
    ap.add_argument("--calibration", type=Path, default=FIG / "dem_material.json",
                    help="the steady fits (the JSON written by dem_calibrate.py)")
    ap.add_argument("--inertial-numbers", type=float, nargs="+", default=None)
    ap.add_argument("--seeds", type=int, nargs="+", default=None)
    ap.add_argument("--preps", type=float, nargs="+", default=None, help="compaction frictions (default 0 0.2)")
    ap.add_argument("--set", action="append", default=[], help="scene override key=value (the contact law)")
    ap.add_argument("--tag", default="", help="name of this variant in the outputs' names")
    ap.add_argument("--refit", action="store_true", help="fit the stored transients again, run nothing")
    a = ap.parse_args(argv)
    from csplow.errors import InputError
    from csplow.dem.shear_cell import startup_by_I, startup_fits, startup_pooled, startup_study, steady_law
    from csplow.scene import load_scene

    try:
        fits = read_calibration(a.calibration)
        if a.tag and not all(c.isalnum() or c in "-." for c in a.tag):
            raise BadInput(f"--tag {a.tag!r}: letters, digits, '-' and '.' only (it names files)")
        if a.inertial_numbers is not None and min(a.inertial_numbers) <= 0:
            raise BadInput(f"--inertial-numbers {a.inertial_numbers}: must all be > 0")
        scene = load_scene("dem-plow").with_overrides(a.set)
    except (BadInput, InputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    stem = "dem_dilatancy" + (f"_{a.tag}" if a.tag else "") + ("_quick" if a.quick else "")
    if a.refit:
        try:
            res = json.loads((FIG / f"{stem}.json").read_text())
            runs = res["runs"]
        except (OSError, ValueError, KeyError, TypeError):
            print(f"error: --refit: {FIG / stem}.json is not a stored dem_dilatancy study; run without --refit "
                  "first", file=sys.stderr)
            return 2
        for r in runs:
            r.update(startup_fits(r["strain"], r["phi"], r["mu"], *steady_law(fits, r["I"])))
        res.update(by_I=startup_by_I(runs), fits=fits, calibration=str(a.calibration))
    else:
        opts = dict(inertial_numbers=(0.001, 0.002, 0.005, 0.01, 0.02), preps=(0.0, 0.2), seeds=(1, 2, 3))
        if a.quick:
            opts.update(inertial_numbers=(0.002, 0.02), preps=(0.0,), seeds=(1,), strain=1.0, n_samples=40,
                        width=20.0, height=12.0)
        for key in ("inertial_numbers", "seeds", "preps"):
            if getattr(a, key) is not None:
                opts[key] = tuple(getattr(a, key))
        t0 = time.process_time()
        res = startup_study(scene, fits=fits, progress=sys.stderr.isatty(), **opts)
        res.update(cpu_seconds=time.process_time() - t0, quick=a.quick, scene_changes=a.set,
                   calibration=str(a.calibration))
    I_band = plow_band_inertial_number()
    res["plow_band_inertial_number"] = I_band
    grid = sorted({r["I"] for r in res["runs"]})
    I_lo = max([i for i in grid if i <= min(I_band)], default=grid[0])
    I_hi = min([i for i in grid if i >= max(I_band)], default=grid[-1])
    res["plow"] = startup_pooled(res["runs"], I_lo, I_hi)
    material = material_block(a.calibration, res["plow"])
    FIG.mkdir(parents=True, exist_ok=True)
    md = table(res, I_band, fits["K"])
    for suffix, write in ((".json", lambda p: p.write_text(json.dumps(res, indent=1, default=float))),
                          (".md", lambda p: p.write_text(md)),
                          (".toml", lambda p: p.write_text(material)),
                          (".png", lambda p: figure(res, I_band, fits["K"], p))):
        tmp = FIG / f".{stem}{suffix}.tmp{suffix}"
        write(tmp)
        tmp.replace(FIG / f"{stem}{suffix}")
    print(md)
    print(f"CPU {res.get('cpu_seconds', 0):.0f} s of the runs -> {FIG / stem}.{{json,md,png,toml}}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
