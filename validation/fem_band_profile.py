"""The flow across the band: the lab-frame speed along z = −d/2, averaged over the second half of the drag,
for runs of fem_mesh_convergence.py kept with ``--checkpoints``.

fem_mesh_convergence.py reduces the speed profile of every step to one number, the 90 %–10 % band width w. In a
dense bed that is the band. In the loose bed the speed falls in two steps, a main band, a block sliding at a
small fraction of the wedge's speed and a second, slower band (docs/localisation.md "The loose bed's flow
reaches past the probe line"), and w spans all three; a profile that converges under refinement says more than
a width that does. This reads the runs' field frames (fem_fields.xdmf, written every ``fem.output_interval`` of
travel) and draws, per run, the mean and the 10–90 % range over the frames of the second half of the lab speed
s = |u + v e_x| / v on the line, with the positions where the mean falls to 90, 50, 10 and 1 % of the wedge's
speed U_in, and the packing's mean over the wedge and over the zone the band crosses (REGIONS). Lengths in plate
depths d from the plate, speeds in v; d and v are the run's own (its checkpoint's
scene). The velocity is read at the mesh's vertices (its P2 values there) and interpolated linearly, so
on the coarsest levels the profile is the vertex interpolant's, not the P2 field's (the --quick test bounds
the difference on h = 0.14 d).

    python validation/fem_band_profile.py [--quick] --run LABEL=FOLDER [--run LABEL=FOLDER ...] --tag NAME
        [--from 0.5]

FOLDER: one run's output folder (fem_fields.xdmf and fem_checkpoint.npz; a study run with ``--checkpoints DIR``
keeps each in DIR/<law>-phi0-<phi0>-h-<h>). Writes docs/figures/fem_band_profile_<tag>.{csv,md,png} (--quick:
fem_band_profile_quick.*, from one short run on h = 0.14 d made here, whose last frame is compared with the
study's own P2 probe of the same step).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from csplow.errors import InputError
from csplow.fem.band import Z_LINE, band_width, resolved_front

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
LEVELS = (0.9, 0.5, 0.1, 0.01)  # fractions of U_in whose outermost crossings the table gives
# regions above the tip's depth (x from the plate, in d) whose area-weighted mean packing each frame gives: the wedge
# the plate pushes, and the zone ahead of it that the band crosses (where a loose bed compacts)
REGIONS = {"phi_wedge": (0.0, 1.0), "phi_band_zone": (1.0, 2.0)}
N_PROBE = 601


def run_meta(folder):
    """(d, v, the record's steps) of one run folder, from its checkpoint (csplow.fem.run's fem_checkpoint.npz)."""
    ck = Path(folder) / "fem_checkpoint.npz"
    if not (Path(folder) / "fem_fields.xdmf").is_file() or not ck.is_file():
        raise InputError(f"{folder}: no fem_fields.xdmf and fem_checkpoint.npz there; allowed: the output folder of "
                         "a run with field outputs and checkpoints (fem_mesh_convergence.py --checkpoints DIR keeps "
                         "each run in DIR/<law>-phi0-<phi0>-h-<h>)")
    info = json.loads(np.load(ck)["_info"].tobytes().decode())
    scene = json.loads(info["scene"])
    steps = ((info.get("on_step") or {}).get("on_step") or {}).get("steps") or []
    return float(scene["plate"]["depth"]), float(scene["plate"]["speed"]), steps


def frames(folder, d, v, z=Z_LINE, n=N_PROBE):
    """(x/d on the line, [(travel/d, s/v on the line, {region: mean φ}) per frame]) from a run's fem_fields.xdmf: the
    lab speed along z (in d) from the plate to the domain's end, linear between the vertices, and the packing's
    area-weighted mean over each of REGIONS (cells by their centroid).

    The fields are in the plate's frame (the bed streams past at −v e_x), in metres and m/s."""
    import meshio
    from matplotlib.tri import LinearTriInterpolator, Triangulation

    with meshio.xdmf.TimeSeriesReader(str(Path(folder) / "fem_fields.xdmf")) as reader:
        points, cells = reader.read_points_cells()
        k_tri = next(k for k, c in enumerate(cells) if c.type == "triangle")
        conn = cells[k_tri].data
        tri = Triangulation(points[:, 0] / d, points[:, 1] / d, conn)
        xs = np.linspace(0.0, points[:, 0].max() / d * (1.0 - 1e-9), n)
        c = points[conn, :2].mean(axis=1) / d
        a = points[conn, :2] / d
        area = 0.5 * np.abs((a[:, 1, 0] - a[:, 0, 0]) * (a[:, 2, 1] - a[:, 0, 1])
                            - (a[:, 2, 0] - a[:, 0, 0]) * (a[:, 1, 1] - a[:, 0, 1]))
        masks = {name: (c[:, 0] > x0) & (c[:, 0] < x1) & (c[:, 1] > -1.0) for name, (x0, x1) in REGIONS.items()}
        out = []
        for k in range(reader.num_steps):
            t, point_data, cell_data = reader.read_data(k)
            u = point_data["u"] / v
            s = np.hypot(LinearTriInterpolator(tri, u[:, 0] + 1.0)(xs, np.full(n, z)).filled(np.nan),
                         LinearTriInterpolator(tri, u[:, 1])(xs, np.full(n, z)).filled(np.nan))
            phi = cell_data["phi"][k_tri]
            out.append((float(t) * v / d, s, {name: float(np.sum(phi[m] * area[m]) / np.sum(area[m]))
                                              for name, m in masks.items()}))
    return xs, out


