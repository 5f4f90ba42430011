"""The command line: a thin layer over the Python API.

Exit codes: 0 success; 2 bad input (scene, option, data file) or a run stopped because its numbers
could not be trusted — one line on stderr, no traceback; 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import __version__
from .errors import CsplowError, InputError


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, like every other bad input
        raise InputError(f"{self.prog}: {message} (see '{self.prog} --help')")


CHECKPOINTS = {"dem": "dem_checkpoint.npz", "fem": "fem_checkpoint.npz"}  # the models that resume


def _out_dir(requested: str | None, scene, model: str, resume: bool = False) -> Path:
    if requested is None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        out = Path("runs") / f"{scene.name}-{model}-{stamp}"
        k = 1
        while out.exists():
            k += 1
            out = Path("runs") / f"{scene.name}-{model}-{stamp}-{k}"
        return out
    out = Path(requested)
    if resume:
        name = CHECKPOINTS[model]
        if not (out / name).is_file():
            raise InputError(f"--resume: {requested} holds no {name}; resume a {model.upper()} run in the folder it "
                             "wrote (a FEM run checkpoints with --set fem.checkpoint_every=D)")
        return out
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError(f"--out {requested}: exists and is not an empty folder; choose a new folder")
    return out


def _cmd_run(args) -> int:
    from .runner import model_module, run
    from .scene import load_scene

    scene = load_scene(args.scene)
    if args.set:
        scene = scene.with_overrides(args.set)
    if args.model:
        scene = scene.with_values({"model": args.model})
    if args.resume:
        if scene.model not in CHECKPOINTS:
            raise InputError(f"--resume: only the {' and '.join(CHECKPOINTS)} models checkpoint their runs, "
                             f"not {scene.model!r}")
        if not args.out:
            raise InputError("--resume needs --out DIR, the folder of the interrupted run")
        scene = scene.with_values({f"{scene.model}.resume": True})
    model_module(scene.model)  # an unavailable model is refused before anything is written
    out = _out_dir(args.out, scene, scene.model, args.resume)
    result = run(scene, out_dir=out, progress=None if not args.quiet else False)
    s = result.summary
    print(f"{scene.name} ({scene.model}): mean F_D = {s['mean_force_N']:.4g} N, {_sigma_text(s)}, "
          f"delta_L = {_delta_L_text(s)}, cpu {s['cpu_seconds']:.3g} s -> {out}")
    return 0


def _sigma_text(s) -> str:
    halves, se = s.get("sigma_F_halves_N"), s.get("sigma_F_standard_error_N")
    return (f"sigma_F = {s['sigma_F_N']:.3g}" + (f" +- {se:.2g}" if se is not None else "") + " N"
            + (f" (halves {halves[0]:.3g}, {halves[1]:.3g})" if halves else ""))


def _delta_L_text(s) -> str:
    dL, se = s["delta_L_m"], s.get("delta_L_standard_error_m")
    return "none" if dL is None else f"{dL:.4g}" + (f" +- {se:.2g}" if se is not None else "") + " m"


def _cmd_analyze(args) -> int:
    from . import analysis, output

    rec = output.read_forces(args.forces)
    summary = analysis.analyze_record(rec, args.depth, args.width, args.speed, args.depth_loose,
                                      args.bulk_density, hysteresis=args.hysteresis, smooth=args.smooth)
    summary = {"model": "record", "source": str(args.forces), "version": __version__, **summary}
    out = Path(args.out) if args.out else Path(args.forces).with_name(Path(args.forces).stem + "-analysis")
    if out.exists() and any(out.iterdir()):
        raise InputError(f"--out {out}: exists and is not empty; choose a new folder")
    output.write_analysis(out, rec, summary, args.depth, Path(args.forces).name)
    print(f"mean F_D = {summary['mean_force_N']:.4g} N, {_sigma_text(summary)}, "
          f"delta_L = {_delta_L_text(summary)} -> {out}")
    return 0


def _cmd_calibrate(args) -> int:
    from .dem.shear_cell import calibrate
    from .scene import load_scene

    scene = load_scene(args.scene)
    if args.set:
        scene = scene.with_overrides(args.set)
    out = Path(args.out)
    if out.exists():
        raise InputError(f"--out {args.out}: exists; choose a new file for the [material] block")
    if not out.parent.is_dir():
        raise InputError(f"--out {args.out}: folder {out.parent} does not exist")
    tmp = out.with_name(f".{out.name}.tmp")
    res = calibrate(scene, out=tmp, quick=args.quick, pressure=args.pressure, progress=sys.stderr.isatty())
    tmp.replace(out)
    for key, value in res["material"].items():
        print(f"{key} = {value!r}")
    print(f"-> {out}")
    return 0


def _cmd_scenes(args) -> int:
    from .scene import load_scene, reference_markdown, shipped_scenes

    if args.keys:
        sys.stdout.write(reference_markdown())
        return 0
    for name in sorted(shipped_scenes()):
        s = load_scene(name)
        print(f"{name:16s} model={s.model:6s} d={s.plate.depth:g} m  phi0={s.material.phi0:g}  {s.title}")
    return 0


def _cmd_show(args) -> int:
    from .scene import load_scene

    scene = load_scene(args.scene)
    if args.set:
        scene = scene.with_overrides(args.set)
    sys.stdout.write(scene.to_toml())
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="csplow", description="Plate drag through granular media: wedge model, continuum FEM and 2D DEM "
                "reading one scene and feeding one analysis (Gravish, Umbanhowar & Goldman, PRL 2010).")
    p.add_argument("--version", action="version", version=f"csplow {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run a scene and write forces.csv, summary.json and figures",
                       description="Run a shipped scene (see 'csplow scenes') or a scene file, then apply the "
                       "paper's analysis. Writes forces.csv, summary.json, force.png and theta_force.png (plus "
                       "the model's fields) into --out.")
    r.add_argument("scene", help="shipped scene name or path to a .toml scene file")
    r.add_argument("--model", choices=("wedge", "fem", "dem"), help="override the scene's model")
    r.add_argument("--out", help="output folder (new or empty; default: runs/SCENE-MODEL-TIME)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", default=[],
                   help="override a scene value, e.g. --set material.phi0=0.61 (repeatable)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--resume", action="store_true",
                   help="continue an interrupted DEM or FEM run from the checkpoint in --out (bit-identical "
                        "record; a FEM run with a longer drag.distance extends a finished one)")
    r.set_defaults(func=_cmd_run)

    c = sub.add_parser("calibrate", help="measure the DEM material's mu(I), phi_eq(I), phi_c and K in a shear cell",
                       description="Simple shear at controlled pressure with the scene's [dem] contact law; "
                       "writes the calibrated [material] block (continuum convention, with uncertainties in "
                       "comments) for a continuum scene, so that FEM vs DEM is a prediction, not a fit.")
    c.add_argument("scene", help="a scene with a [dem] section (e.g. dem-plow)")
    c.add_argument("--out", required=True, help="new TOML file for the [material] block")
    c.add_argument("--quick", action="store_true", help="3 inertial numbers, a small cell (minutes)")
    c.add_argument("--pressure", type=float, default=20.0, help="cell pressure in rho_s g d_g (default 20)")
    c.add_argument("--set", action="append", metavar="KEY=VALUE", default=[])
    c.set_defaults(func=_cmd_calibrate)

    a = sub.add_parser("analyze", help="apply the paper's analysis to any force record (CSV)",
                       description="Analyse a force record with columns t_s,x_m,F_x_N (F_z_N, theta_deg, eta_m "
                       "optional), e.g. a lab's load-cell data: F_D, sigma_F, delta_L, stationary fraction.")
    a.add_argument("forces", help="CSV file with header t_s,x_m,F_x_N[,F_z_N,theta_deg,eta_m]")
    a.add_argument("--depth", type=float, required=True, help="plate depth d (m)")
    a.add_argument("--width", type=float, help="plate width W (m), for forces over rho g W d^2")
    a.add_argument("--bulk-density", type=float, help="bulk density rho (kg/m^3), for forces over rho g W d^2")
    a.add_argument("--speed", type=float, help="plate speed (m/s); default: from the record")
    a.add_argument("--depth-loose", type=float, help="loose-pack depth d_LP (m) for the (d_LP/d)^2 correction")
    a.add_argument("--hysteresis", type=float, default=0.0,
                   help="zero-crossing hysteresis in N (0: the paper's plain definition)")
    a.add_argument("--smooth", type=float, default=0.0, metavar="WINDOW",
                   help="analyse F_D's running mean over WINDOW m of plate travel (0: none, the paper's "
                   "definitions), for records that rattle at the grain scale")
    a.add_argument("--out", help="output folder (default: FORCES-analysis beside the file)")
    a.set_defaults(func=_cmd_analyze)

    s = sub.add_parser("scenes", help="list the shipped scenes (--keys: every scene key, as Markdown)")
    s.add_argument("--keys", action="store_true", help="print the reference of every scene key instead")
    s.set_defaults(func=_cmd_scenes)

    sh = sub.add_parser("show", help="print a scene with all defaults filled in, as TOML")
    sh.add_argument("scene")
    sh.add_argument("--set", action="append", metavar="KEY=VALUE", default=[])
    sh.set_defaults(func=_cmd_show)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except CsplowError as exc:
        print(f"csplow: {exc}" if not str(exc).startswith("csplow") else str(exc), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("csplow: interrupted; files already written are complete", file=sys.stderr)
        return 130
