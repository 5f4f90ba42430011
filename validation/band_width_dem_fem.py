"""Is the shear band narrower above φc? The DEM at the band-cycle plate against the continuum with a length.

    python validation/band_width_dem_fem.py [--quick] [--reuse] [--levels 0.1 0.07 0.05] [--jobs 2]
        [--dem docs/figures/dem_band_cycle.json [docs/figures/dem_band_cycle_intermediate.json ...]]
        [--checkpoints runs/band-width-dem-fem] [--scan material.nonlocal_A=0.24,0.96 --scan-level 0.05]
        [--set material.dilatancy_K=2.5 --tag K-plow]

The DEM band-cycle study (validation/dem_band_cycle.py, docs/dem.md) measured from its snapshots where the
32-grain plate's band sits at half depth and how wide it is, in beds settled below and above φc: above φc
the band is narrower. This script asks whether the continuum predicts that with nothing fitted to the
drag: the FEM with the nonlocal flow rule (granular fluidity, ξ = A d_g/√|μ − μ_qs(φ)|, the scene's
published A), the [material] block the DEM's own shear cell calibrated and the scene's moving top, at each
DEM bed's φ0, on several mesh levels. validation/fem_mesh_convergence.py does the runs (its study
``fem_mesh_convergence_dem-plow_band-cycle[-TAG]``, with checkpoints, so a stopped study continues);
``--reuse`` reads that stored study instead.

The band is measured on both as the DEM measures it, along the line half a plate depth below the
undisturbed surface:

* w_x, the horizontal distance from where the lab-frame speed first falls below 0.9 v to where it first
  falls below 0.1 v (DEM: the grains' displacements over 4 d_g of travel in 1-d_g bins, averaged over the
  snapshots of x = 2–6 d; FEM: the P2 velocity at the end of the drag, probed every 0.0175 d, its band
  being steady: the s.d. in time of its per-step width is given beside it);
* x_½, where the speed first falls below v/2, ahead of the plate;
* the FEM's width normal to the band, the mean over x ≥ 2 d of the convergence study's per-step width (from
  0.9 to 0.1 of the wedge's speed, times sin θ; docs/localisation.md);
* ⟨F⟩/ρgWd², with ρ = φ0 ρ_s, over x ≥ 2 d (in --quick, the FEM record's second half).

With the observed orders over the levels and the Richardson limits (fem_mesh_convergence.convergence).

``--scan KEY=V1,V2,...`` (repeatable) runs the FEM again on one level (``--scan-level``) with one scene
value changed at a time, at the same beds: what the band's width and the loose-to-dense contrast owe to
that parameter (the nonlocal amplitude A, the dilatancy K). A scan is a diagnostic beside the prediction,
not a fit: the prediction is the unchanged scene's.

``--set material.KEY=VALUE`` (repeatable, with ``--tag NAME``) changes the continuum's material for every
run, levels and scans alike: another calibration of the same DEM material (the dilatancy slope measured at
the plow's inertial number, validation/dem_dilatancy.py). The DEM's scene is not touched; the outputs and
the FEM study are named after the tag.

``--quick``: the 8-grain plate of dem_band_cycle_quick.json, two levels (h = 0.14, 0.1 d), 6 steps each
(about a minute; CI). Writes docs/figures/band_width_dem_fem[_TAG][_quick].{json,md,png}.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FIG = REPO / "docs" / "figures"
sys.path.insert(0, str(REPO))

from csplow.fem import band  # noqa: E402
import dem_band_cycle  # noqa: E402  (validation/, beside this script)
import fem_mesh_convergence  # noqa: E402

LEVELS = (0.1, 0.07, 0.05)
QUICK_LEVELS = (0.14, 0.1)
FEM_TAG = "band-cycle"
MIN_ORDER = 0.5  # the lowest observed order taken as convergence: below it no Richardson limit is given
PROBE_TO = 3.5  # d: the loose bed's band reaches past the mesh's fine region (1.8 d), within the 4.5 d domain


class BadInput(Exception):
    """A --dem, --levels, --jobs or --scan value this study cannot use: one error line, exit 2."""


def dem_studies(paths) -> dict:
    """The beds of one or more DEM band-cycle studies of one scene (another bed settled later has its own
    json: dem_band_cycle.py --collect --tag), as one study."""
    docs = [dem_study(p) for p in paths]
    changes = [d.get("scene_changes") or {} for d in docs]
    if any(c != changes[0] for c in changes[1:]) or len({bool(d.get("quick")) for d in docs}) > 1:
        raise BadInput(f"--dem {' '.join(map(str, paths))}: the studies were run on other scenes "
                       "(scene changes or --quick differ); compare one scene at a time")
    rows = [r for d in docs for r in d["rows"]]
    if len({round(r["phi0"], 4) for r in rows}) < len(rows):
        raise BadInput(f"--dem {' '.join(map(str, paths))}: two beds at the same φ0; give each study once")
    return {**docs[0], "rows": rows}


def dem_study(path: Path) -> dict:
    """The DEM band-cycle study's json, checked for what this comparison reads."""
    try:
        doc = json.loads(Path(path).read_text())
        rows = doc["rows"]
        for r in rows:
            for k in ("prep_friction", "phi0", "phi0_minus_phi_c", "band_width_over_d_mean",
                      "snapshot_front_half_over_d_mean", "mean_F_over_rho_g_W_d2", "window_over_d"):
                if not isinstance(r[k], (int, float, list)):
                    raise KeyError(k)
    except (OSError, ValueError) as e:
        raise BadInput(f"--dem {path}: not a readable json file ({e})") from None
    except (KeyError, TypeError) as e:
        raise BadInput(f"--dem {path}: not a dem_band_cycle.py study with band measures (missing {e}); "
                       "run validation/dem_band_cycle.py --collect first") from None
    if not rows:
        raise BadInput(f"--dem {path}: the study has no beds")
    return doc