def crossings(xs, s):
    """The wedge's speed U_in and the horizontal 90–10 % width w_x (csplow.fem.band.band_width's) and the outermost
    x where s falls to each of LEVELS × U_in (NaN where it does not on the line).

    >>> xs = np.linspace(0.0, 2.0, 201)
    >>> c = crossings(xs, np.clip(1.5 - xs, 0.0, 1.0))
    >>> round(c["U_in"], 6), round(c["x_50"], 6), round(c["x_10"], 6)
    (1.0, 1.0, 1.4)
    """
    bw = band_width(xs, s, 90.0)
    U = bw["U_in"]
    out = {"U_in": U, "w_x": bw["w_x"]}
    for f in LEVELS:
        out[f"x_{round(100 * f):02d}"] = resolved_front(xs, s, f * U) if math.isfinite(U) else math.nan
    return out


def profile(label, folder, start=0.5):
    """One run's profile over the frames with travel >= ``start`` × the last frame's: mean, 10 and 90 %
    quantiles, the mean profile's crossings and 90–10 % width (horizontal, and normal to the band at the mean θ
    of the record's steps over the same travel)."""
    d, v, steps = run_meta(folder)
    xs, fr = frames(folder, d, v)
    last = fr[-1][0]
    keep = [s for x, s, _ in fr if x >= start * last - 1e-9]
    S = np.array(keep)
    mean = np.nanmean(S, axis=0)
    row = {"run": label, "folder": str(folder), "frames": len(keep), "travel_d": last, "from_d": start * last,
           **crossings(xs, mean)}
    lo, hi = np.nanquantile(S, 0.1, axis=0), np.nanquantile(S, 0.9, axis=0)
    row["spread"] = float(np.nanmean(hi - lo))
    for name in REGIONS:
        vals = [ph[name] for x, _, ph in fr if x >= start * last - 1e-9]
        row[name], row[name + "_std"] = float(np.mean(vals)), float(np.std(vals))
    # the record's steps are equal in travel, so the same share of them is the same travel
    thetas = [st["theta"] for st in steps[int(start * len(steps)):] if st.get("theta") is not None]
    row["theta_deg"] = float(np.mean(thetas)) if thetas else None
    row["w"] = row["w_x"] * math.sin(math.radians(row["theta_deg"])) if thetas else None
    return row, xs, mean, lo, hi, fr


