"""The first solve's plate force under refinement: the mesh's share of the force, apart from the march.

fem_mesh_convergence.py measures the mean force of a whole drag, in which the mesh's error of each solve and
the φ transport's accumulate. The first step is one solve of the uniform bed (φ = φ0 everywhere, with the
implicit dilatancy over one ``fem.time_step``): its force, F0, carries the mesh's error of the spatial problem
alone, at the cost of one step. This runs that step on several levels and reads, besides F0, where along the
plate its load lies: the plate's load from the surface down to depth z,

    F(z) = Σ of the consistent reaction R over the plate's x-dofs above z (the vertex at z counted half),

linear between the vertices (the reaction of a P2 vertex dof is the traction weighted over its two edges, so
the half split is exact for a traction symmetric about it). F(−1) = F0: the force sums the same rows (the
toe's dof, whose support reaches the floor, is in neither; csplow.fem.problem). Observed orders (Richardson,
fem_mesh_convergence.observed_order) on successive triples of levels, for F0 and for each F(z): a load that
converges above a depth and not below it places the mesh's error.

    python validation/fem_first_solve.py [--quick] [--levels 0.1 0.07 0.05 0.035 0.025] [--phi0 0.58 0.61 0.63]
        [--laws filtered local] [--filter-length 0.05] [--time-step 0.0021875 [2e-05 ...]] [--set KEY=VALUE]
        [--settling N] [--tag NAME]
    python validation/fem_first_solve.py --compare TAG [TAG ...] [--tag NAME]   (stored studies side by side)

The scene is paper-bulk with the over-nonlocal studies' settings (``STUDY``: the 16-grain plate, ℓ = 0.05 d,
m = 2, local dilatancy, MUSCL, tolerance 5·10⁻⁴ with Anderson m = 5, 6 d of drag, which sizes the domain);
``--set`` changes any of them. Forces in ρgWd² (ρ = φ0 ρ_s), depths in d. Writes
docs/figures/fem_first_solve[_<tag>].{json,md,png} and [_<tag>]_settling.png, the initial state's force after each
held-pressure update (--quick: fem_first_solve_quick.*: h = 0.14 and 0.1 d, one φ0, seconds). F0 is the force once
that settling stops: on the geometric remainder (csplow.fem.plow.settling_remainder), up to 1000 updates (SETTLE);
``--settling N`` takes all N instead, to see whether they converge. A level costs one solve plus its settling: from
10 s (h = 0.1 d) to 5 min (h = 0.025 d) of one core at tolerance 5·10⁻⁴.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from csplow import load_scene
from csplow.errors import InputError, SimulationError
from csplow.scene import parse_assignments

from fem_mesh_convergence import LAWS, observed_order, scene_for  # beside this script

FIG = Path(__file__).resolve().parents[1] / "docs" / "figures"
STUDY = {"fem.filter_weight": 2.0, "fem.filter_dilatancy": "local", "plate.depth": 0.004096, "plate.speed": 0.009,
         "fem.tolerance": 5e-4, "fem.anderson": 5, "fem.max_iterations": 20000, "fem.transport": "muscl"}
# F0 is the held-pressure fixed point's: the initial state is settled until its geometric remainder is below the
# tolerance (csplow.fem.plow.settling_remainder), not cut at the march's 30 updates (1 % short at h = 0.1 d)
SETTLE = {"fem.initial_outer": 1000}
FILTER_KEYS = ("fem.filter_weight", "fem.filter_dilatancy")  # STUDY's, which only the filtered law takes
DISTANCE_D = 6.0  # the studies' drag, which sets the domain's length ahead of the plate
Z_CUTS = (-0.25, -0.5, -0.75, -0.9, -0.95, -1.0)  # depths (d) of the plate load F(z)
LEVELS = (0.1, 0.07, 0.05, 0.035, 0.025)
QUICK_LEVELS = (0.14, 0.1)
SWING_FROM = 20  # settling updates that reach the swing from the hydrostatic guess (docs/localisation.md)


def load_from_surface(z_dof, R, cuts=Z_CUTS):
    """F(z) at each of ``cuts``: the reaction of the plate's dofs above z, the vertex at z counted half, linear
    between vertices. ``z_dof``, ``R``: the plate's x-dofs and their reactions; sorted from the surface they run
    vertex (z = 0), midpoint, vertex, ... down to the tip, whose vertex (the toe) may be left out: the whole
    sum is then F(−1).

    A uniform traction t = 6 on two P2 edges of length 1/2 (vertex reactions t h/6 per edge, midpoints 2 t h/3):

    >>> z = np.array([0.0, -0.25, -0.5, -0.75, -1.0]); R = np.array([0.5, 2.0, 1.0, 2.0, 0.5])
    >>> [float(v) for v in load_from_surface(z, R, (-0.25, -0.5, -1.0))]
    [1.5, 3.0, 6.0]
    """
    o = np.argsort(-np.asarray(z_dof))
    z, R = np.asarray(z_dof, dtype=float)[o], np.asarray(R, dtype=float)[o]
    if abs(z[0]) > 1e-9:
        raise ValueError(f"the plate's dofs must start at the surface (z = 0), not at z = {z[0]:g}")
    csum = np.concatenate([[0.0], np.cumsum(R)])
    zv = list(z[0::2])
    Fv = [0.0] + [csum[k] + 0.5 * R[k] for k in range(2, len(z), 2)]  # the surface vertex's support is below it
    if len(z) % 2:  # the lowest dof is a vertex: its support lies above it
        Fv[-1] = csum[-1]
    else:  # the lowest is a midpoint, the toe left out below it
        zv.append(-1.0)
        Fv.append(csum[-1])
    return np.interp(-np.asarray(cuts, dtype=float), -np.asarray(zv), np.asarray(Fv))


def level_scene(phi0, h, law, ell, dt, overrides):
    """The scene of one level: STUDY's filter settings only for the filtered law."""
    if law != "filtered":
        overrides = {k: v for k, v in overrides.items() if k not in FILTER_KEYS}
    return scene_for("paper-bulk", phi0, h, law, ell, DISTANCE_D, dt, max_steps=1, overrides=SETTLE | overrides)