def variant_tag(path: Path) -> str:
    """'rolling0.4' for dem_band_cycle_rolling0.4.json, '' for the round disks' study."""
    stem = Path(path).stem.removesuffix("_quick")
    return stem.removeprefix("dem_band_cycle").lstrip("_")


def fem_settings(doc: dict, quick: bool) -> tuple[list[str], list[float]]:
    """The FEM study's --set values (the DEM scene's plate and bed, the variant's material) and its φ0s."""
    extra = doc.get("scene_changes") or {}
    scene = dem_band_cycle.scene_for(doc["rows"][0]["prep_friction"], quick, extra)
    values = {"plate.depth": scene.plate.depth, "plate.speed": scene.plate.speed, "bed.depth": scene.bed.depth,
              "bed.spill_height": scene.bed.spill_height, "bed.length": scene.bed.length}
    values.update({k: v for k, v in extra.items() if k.startswith("material.")})
    sets = [f"{k}={v!r}" for k, v in values.items()]
    phis = sorted({round(r["phi0"], 4) for r in doc["rows"]})
    return sets, phis


def scans(items) -> list[tuple[str, list]]:
    """``--scan KEY=V1,V2`` strings as (key, [values]), each value checked against the scene's schema."""
    from csplow.errors import InputError
    from csplow.scene import load_scene, parse_assignments

    out = []
    for item in items:
        key, sep, text = item.partition("=")
        values = [v.strip() for v in text.split(",") if v.strip()]
        if not sep or not key.strip() or not values:
            raise BadInput(f"--scan {item!r}: expected KEY=V1,V2,..., e.g. --scan material.nonlocal_A=0.24,0.96")
        try:
            parsed = [parse_assignments([f"{key.strip()}={v}"])[key.strip()] for v in values]
            for v in parsed:
                load_scene("dem-plow").with_values({key.strip(): v})
        except InputError as e:
            raise BadInput(f"--scan {item!r}: {e}") from None
        out.append((key.strip(), parsed))
    return out


def material_sets(items, tag) -> list[str]:
    """``--set material.KEY=VALUE`` strings, checked: material keys only, valid values, and a tag to name them."""
    from csplow.errors import InputError
    from csplow.scene import load_scene, parse_assignments

    if items and not tag:
        raise BadInput("--set needs --tag NAME: the outputs of a changed material must not replace the calibrated ones")
    if tag and not items:
        raise BadInput(f"--tag {tag!r} names a --set variant; give the material.KEY=VALUE it changes")
    if tag and not all(c.isalnum() or c in "-." for c in tag):
        raise BadInput(f"--tag {tag!r}: letters, digits, '-' and '.' only (it names files)")
    bad = [it for it in items if not it.startswith("material.")]
    if bad:
        raise BadInput(f"--set {bad[0]!r}: only material.* keys (the DEM's scene is fixed; its plate and bed are "
                       "taken from the DEM study)")
    try:
        load_scene("dem-plow").with_values(parse_assignments(items))
    except InputError as e:
        raise BadInput(f"--set: {e}") from None
    return list(items)


