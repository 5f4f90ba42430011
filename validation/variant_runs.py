"""One plow run per variant of its scene values: the pieces fem_rate_terms.py and fem_xi_limit.py share.

A variant study runs the same plow (fem_mesh_convergence.one) with a few scene values changed, or takes
each run from the fem_mesh_convergence study json that holds it (``--reuse``, after checking that the
study ran it with this study's settings); it times the force events of each record (``events``) and writes
its json, table and figure under docs/figures (``write``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import time
from pathlib import Path

import numpy as np

from csplow import analysis

import parallel  # validation/parallel.py, beside this script
from fem_mesh_convergence import stored_study

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
NOT_USED = ("profile", "w_steps", "theta_deg", "eta_resolved_d")  # per-step fields of fem_mesh_convergence's rows


def events(row, drop):
    """The drops of at least ``drop`` over the whole record (csplow.analysis.force_drops), the longest
    interval without one (the quiet phase; ``quiet_open``: it runs to the end of the record, a lower bound),
    where the events resume after it, and their number, mean size and mean spacing from there on."""
    x, F = np.asarray(row["x_d"]), np.asarray(row["F"])
    xs, size = analysis.force_drops(x, F, drop)
    out = {"drops_x": xs.tolist(), "drops_size": size.tolist(), "n_drops": int(xs.size)}
    gaps = np.diff(np.concatenate((xs, [x[-1]]))) if xs.size else np.array([x[-1] - x[0]])
    k = int(np.argmax(gaps))
    out["quiet_from_d"] = float(xs[k]) if xs.size else float(x[0])
    out["quiet_d"] = float(gaps[k])
    out["quiet_open"] = bool(k == gaps.size - 1)
    after = xs[k + 1:] if xs.size else xs
    out["resume_d"] = float(after[0]) if after.size else None
    out["after_n"] = int(after.size)
    out["after_size"] = float(size[k + 1:].mean()) if after.size else None
    out["after_spacing_d"] = float(np.diff(after).mean()) if after.size >= 2 else None
    return out


class Refused(Exception):
    """A --reuse that cannot be taken: the json is missing, was run otherwise, or lacks the run (exit 2)."""


def reused(name, tag, want, select, what):
    """Variant ``name``'s run from fem_mesh_convergence_<tag>.json: its meta must hold ``want`` (key: value),
    ``select(row)`` picks the run; ``what`` names it in the message when none does."""
    path = FIG / f"fem_mesh_convergence_{tag}.json"
    if not path.exists():
        raise Refused(f"--reuse: {path.name} is missing; run the variant without --reuse")
    doc = json.loads(path.read_text())
    m = doc["meta"]
    got = {k: m.get(k) for k in want}
    if got != want:
        raise Refused(f"--reuse: {path.name} was run with {got}, this study needs {want}")
    rows = [r for r in doc["runs"] if r["complete"] and select(r)]
    if not rows:
        raise Refused(f"--reuse: {path.name} has no complete {what}")
    return {**rows[0], "variant": name, "reused_from": f"{path.name} ({m.get('command')})"}


def as_floats(overrides):
    """Scene overrides as fem_mesh_convergence's meta stores them (numbers as floats)."""
    return {k: float(x) if isinstance(x, (int, float)) else x for k, x in overrides.items()}


def run_all(run_variant, names, quick, jobs):
    """``run_variant(name, quick)`` for every name, ``jobs`` at once, in the order of ``names``."""
    rows = [r for _, r in parallel.completed(run_variant, [(n, quick) for n in names], jobs)]
    return sorted(rows, key=lambda r: names.index(r["variant"]))


def finish(rows, drop):
    """Drop the per-step fields, refuse a failed run (exit with its error), time each record's events."""
    rows = [{k: v for k, v in r.items() if k not in NOT_USED} for r in rows]
    for r in rows:
        if not r["complete"]:
            raise SystemExit(f"{r['variant']}: the run failed: {r['error']}")
        r["events"] = events(r, drop)
    return rows


def reuse_footer(rows):
    """The table's closing lines: which study json each reused run came from."""
    if not any("reused_from" in r for r in rows):
        return []
    return ["", "Runs taken from the fem_mesh_convergence studies (--reuse):", ""] + [
        f"- {r['variant']}: {r['reused_from']}" for r in rows if "reused_from" in r]