def first_solve(phi0, h, law, ell, dt, overrides):
    """One level: the first step's solve of the uniform bed; F0, F(z) at Z_CUTS, its iterations and cost."""
    from csplow.fem import run

    sc = level_scene(phi0, h, law, ell, dt, overrides)
    mat, plate = sc.material, sc.plate
    unit = mat.grain_density * sc.bed.gravity * plate.depth**2 * plate.width / sc.force_scale  # ρ_s g d² → ρgWd²
    got = {}

    def at_first(st):
        if st.n != 0:
            return
        pb, D, s = st.problem, st.problem.disc, st.state
        R = st.solver.reaction(s["u"], s["p"], s["q"], s["lam"], pb.body_force(st.phi))
        got.update(F0=st.info["F_x"] * unit, iterations=int(st.info.get("iterations", 0)),
                   load=(load_from_surface(D.ub.doflocs[1][pb.react_x], R[pb.react_x]) * unit).tolist(),
                   elements=int(pb.mesh.t.shape[1]), plate_dofs=int(pb.react_x.size))

    t0 = time.process_time()
    row = {"phi0": phi0, "h": h, "law": law, "filter_length": ell if law == "filtered" else 0.0, "dt": dt}
    try:
        res = run(sc, on_step=at_first)
        row.update(error=None, settle_updates=res.extra["initial_outer_updates"],
                   settle_remainder=res.extra["initial_remainder"],
                   settle_forces=[F / sc.force_scale for F in res.extra["initial_forces_N"]],
                   settle_pressure_residuals=res.extra["initial_pressure_residuals"])
    except (SimulationError, FloatingPointError, np.linalg.LinAlgError) as exc:
        row["error"] = f"{type(exc).__name__}: {exc}"
    row.update(got, cpu_s=time.process_time() - t0)
    return row