def scan_tag(fem_tag, key, value):
    """The scanned FEM study's tag, e.g. band-cycle-nonlocal_A-0.24."""
    text = format(value, "g") if isinstance(value, (int, float)) else str(value)
    return f"{fem_tag}-{key.split('.')[-1]}-{text}"


def run_fem(sets, phis, levels, quick, tag, jobs, checkpoints):
    argv = ["--scene", "dem-plow", "--laws", "nonlocal", "--top", "moving", "--tag", tag,
            "--phi0", *map(str, phis), "--levels", *map(str, levels), "--distance", "1.5" if quick else "6",
            "--probe-to", str(PROBE_TO),
            "--jobs", str(jobs), *sum((["--set", s] for s in sets), [])]
    if quick:
        argv.append("--quick")
    if checkpoints:
        argv += ["--checkpoints", str(checkpoints)]
    fem_mesh_convergence.main(argv)


def first_below(xs, s, level):
    """x where the speed s(x) first falls below ``level`` (linear between samples), as the DEM's
    csplow.dem.measure.flow_front takes its first slow bin; None if it never does.

    >>> first_below(np.array([0.0, 1.0, 2.0]), np.array([1.0, 0.8, 0.0]), 0.4)
    1.5
    """
    i = int(np.argmax(s < level))
    if not s[i] < level:
        return None
    if i == 0:
        return float(xs[0])
    return band._cross(xs, s, i - 1, level)  # the band-width measure's own interpolation


def fem_measures(run: dict, x_from: float) -> dict:
    """One FEM run's band as the DEM measures it, from the speed profile along z = −d/2 at the end of the run
    (the nonlocal band is steady: the per-step width's s.d. over x ≥ x_from, beside it, says how steady):
    w_x from where the lab speed first falls below 0.9 v to where it first falls below 0.1 v, and x_½ where
    it first falls below v/2. Also the convergence study's width normal to the band (the per-step mean
    over x ≥ x_from, relative to the wedge's speed U_in) and ⟨F⟩ over x ≥ x_from (the record's second
    half where it ends before x_from)."""
    x = np.asarray(run["x_d"], float)
    if x.size == 0:
        return {}
    if x[-1] <= x_from:
        x_from = 0.5 * x[-1]
    w = np.asarray([np.nan if v is None else v for v in run["w_steps"]], float)
    th = np.asarray(run["theta_deg"], float)
    n = min(w.size, x.size)
    keep = x[:n] >= x_from
    wk, thk = w[:n][keep], th[:n][keep]
    F = np.asarray(run["F"], float)[:n][keep]
    ok = np.isfinite(wk)
    x90 = x10 = x50 = None
    if run.get("profile"):
        xs, sp = np.asarray(run["profile"]["x_d"], float), np.asarray(run["profile"]["s"], float)
        x90, x50, x10 = (first_below(xs, sp, lv) for lv in (0.9, 0.5, 0.1))
    return {"phi0": run["phi0"], "h": run["h"], "complete": run.get("complete", False), "x_from_d": float(x_from),
            "band_width_x": None if None in (x90, x10) else x10 - x90, "x_half": x50,
            "band_width_x_steps_sd": float(np.std(wk[ok] / np.sin(np.radians(thk[ok])))) if ok.any() else None,
            "band_width_normal": float(np.mean(wk[ok])) if ok.any() else None,
            "measured_share": float(ok.mean()) if ok.size else 0.0,
            "theta_deg": float(np.mean(thk)) if thk.size else None,
            "F_mean": float(F.mean()) if F.size else None,
            "cpu_s": run.get("cpu_s"), "elements": run.get("elements")}


