"""The over-nonlocal filter's discretisation error: the length the discrete Helmholtz filter applies, per mesh level.

The over-nonlocal strength (``fem.filter_length`` ℓ, ``fem.filter_weight`` m) sees φ_law = m φ̄ + (1 − m) φ with
φ̄ = (1 − ℓ²∇²)⁻¹ φ. The plow's filter (csplow.fem.plow.HelmholtzFilter) takes the transport's P0 packing to
continuous P1, solves there, and returns element means, and each of the transfers smooths: the discrete filter
applies a length longer than ℓ. How much longer, on the plow's criss-cross meshes, decides whether the band's
width can follow ℓ on a level. Measured on a Neumann eigenmode cos(k_x x) cos(k_z z) of a square box (side
2π/10 d: two wavelengths of the mode along x at k = 20/d), from its exact cell averages (the data the P0 packing
holds): the filtered amplitude R, against the symbol 1/(1 + ℓ²k²), and the length it corresponds to,
ℓ_applied = √((1/R − 1)/k²). The modes are the over-nonlocal band's own scale, ℓk = 1 along x (where m = 2 turns
a mode's softening into strengthening, m/(1 + ℓ²k²) + 1 − m changing sign) and ℓk = 1.06 along the diagonal.
Orders are those of the amplitude error between successive levels. The band-width change the filter alone would
make, w ∝ ℓ_applied, is set beside the plow's measured one (docs/localisation.md "The filter's discretisation
error").

    python validation/fem_filter_resolution.py [--quick] [--length 0.05] [--levels 0.07 0.05 0.035 0.025 0.0125]

Writes docs/figures/fem_filter_resolution.{json,md,png} (--quick: fem_filter_resolution_quick.*, two levels).
Seconds of CPU.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from csplow.fem.mesh import rectangle_mesh
from csplow.fem.plow import HelmholtzFilter
from csplow.fem.verification import cell_averages, observed_orders

FIG = Path(__file__).resolve().parents[1] / "docs" / "figures"
ELL_REF = 0.05  # d: the over-nonlocal studies' ℓ, for which MODES and SIDE are given
SIDE = 2.0 * np.pi / 10.0  # d: the box, a whole number of half-wavelengths of each mode below
MODES = {"along x, ℓk = 1": (20.0, 0.0), "diagonal, ℓk = 1.06": (15.0, 15.0)}  # (k_x, k_z) in 1/d at ℓ = 0.05 d
LEVELS = (0.07, 0.05, 0.035, 0.025, 0.0125)
QUICK_LEVELS = (0.07, 0.05)


def applied(h, ell, kx, kz, side=SIDE):
    """The filtered amplitude R of the mode on the criss-cross mesh of spacing ≈ h, and the length it applies."""
    n = max(2, int(round(side / h)))
    mesh = rectangle_mesh(n, n, 0.0, side, 0.0, side)
    mode = cell_averages(mesh, lambda x, z: np.cos(kx * x) * np.cos(kz * z))
    bar, _ = HelmholtzFilter(mesh, ell)(mode)
    R = float(bar @ mode / (mode @ mode))
    k2 = kx**2 + kz**2
    return {"h": side / n, "h_level": h, "elements": mesh.t.shape[1], "ell_k": ell * np.sqrt(k2), "R": R,
            "symbol": 1.0 / (1.0 + ell**2 * k2), "applied_over_ell": float(np.sqrt((1.0 / R - 1.0) / k2) / ell)}


def study(levels, ell):
    out = {}
    for name, (kx, kz) in MODES.items():
        s = ELL_REF / ell  # the modes (and the box, to keep them Neumann modes) keep ℓk for another ℓ
        rows = [applied(h, ell, kx * s, kz * s, SIDE / s) for h in levels]
        orders = observed_orders([r["h"] for r in rows], [abs(r["R"] - r["symbol"]) for r in rows]).tolist()
        out[name] = {"rows": rows, "orders": orders}
    return out


def markdown(res, meta):
    names = list(res)
    L = [f"The over-nonlocal filter's discretisation error ({meta['mode']} mode, `{meta['command']}`): the length "
         f"the discrete filter applies, ℓ_applied/ℓ, at ℓ = {meta['ell']:g} d on the plow's criss-cross meshes "
         "(a Neumann mode of a box of side 2π/10 d × ℓ/0.05 d, from exact cell averages); in brackets the filtered amplitude's "
         "error against the symbol 1/(1 + ℓ²k²), and the order of that error between successive levels.", "",
         "| h/d | ℓ/h | " + " | ".join(f"ℓ_applied/ℓ, {n} (error)" for n in names) + " | " +
         " | ".join(f"order, {n}" for n in names) + " |",
         "|---|---|" + "---|" * (2 * len(names))]
    for i, h in enumerate(meta["levels"]):
        cells = [f"{res[n]['rows'][i]['applied_over_ell']:.4f} ({res[n]['rows'][i]['R'] - res[n]['rows'][i]['symbol']:+.2e})"
                 for n in names]
        orders = [f"{res[n]['orders'][i - 1]:.2f}" if i else "" for n in names]
        L.append(f"| {h:g} | {meta['ell'] / h:.2f} | " + " | ".join(cells) + " | " + " | ".join(orders) + " |")
    L += ["", "If the band's width followed the applied length alone (w ∝ ℓ_applied), one level to the next would "
          "change it by " + ", ".join(
              f"{100 * (b['applied_over_ell'] / a['applied_over_ell'] - 1):+.1f} % (h = {a['h_level']:g} → "
              f"{b['h_level']:g} d)" for a, b in zip(res[names[0]]['rows'], res[names[0]]['rows'][1:])) + "."]
    return "\n".join(L) + "\n"


def figure(res, meta, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    for (name, r), mk in zip(res.items(), "os"):
        lh = np.array([meta["ell"] / x["h"] for x in r["rows"]])
        ax.loglog(lh, [x["applied_over_ell"] - 1.0 for x in r["rows"]], mk + "-", label=name)
    lh = np.array([meta["ell"] / h for h in meta["levels"]])
    ref = res[list(res)[0]]["rows"][0]["applied_over_ell"] - 1.0
    ax.loglog(lh, ref * (lh / lh[0]) ** -2.0, "k:", label="slope −2")
    ax.set_xlabel("ℓ / h")
    ax.set_ylabel("ℓ_applied / ℓ − 1")
    ax.set_title(f"the discrete filter's length at ℓ = {meta['ell']:g} d, criss-cross mesh", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help=f"two levels {QUICK_LEVELS} (CI)")
    ap.add_argument("--length", type=float, default=0.05, help="ℓ in d (default 0.05, the over-nonlocal studies')")
    ap.add_argument("--levels", type=float, nargs="+", default=None, help=f"h/d (default {LEVELS})")
    a = ap.parse_args(argv)
    if a.length <= 0:
        ap.error(f"--length {a.length}: the filter length must be > 0 (d)")
    levels = sorted(a.levels or (QUICK_LEVELS if a.quick else LEVELS), reverse=True)
    side = SIDE * a.length / ELL_REF
    if len(levels) < 2 or min(levels) <= 0 or max(levels) > side / 4:
        ap.error(f"--levels {levels}: at least two, each in (0, {side / 4:.3f}] d (a quarter of the box)")
    t0 = time.process_time()
    res = study(levels, a.length)
    meta = {"mode": "quick" if a.quick else "default", "ell": a.length, "levels": levels,
            "command": "python validation/fem_filter_resolution.py" + (" --quick" if a.quick else "") + (
                f" --length {a.length:g}" if a.length != ELL_REF else "") + (
                " --levels " + " ".join(f"{h:g}" for h in levels) if a.levels else ""),
            "cpu_s": time.process_time() - t0}
    stem = FIG / ("fem_filter_resolution" + ("_quick" if a.quick else ""))
    text = markdown(res, meta)
    # each file whole or not at all: written beside, then moved
    for suffix, write in ((".json", lambda p: p.write_text(json.dumps({"meta": meta, "modes": res}, indent=1))),
                          (".md", lambda p: p.write_text(text)), (".png", lambda p: figure(res, meta, p))):
        tmp = stem.with_name(stem.name + ".tmp" + suffix)
        write(tmp)
        tmp.replace(stem.with_suffix(suffix))
    print(text)


if __name__ == "__main__":
    main()