def fmt(v, spec=".3f"):
    return "—" if v is None or not math.isfinite(v) else format(v, spec)


def write(tag, rows, curves, command, start):
    """docs/figures/fem_band_profile_<tag>.{csv,md,png,json}, each written aside and moved in place at the end."""
    FIG.mkdir(parents=True, exist_ok=True)
    base = FIG / f"fem_band_profile_{tag}"
    # names of their own, not with_suffix: a tag may hold a point (dtfix0.0021875)
    tmp = {ext: Path(f"{base}.{ext}.part") for ext in ("csv", "md", "png", "json")}
    tmp["json"].write_text(json.dumps({"command": command, "runs": rows}, indent=1))
    xs = curves[0][0]
    cols = [xs] + [c for _, m, lo, hi in curves for c in (m, lo, hi)]
    head = ["x_d"] + [f"{r['run']}_{q}" for r in rows for q in ("mean", "p10", "p90")]
    np.savetxt(tmp["csv"], np.column_stack(cols), delimiter=",", header=",".join(head), comments="", fmt="%.5g")
    lines = [f"The lab speed s/v along z = −d/2 (`{command}`), mean over each run's field frames from {start:g} of "
             "its travel; x in d from the plate; U_in the wedge's speed; x_NN the outermost x where the mean profile "
             "falls to NN % of U_in; w_x = x_10 − x_90 of the mean profile, w = w_x sin θ (θ the record's mean band "
             "angle over the same travel).", "",
             "The change: the mean profile's rms and largest difference from the run in the row above (in v), beside "
             "the frames' own spread (the mean over x of the 10–90 % range). φ̄: the packing's area-weighted mean above "
             "the tip's depth in the wedge (0 < x < 1 d) and in the zone the band crosses (1–2 d), mean ± standard "
             "deviation over the same frames.", "",
             "| run | frames | U_in | x_90 | x_50 | x_10 | x_01 | w_x | θ [°] | w | change rms, max | frames' spread "
             "| φ̄ wedge | φ̄ 1–2 d |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        change = f"{fmt(r['change_rms'])}, {fmt(r['change_max'])}" if "change_rms" in r else "—"
        lines.append(f"| {r['run']} | {r['frames']} | {fmt(r['U_in'])} | {fmt(r['x_90'])} | {fmt(r['x_50'])} | "
                     f"{fmt(r['x_10'])} | {fmt(r['x_01'])} | {fmt(r['w_x'])} | {fmt(r['theta_deg'], '.1f')} | "
                     f"{fmt(r['w'])} | {change} | {fmt(r['spread'])} | "
                     + " | ".join(f"{r[k]:.4f} ± {r[k + '_std']:.4f}" for k in REGIONS) + " |")
    tmp["md"].write_text("\n".join(lines) + "\n")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for (x, m, lo, hi), r in zip(curves, rows):
        for a in ax:
            line, = a.plot(x, m, lw=1.4, label=r["run"])
            a.fill_between(x, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
    ax[0].set_ylabel("lab speed s / v on z = −d/2")
    ax[1].set_yscale("log")
    ax[1].set_ylim(1e-3, 1.5)
    for a in ax:
        a.set_xlabel("x / d ahead of the plate")
        a.axhline(0.1 * rows[0]["U_in"], color="0.6", lw=0.6, ls=":")
        a.axhline(0.9 * rows[0]["U_in"], color="0.6", lw=0.6, ls=":")
    ax[0].legend(fontsize=8)
    ax[0].set_title(f"mean over the frames from {start:g} of the travel (band: 10–90 % of them)", fontsize=9)
    ax[1].set_title("the same, log scale: where the flow ends", fontsize=9)
    fig.tight_layout()
    fig.savefig(tmp["png"], dpi=150, format="png")
    plt.close(fig)
    for ext, p in tmp.items():
        p.replace(Path(f"{base}.{ext}"))
    return base


def quick_run(folder):
    """A short run of the study's plow on h = 0.14 d with frames and a checkpoint; its last step's P2 probe."""
    from csplow.fem import run
    from csplow.fem.band import speed_profile
    from fem_mesh_convergence import scene_for

    sc = scene_for("paper-bulk", 0.58, 0.14, "filtered", 0.05, 0.25, 0.025,
                   overrides={"plate.depth": 0.004096, "plate.speed": 0.009, "fem.filter_weight": 2.0,
                              "fem.filter_dilatancy": "local", "fem.output_interval": 0.125,
                              "fem.checkpoint_every": 0.125})
    last = {}

    def on_step(step):
        last["xs"], last["s"] = speed_profile(step.problem, step.state["u"], x_max=2.9)

    run(sc, out_dir=folder, on_step=on_step)
    return last["xs"], last["s"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one short run on h = 0.14 d, made here (about a minute)")
    ap.add_argument("--run", action="append", default=[], metavar="LABEL=FOLDER", help="a run's output folder, with a label")
    ap.add_argument("--tag", default=None, help="names the outputs fem_band_profile_<tag>.*")
    ap.add_argument("--from", dest="start", type=float, default=0.5,
                    help="the frames used start at this share of the travel (default 0.5, the second half)")
    a = ap.parse_args(argv)
    try:
        if not 0.0 <= a.start < 1.0:
            raise InputError(f"--from {a.start:g}: allowed is a share of the travel in [0, 1)")
        if a.quick and (a.run or a.tag):
            raise InputError("--quick makes its own run: allowed with it are no --run and no --tag")
        if not a.quick and (not a.run or not a.tag):
            raise InputError("give at least one --run LABEL=FOLDER and a --tag (or --quick)")
        runs = []
        for spec in a.run:
            label, sep, folder = spec.rpartition("=")  # a label may hold "=" (h=0.07), a folder not
            if not sep or not label or not folder:
                raise InputError(f"--run {spec!r}: allowed is LABEL=FOLDER")
            run_meta(folder)
            runs.append((label, Path(folder)))
        if len({lab for lab, _ in runs}) != len(runs):
            raise InputError("two --run with the same label: each label names one column of the csv")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    command = "python validation/fem_band_profile.py " + (
        "--quick" if a.quick else " ".join(f"--run {lab}={f}" for lab, f in runs) + f" --tag {a.tag}")
    with tempfile.TemporaryDirectory() as tmp:
        probe = None
        if a.quick:
            probe = quick_run(Path(tmp) / "quick")
            runs = [("h=0.14", Path(tmp) / "quick")]  # a temporary folder: the json names no path for it
        rows, curves = [], []
        for label, folder in runs:
            row, xs, mean, lo, hi, fr = profile(label, folder, a.start)
            if probe is not None:
                # the vertex interpolant against the study's P2 probe of the last step, on the common range
                row["folder"] = None
                xp, sp = probe
                row["last_frame_vs_p2_max"] = float(np.nanmax(np.abs(np.interp(xp, xs, fr[-1][1]) - sp)))
                row["last_frame_travel_d"] = fr[-1][0]
            if curves:  # the change from the run before (a level coarser, in a refinement series)
                dm = mean - np.interp(xs, curves[-1][0], curves[-1][1])
                row["change_rms"], row["change_max"] = float(np.sqrt(np.nanmean(dm ** 2))), float(np.nanmax(np.abs(dm)))
            rows.append(row)
            curves.append((xs, mean, lo, hi))
        base = write("quick" if a.quick else a.tag, rows, curves, command, a.start)
    for r in rows:
        print(f"{r['run']}: {r['frames']} frames, U_in {fmt(r['U_in'])}, x_90 {fmt(r['x_90'])}, x_10 {fmt(r['x_10'])}, "
              f"x_01 {fmt(r['x_01'])}, w {fmt(r['w'])} d")
    print(f"wrote {base}.{{csv,md,png,json}}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