def compare(dem: dict, fem: dict, quick: bool) -> dict:
    """Each DEM bed beside the FEM at its φ0 on every level, with the FEM's convergence over the levels."""
    rows = []
    for bed in sorted(dem["rows"], key=lambda r: r["phi0"]):
        phi = round(bed["phi0"], 4)
        x_from = 0.0 if quick else bed["window_over_d"][0]
        measured = (fem_measures(r, x_from) for r in fem["runs"] if r["phi0"] == phi and r["law"] == "nonlocal")
        levels = sorted((m for m in measured if m), key=lambda m: -m["h"])  # a run failed at its first step: none
        conv = {k: fem_mesh_convergence.convergence(levels, k)
                for k in ("band_width_x", "band_width_normal", "x_half", "F_mean")}
        for c in conv.values():
            # an order below MIN_ORDER is no asymptotic range: its extrapolation would be a guess
            if c.get("extrapolated") is not None and not (c["orders"] and (c["orders"][-1] or 0) >= MIN_ORDER):
                c["extrapolated"] = None
        rows.append({"prep_friction": bed["prep_friction"], "phi0": bed["phi0"],
                     "phi0_minus_phi_c": bed["phi0_minus_phi_c"],
                     "dem": {"band_width_x": bed["band_width_over_d_mean"],
                             "band_width_x_sd": bed.get("band_width_over_d_sd"),
                             "x_half": bed["snapshot_front_half_over_d_mean"],
                             "F_mean": bed["mean_F_over_rho_g_W_d2"], "finished": bed.get("finished"),
                             "window_over_d": bed["window_over_d"]},
                     "fem": levels, "convergence": conv})
    out = {"quick": quick, "fem_study": fem["meta"].get("command"), "fem_partial": fem["meta"].get("partial"),
           "rows": rows}
    if len(rows) >= 2:
        loose, dense = rows[0], rows[-1]
        by_h = {m["h"]: m["band_width_x"] for m in dense["fem"]}
        out["loose_over_dense_width"] = {
            "dem": loose["dem"]["band_width_x"] / dense["dem"]["band_width_x"],
            "fem_by_level": [[m["h"], m["band_width_x"] / by_h[m["h"]]] for m in loose["fem"]
                             if by_h.get(m["h"]) and m["band_width_x"] is not None]}
    return out


def scan_rows(dem: dict, scan_list, fem_tag: str, level: float, quick: bool) -> list[dict]:
    """Each scanned value's FEM at each bed, measured as the prediction is (one level)."""
    rows = []
    for key, values in scan_list:
        for value in values:
            path = FIG / f"fem_mesh_convergence_dem-plow_{scan_tag(fem_tag, key, value)}{'_quick' if quick else ''}.json"
            if not path.exists():
                continue
            runs = json.loads(path.read_text())["runs"]
            for bed in sorted(dem["rows"], key=lambda r: r["phi0"]):
                x_from = 0.0 if quick else bed["window_over_d"][0]
                for r in runs:
                    if r["phi0"] == round(bed["phi0"], 4) and r["h"] == level:
                        rows.append({"key": key, "value": value, "phi0_minus_phi_c": bed["phi0_minus_phi_c"],
                                     **fem_measures(r, x_from)})
    return rows