def records_figure(rows, label, drop, step, figsize, room):
    """A two-panel figure whose left panel is ``force_records`` (x axis widened by ``room`` for the labels);
    returns (plt, fig, right axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=figsize, gridspec_kw={"width_ratios": [2.2, 1]})
    force_records(ax[0], rows, label, drop, step)
    ax[0].set_xlim(right=max(np.asarray(r["x_d"])[-1] for r in rows) * room)
    return plt, fig, ax[1]


def force_records(a, rows, label, drop, step):
    """Panel: each record's F − ⟨F⟩, offset by ``step`` per run, its drops marked and ``label(row)`` beside it."""
    for k, r in enumerate(rows):
        x, F = np.asarray(r["x_d"]), np.asarray(r["F"])
        off = -step * k
        a.plot(x, F - F.mean() + off, color=f"C{k % 10}", lw=1.0)
        e = r["events"]
        a.plot(e["drops_x"], np.interp(e["drops_x"], x, F) - F.mean() + off, "v", color=f"C{k % 10}", ms=4)
        a.text(x[-1] + 0.1, off, label(r), fontsize=7, va="center")
    a.set_yticks([])
    a.set_xlabel("plate travel x / d")
    a.set_ylabel(f"F_x − ⟨F_x⟩, offset by {step:g} ρgWd² per run")
    a.set_title(f"(a) force records (▼: drops ≥ {drop:g} ρgWd²)")


def write(stem, meta, rows, markdown, figure, with_figure=True):
    """The study's json, its table (``markdown(rows, meta)``, printed) and figure (``figure(rows, meta, path)``)."""
    FIG.mkdir(parents=True, exist_ok=True)
    (FIG / f"{stem}.json").write_text(json.dumps({"meta": meta, "runs": rows}, indent=1, default=lambda o: None))
    md = markdown(rows, meta)
    (FIG / f"{stem}.md").write_text(md)
    print(md)
    if with_figure:
        figure(rows, meta, FIG / f"{stem}.png")


def main(script, doc, quick_help, variants, quick_names, run_variant, reused_run, markdown, figure, drop,
         extra_meta=None, annotate=None, argv=None, default_names=None):
    """The command line every variant study has: ``[--quick] [--variants ...] [--jobs N] [--reuse] [--replot]``.

    ``script``: the study's file name (its outputs are docs/figures/<stem>[_quick].*); ``quick_names``:
    the variants of --quick (``default_names``: of a plain run; all of ``variants`` if None); ``run_variant(name, quick)`` runs one, ``reused_run(name)`` takes it from its
    fem_mesh_convergence json; ``extra_meta(args)``: the study's own settings for its meta; ``annotate(rows,
    meta, args)``: what the study adds to the timed rows before they are written."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help=quick_help)
    ap.add_argument("--variants", nargs="+", choices=tuple(variants), default=None)
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, one thread each (default 1)")
    ap.add_argument("--reuse", action="store_true", help="take the runs from the fem_mesh_convergence study jsons")
    ap.add_argument("--replot", action="store_true", help="table and figure again from the stored json")
    a = ap.parse_args(argv)
    if a.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {a.jobs}")
    if a.quick and a.reuse:
        ap.error("--reuse takes the full runs; it does not go with --quick")
    stem = Path(script).stem + ("_quick" if a.quick else "")
    if a.replot:
        old = stored_study(ap, stem)
        write(stem, old["meta"], old["runs"], markdown, figure)
        return
    names = a.variants or (quick_names if a.quick else list(default_names or variants))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    cmd = f"python validation/{Path(script).name}" + (" --quick" if a.quick else "") + (
        f" --variants {' '.join(names)}" if a.variants else "") + (" --reuse" if a.reuse else "")
    meta = {"mode": "quick" if a.quick else "default", "command": cmd, **(extra_meta(a) if extra_meta else {}),
            "drop": drop, "commit": commit, "started_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())}
    if a.reuse:
        try:
            rows = [reused_run(n) for n in names]
        except Refused as exc:  # bad input, like a bad option: exit 2, nothing written
            ap.error(str(exc))
    else:
        rows = run_all(run_variant, names, a.quick, a.jobs)
    rows = finish(rows, drop)
    if annotate is not None:
        annotate(rows, meta, a)
    write(stem, meta, rows, markdown, figure)