def orders(rows):
    """Per case (law, φ0, Δt): the levels' F0 and F(z), their changes, observed orders on successive triples."""
    out = []
    for key in sorted({(r["law"], r["phi0"], r["dt"]) for r in rows}):
        ok = sorted((r for r in rows if (r["law"], r["phi0"], r["dt"]) == key and r.get("F0") is not None),
                    key=lambda r: -r["h"])
        h = [r["h"] for r in ok]
        series = {"F0": [r["F0"] for r in ok]} | {f"F({z:g})": [r["load"][k] for r in ok] for k, z in enumerate(Z_CUTS)}
        conv = {}
        for name, q in series.items():
            conv[name] = {"q": q, "changes": np.diff(q).tolist(),
                          "orders": [observed_order(h[k:k + 3], q[k:k + 3]) for k in range(len(q) - 2)]}
        out.append({"law": key[0], "phi0": key[1], "dt": key[2], "h": h, "series": conv})
    return out


def _remainder(row):
    """The settling's relative remainder as stored ('—' for studies from before it was stored)."""
    v = row.get("settle_remainder", "—")
    return "—" if v == "—" else ("not settled" if v is None else f"{v:.1e}")


def swing(row, rise=SWING_FROM):
    """Over a settling record's updates after the first ``rise`` (those that take the force from the hydrostatic
    guess to its swing): min, max, peak to peak relative to the mean, mean, and the held-pressure residuals' range
    (None where the record predates them); None for records of ``2 rise`` updates or fewer.

    >>> r = {"settle_forces": [1.0] * 20 + [2.0, 3.0, 2.0, 1.0] * 6, "settle_pressure_residuals": [0.5] * 20 + [0.01, 0.02] * 12}
    >>> w = swing(r); (w["n"], w["min"], w["max"], w["mean"], w["peak_to_peak"], w["residual"])
    (44, 1.0, 3.0, 2.0, 1.0, (0.01, 0.02))
    """
    F = np.asarray(row.get("settle_forces") or [], dtype=float)
    if F.size <= 2 * rise:
        return None
    G, R = F[rise:], (row.get("settle_pressure_residuals") or [])[rise:]
    return {"n": int(F.size), "min": float(G.min()), "max": float(G.max()), "mean": float(G.mean()),
            "peak_to_peak": float((G.max() - G.min()) / G.mean()),
            "residual": (float(min(R)), float(max(R))) if len(R) else None}


def _order(p):
    return "—" if p is None else f"{p:.2f}"