def _f(v, fmt):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def markdown(doc) -> str:
    lines = [f"DEM against the nonlocal FEM on the band-cycle scene ({'quick' if doc['quick'] else 'full'}; FEM "
             f"study: `{doc['fem_study']}`{', still running' if doc['fem_partial'] else ''}). Lengths in plate "
             "depths d, ahead of the plate, at half depth; ⟨F⟩ in ρgWd² with ρ = φ0 ρ_s.", "",
             "| φ0 − φc | model | h/d | w_x (± s.d. in time) | w normal to the band | θ (°) | x_½ | ⟨F⟩ | CPU s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        d = r["dem"]
        lines.append(f"| {r['phi0_minus_phi_c']:+.4f} | DEM{'' if d['finished'] else ' (unfinished)'} | — "
                     f"| {_f(d['band_width_x'], '.3f')} ± {_f(d['band_width_x_sd'], '.3f')} | — | — "
                     f"| {_f(d['x_half'], '.3f')} | {_f(d['F_mean'], '.3f')} | — |")
        for m in r["fem"]:
            lines.append(f"| | FEM nonlocal | {m['h']:g} | {_f(m['band_width_x'], '.3f')} ± {_f(m['band_width_x_steps_sd'], '.3f')} "
                         f"| {_f(m['band_width_normal'], '.3f')} | {_f(m['theta_deg'], '.1f')} | {_f(m['x_half'], '.3f')} "
                         f"| {_f(m['F_mean'], '.3f')} | {_f(m['cpu_s'], '.0f')} |")
    lines += ["", "Convergence of the FEM's measures over the levels (coarse → fine): successive changes, observed "
              f"orders, and the Richardson limit where the last order is at least {MIN_ORDER:g}.", "",
              "| φ0 − φc | quantity | values | changes | orders | limit |", "|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        for k, c in r["convergence"].items():
            lines.append(f"| {r['phi0_minus_phi_c']:+.4f} | {k} | {', '.join(_f(v, '.4f') for v in c['q'])} "
                         f"| {', '.join(_f(v, '+.4f') for v in c['changes'])} "
                         f"| {', '.join(_f(v, '.2f') for v in c['orders'])} | {_f(c.get('extrapolated'), '.4f')} |")
    if doc.get("scans"):
        lines += ["", f"Scans (one value changed, h = {doc['scan_level']:g} d; a diagnostic, not the prediction):", "",
                  "| changed | φ0 − φc | w_x | w normal | θ (°) | x_½ | ⟨F⟩ |", "|---|---|---|---|---|---|---|"]
        for m in doc["scans"]:
            lines.append(f"| {m['key']} = {m['value']:g} | {m['phi0_minus_phi_c']:+.4f} | {_f(m['band_width_x'], '.3f')} "
                         f"| {_f(m['band_width_normal'], '.3f')} | {_f(m['theta_deg'], '.1f')} | {_f(m['x_half'], '.3f')} "
                         f"| {_f(m['F_mean'], '.3f')} |")
    if "loose_over_dense_width" in doc:
        q = doc["loose_over_dense_width"]
        fem = ", ".join(f"{r:.3f} (h = {h:g} d)" for h, r in q["fem_by_level"])
        lines += ["", f"Loosest over densest bed, w_x: DEM {q['dem']:.2f}; FEM {fem}."]
    return "\n".join(lines) + "\n"


def figure(doc, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = doc["rows"]
    dphi = np.array([r["phi0_minus_phi_c"] for r in rows])
    hs = sorted({m["h"] for r in rows for m in r["fem"]}, reverse=True)
    colors = plt.cm.viridis(np.linspace(0.15, 0.85, max(len(hs), 1)))
    fig, axes = plt.subplots(1, 3, figsize=(12.5, 3.8))
    for ax, key, label in zip(axes, ("band_width_x", "x_half", "F_mean"),
                              ("band width $w_x/d$ at half depth (0.9 → 0.1)", "band at half depth $x_{1/2}/d$",
                               r"$\langle F\rangle/\rho g W d^2$")):
        dem = np.array([np.nan if r["dem"][key] is None else r["dem"][key] for r in rows], float)
        err = np.array([r["dem"].get("band_width_x_sd") or 0.0 for r in rows]) if key == "band_width_x" else None
        # the DEM's s.d. is that of its snapshots in time; the FEM's steady band has none to speak of
        ax.errorbar(dphi, dem, yerr=err, fmt="ks", ms=6, capsize=3, label="DEM (32-grain plate)" if not doc["quick"]
                    else "DEM (8-grain plate)")
        for h, c in zip(hs, colors):
            y = [next((m[key] for m in r["fem"] if m["h"] == h), None) for r in rows]
            y = np.array([np.nan if v is None else v for v in y], float)
            ax.plot(dphi, y, "o-", color=c, ms=4, lw=1, label=f"FEM nonlocal, h = {h:g} d")
        for (k, v), mk in zip(sorted({(m["key"], m["value"]) for m in doc.get("scans", [])}), "v^<>dp"):
            pts = sorted((m["phi0_minus_phi_c"], m[key]) for m in doc["scans"] if (m["key"], m["value"]) == (k, v)
                         and m[key] is not None)
            if pts:
                ax.plot(*zip(*pts), mk + "--", color="0.45", ms=5, lw=0.8,
                        label=f"FEM, {k.split('.')[-1]} = {v:g} (h = {doc['scan_level']:g} d)")
        lim = np.array([r["convergence"][key].get("extrapolated", np.nan) or np.nan for r in rows], float)
        if np.isfinite(lim).any():
            ax.plot(dphi, lim, "*", color="tab:red", ms=10, label="FEM, Richardson limit")
        ax.axvline(0.0, color="0.6", lw=0.8, ls=":")
        ax.xaxis.set_major_locator(plt.MaxNLocator(5))
        ax.set_xlabel(r"$\phi_0-\phi_c$")
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle("The band across φc: DEM against the continuum with an internal length (same scene, nothing fitted)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the 8-grain plate, 2 levels, 6 steps (CI)")
    ap.add_argument("--reuse", action="store_true", help="read the stored FEM study, run nothing")
    ap.add_argument("--levels", type=float, nargs="+", default=None, help="FEM mesh levels h/d")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--dem", type=Path, nargs="+", default=None,
                    help="the DEM studies of one scene (default docs/figures/dem_band_cycle[_quick].json); "
                         "the first names the outputs")
    ap.add_argument("--checkpoints", type=Path, default=None, help="the FEM runs' checkpoint folder")
    ap.add_argument("--scan", action="append", default=[], metavar="KEY=V1,V2",
                    help="run the FEM again with KEY at each value, on --scan-level (a diagnostic; repeatable)")
    ap.add_argument("--scan-level", type=float, default=None, help="the scans' mesh level h/d (default: the finest)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="material.KEY=VALUE",
                    help="the continuum's material changed for every run (repeatable; needs --tag)")
    ap.add_argument("--tag", default="", help="the name of the --set variant in the outputs' names")
    a = ap.parse_args(argv)
    dem_paths = a.dem or [FIG / f"dem_band_cycle{'_quick' if a.quick else ''}.json"]
    try:
        if a.jobs < 1:
            raise BadInput(f"--jobs must be >= 1, got {a.jobs}")
        if a.levels is not None and not all(0 < h < 1 for h in a.levels):
            raise BadInput(f"--levels must lie in (0, 1) plate depths, got {a.levels}")
        dem = dem_studies(dem_paths)
        tag = "_".join(t for t in (variant_tag(dem_paths[0]), a.tag) if t)
        fem_tag = FEM_TAG + (f"-{tag.replace('_', '-')}" if tag else "")
        sets, phis = fem_settings(dem, a.quick)
        sets += material_sets(a.sets, a.tag)
        scan_list = scans(a.scan)
    except BadInput as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    levels = a.levels or (QUICK_LEVELS if a.quick else LEVELS)
    fem_json = FIG / f"fem_mesh_convergence_dem-plow_{fem_tag}{'_quick' if a.quick else ''}.json"
    scan_level = a.scan_level or min(levels)
    if not a.reuse:
        run_fem(sets, phis, levels, a.quick, fem_tag, a.jobs, a.checkpoints)
        for key, values in scan_list:
            for value in values:
                stag = scan_tag(fem_tag, key, value)  # its runs' checkpoints apart: the same (φ0, h), another scene
                run_fem(sets + [f"{key}={value!r}"], phis, [scan_level], a.quick, stag, a.jobs,
                        a.checkpoints and a.checkpoints / stag)
    if not fem_json.exists():
        print(f"error: no FEM study {fem_json.name} to reuse; run without --reuse first", file=sys.stderr)
        return 2
    doc = compare(dem, json.loads(fem_json.read_text()), a.quick)
    doc["scan_level"] = scan_level
    doc["scans"] = scan_rows(dem, scan_list, fem_tag, scan_level, a.quick)
    doc["dem_studies"] = [str(Path(p).resolve().relative_to(REPO)) if Path(p).resolve().is_relative_to(REPO)
                          else str(p) for p in dem_paths]
    stem = "band_width_dem_fem" + (f"_{tag}" if tag else "") + ("_quick" if a.quick else "")
    (FIG / f"{stem}.json").write_text(json.dumps(doc, indent=1, default=float))
    text = markdown(doc)
    (FIG / f"{stem}.md").write_text(text)
    figure(doc, FIG / f"{stem}.png")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