def markdown(rows, conv, meta):
    L = [f"The first solve's plate force on {len(meta['levels'])} levels ({meta['mode']} mode, `{meta['command']}`): "
         "F0, the force of the first step (the uniform bed, one implicit dilatancy step of Δt), and the plate's load "
         "from the surface down to depth z, F(z) (F(−1) = F0). Forces in ρgWd², depths and "
         "h in d. Changes: finer level less coarser; orders: Richardson on successive triples (negative where the "
         "changes grow, — where they alternate in sign).", ""]
    for c in conv:
        L += [f"**{c['law']}, φ0 = {c['phi0']:g} (φ0 − φc = {c['phi0'] - meta['phi_c']:+.3f}), Δt = {c['dt']:g} d/v**", "",
              "| quantity | " + " | ".join(f"h = {h:g}" for h in c["h"]) + " | changes | orders |",
              "|---|" + "---|" * (len(c["h"]) + 2)]
        for name, s in c["series"].items():
            L.append(f"| {name} | " + " | ".join(f"{v:.4f}" for v in s["q"]) + " | "
                     + ", ".join(f"{d:+.4f}" for d in s["changes"]) + " | "
                     + ", ".join(_order(p) for p in s["orders"]) + " |")
        L.append("")
    L += ["| law | φ0 | Δt | h | elements | plate dofs | settling updates | remainder | iterations | CPU s | error |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["law"], r["phi0"], r["dt"], -r["h"])):
        L.append(f"| {r['law']} | {r['phi0']:g} | {r['dt']:g} | {r['h']:g} | {r.get('elements', '—')} | "
                 f"{r.get('plate_dofs', '—')} | {r.get('settle_updates', '—')} | {_remainder(r)} | "
                 f"{r.get('iterations', '—')} | {r['cpu_s']:.0f} | {r['error'] or ''} |")
    sw = [(r, w) for r in sorted(rows, key=lambda r: (r["law"], r["phi0"], r["dt"], -r["h"])) for w in (swing(r),) if w]
    if sw:
        L += ["", f"The settling's swing: the force over the updates after the first {SWING_FROM}, and the held-pressure "
              "residual ‖T(x) − x‖/‖T(x)‖ over them (csplow.fem.alg2.HeldPressure).", "",
              "| law | φ0 | Δt | h | updates | min – max | peak to peak | mean | held-pressure residual |",
              "|---|---|---|---|---|---|---|---|---|"]
        for r, w in sw:
            res = "—" if w["residual"] is None else f"{w['residual'][0]:.1e} – {w['residual'][1]:.1e}"
            L.append(f"| {r['law']} | {r['phi0']:g} | {r['dt']:g} | {r['h']:g} | {SWING_FROM + 1}–{w['n']} | "
                     f"{w['min']:.4f} – {w['max']:.4f} | {100 * w['peak_to_peak']:.2f} % | {w['mean']:.4f} | {res} |")
    return "\n".join(L) + "\n"


def _save(fig, path):
    """A figure to ``path`` at print resolution, its memory released."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def figure(conv, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10.0, 4.2))
    for c, col in zip(conv, plt.rcParams["axes.prop_cycle"].by_key()["color"] * 4):
        label = f"{c['law']}, φ0 = {c['phi0']:g}, Δt = {c['dt']:g}"
        q = np.array(c["series"]["F0"]["q"])
        a.plot(c["h"], q / q[-1], "o-", color=col, label=label)
        # the change of F(z) from the coarsest to the finest level, against depth: where the error lies
        dz = [c["series"][f"F({z:g})"]["q"][-1] - c["series"][f"F({z:g})"]["q"][0] for z in Z_CUTS]
        b.plot([0.0, *dz], [0.0, *Z_CUTS], "o-", color=col, label=label)
    a.set_xscale("log")
    a.set_xlabel("h / d")
    a.set_ylabel("F0 / F0 on the finest level")
    a.set_title("the first solve's force", fontsize=10)
    b.axvline(0.0, color="k", lw=0.6)
    b.set_xlabel("F(z), finest − coarsest level (ρgWd²)")
    b.set_ylabel("z / d (plate from the surface, 0, to its tip, −1)")
    b.set_title("where along the plate the levels differ", fontsize=10)
    for ax in (a, b):
        ax.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=7)
    _save(fig, path)


def settling_figure(rows, path):
    """The initial state's force after each held-pressure update, one line per level, one panel per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted({(r["law"], r["phi0"], r["dt"]) for r in rows})
    fig, axes = plt.subplots(1, len(keys), figsize=(5.0 * len(keys), 4.0), squeeze=False)
    for ax, key in zip(axes[0], keys):
        for r in sorted((r for r in rows if (r["law"], r["phi0"], r["dt"]) == key and r.get("settle_forces")),
                        key=lambda r: -r["h"]):
            F = r["settle_forces"]
            ax.plot(np.arange(1, len(F) + 1), F, ".-", ms=3, label=f"h = {r['h']:g} d")
        ax.set_xlabel("pressure update of the initial state")
        ax.set_ylabel("plate force (ρgWd²)")
        ax.set_title(f"{key[0]}, φ0 = {key[1]:g}, Δt = {key[2]:g}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)


def stored(tag):
    """The stored study fem_first_solve[_<tag>].json ('' for the default study)."""
    path = FIG / ("fem_first_solve" + (f"_{tag}" if tag else "") + ".json")
    if not path.is_file():
        raise InputError(f"--compare {tag or '(default)'}: no {path.name} in docs/figures; allowed: the tag of a "
                         "study run before (its --tag), '' for the default study")
    return json.loads(path.read_text())


def compare_markdown(studies):
    """One row per case (law, φ0, Δt) of each study: its F0 per level, changes and orders."""
    L = ["The first solve's force, studies side by side (`python validation/fem_first_solve.py --compare "
         + " ".join(t or "''" for t in studies) + "`): F0 in ρgWd² per level, the changes (finer less coarser) and "
         "the observed orders on successive triples (negative where the changes grow, — where they alternate in "
         "sign). Each study's scene changes (`--set`) are those of its command.", "",
         "| study (tag) | command's changes | φ0 | Δt (d/v) | h/d | F0 | changes | orders |", "|---|---|---|---|---|---|---|---|"]
    for tag, doc in studies.items():
        sets = " ".join(kv for kv in doc["meta"]["command"].split(" --set ")[1:]).split(" --tag")[0] or "—"
        for c in doc["convergence"]:
            f0 = c["series"]["F0"]
            L.append(f"| {tag or '(default)'} | {sets} | {c['phi0']:g} | {c['dt']:g} | "
                     + ", ".join(f"{h:g}" for h in c["h"]) + " | " + ", ".join(f"{v:.4f}" for v in f0["q"]) + " | "
                     + ", ".join(f"{d:+.4f}" for d in f0["changes"]) + " | "
                     + ", ".join(_order(p) for p in f0["orders"]) + " |")
    return "\n".join(L) + "\n"


def compare_figure(studies, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for tag, doc in studies.items():
        for c in doc["convergence"]:
            ax.plot(c["h"], c["series"]["F0"]["q"], "o-", label=f"{tag or '(default)'}, φ0 = {c['phi0']:g}")
    ax.set_xscale("log")
    ax.set_xlabel("h / d")
    ax.set_ylabel("F0 / ρgWd²")
    ax.set_title("the first solve's force on each level", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, path)


def write_whole(stem, writers):
    """Each file whole or not at all: written beside, then moved. ``writers``: (suffix, write(path))."""
    FIG.mkdir(parents=True, exist_ok=True)
    for suffix, write in writers:
        tmp = stem.with_name(stem.name + ".tmp" + suffix)  # a tag may hold dots: names are joined, not suffixed
        write(tmp)
        tmp.replace(stem.with_name(stem.name + suffix))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help=f"levels {QUICK_LEVELS}, one dense φ0 (CI; seconds)")
    ap.add_argument("--levels", type=float, nargs="+", default=None, help=f"h/d (default {LEVELS})")
    ap.add_argument("--phi0", type=float, nargs="+", default=None, help="default φc − 0.023, φc + 0.007, φc + 0.027")
    ap.add_argument("--laws", nargs="+", choices=LAWS, default=["filtered"], help="flow rules (default filtered)")
    ap.add_argument("--filter-length", type=float, default=0.05, help="ℓ in d for the filtered law (default 0.05)")
    ap.add_argument("--time-step", type=float, nargs="+", default=[0.0021875],
                    help="fem.time_step in d/v, one study per value (default 0.0021875, the transition's)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="scene value for every run, over STUDY's (repeatable; use with --tag)")
    ap.add_argument("--settling", type=int, default=None, metavar="N",
                    help="take every one of N pressure updates of the initial state (fem.initial_settling = 'all'): "
                         "does the settling converge? (use with --tag)")
    ap.add_argument("--tag", default="", help="suffix of the output names")
    ap.add_argument("--compare", nargs="+", default=None, metavar="TAG",
                    help="no runs: the stored studies of these tags ('' for the default) side by side, in "
                         "fem_first_solve_compare[_<tag>].{md,png}")
    a = ap.parse_args(argv)
    if a.compare is not None:
        try:
            studies = {t: stored(t) for t in a.compare}
        except InputError as exc:
            ap.error(str(exc))
        stem = FIG / ("fem_first_solve_compare" + (f"_{a.tag}" if a.tag else ""))
        text = compare_markdown(studies)
        write_whole(stem, ((".md", lambda p: p.write_text(text)), (".png", lambda p: compare_figure(studies, p))))
        print(text)
        return
    levels = sorted(a.levels or (QUICK_LEVELS if a.quick else LEVELS), reverse=True)
    if len(levels) < 2 or min(levels) <= 0 or max(levels) > 0.2:
        ap.error(f"--levels {levels}: at least two element sizes in (0, 0.2] d")
    if min(a.time_step) <= 0:
        ap.error(f"--time-step {a.time_step}: each must be > 0 (d/v)")
    if a.filter_length <= 0 and "filtered" in a.laws:
        ap.error(f"--filter-length {a.filter_length}: the filtered law needs ℓ > 0 (d)")
    if (a.overrides or a.settling) and not a.tag:
        ap.error("--set and --settling change the study; name the variant with --tag")
    if a.settling is not None and not 3 <= a.settling <= 1000:
        ap.error(f"--settling {a.settling}: an integer in [3, 1000] (updates)")
    settle = {"fem.initial_settling": "all", "fem.initial_outer": a.settling} if a.settling else {}
    try:
        overrides = STUDY | settle | parse_assignments(a.overrides)
        sc0 = load_scene("paper-bulk").with_values(overrides)
    except InputError as exc:
        ap.error(str(exc))
    phi_c = sc0.material.phi_c
    phis = a.phi0 or ([round(phi_c + 0.027, 4)] if a.quick else [round(phi_c + d, 4) for d in (-0.023, 0.007, 0.027)])
    if not all(0.4 < p < 0.7 for p in phis):
        ap.error(f"--phi0 {phis}: packing fractions in (0.4, 0.7)")
    cmd = "python validation/fem_first_solve.py" + (" --quick" if a.quick else "") + (
        f" --levels {' '.join(f'{h:g}' for h in a.levels)}" if a.levels else "") + (
        f" --phi0 {' '.join(f'{p:g}' for p in a.phi0)}" if a.phi0 else "") + (
        f" --laws {' '.join(a.laws)}" if a.laws != ["filtered"] else "") + (
        f" --filter-length {a.filter_length:g}" if a.filter_length != 0.05 else "") + (
        f" --time-step {' '.join(f'{t:g}' for t in a.time_step)}" if a.time_step != [0.0021875] else "") + "".join(
        f" --set {kv}" for kv in a.overrides) + (f" --settling {a.settling}" if a.settling else "") + (
        f" --tag {a.tag}" if a.tag else "")
    stem = FIG / ("fem_first_solve" + ("_quick" if a.quick else "") + (f"_{a.tag}" if a.tag else ""))
    cases = [(law, p, dt, h) for law in a.laws for p in phis for dt in a.time_step for h in levels]
    try:  # every case's scene checked before the first solve, so that a bad value costs nothing
        for law, p, dt, h in cases:
            level_scene(p, h, law, a.filter_length, dt, overrides)
    except InputError as exc:
        ap.error(str(exc))
    try:
        from tqdm import tqdm

        it = tqdm(cases, desc="first solves", unit="level", disable=None)
    except ImportError:  # pragma: no cover
        it = cases
    rows = [first_solve(p, h, law, a.filter_length, dt, overrides) for law, p, dt, h in it]
    conv = orders(rows)
    meta = {"mode": "quick" if a.quick else "default", "command": cmd, "levels": levels, "phi0": phis,
            "phi_c": phi_c, "laws": a.laws, "time_steps": a.time_step, "overrides": overrides,
            "distance_d": DISTANCE_D, "z_cuts": list(Z_CUTS), "cpu_s": sum(r["cpu_s"] for r in rows)}
    text = markdown(rows, conv, meta)
    write_whole(stem, ((".json", lambda p: p.write_text(json.dumps({"meta": meta, "runs": rows, "convergence": conv},
                                                                   indent=1, default=lambda o: None))),
                       (".md", lambda p: p.write_text(text)), (".png", lambda p: figure(conv, p)),
                       ("_settling.png", lambda p: settling_figure(rows, p))))
    print(text)
    failed = [r for r in rows if r["error"]]
    if failed:
        raise SystemExit(f"error: {len(failed)} level(s) failed: " + "; ".join(
            f"φ0 = {r['phi0']:g}, h = {r['h']:g}: {r['error']}" for r in failed))


if __name__ == "__main__":
    main()
