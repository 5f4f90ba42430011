"""Regenerate the FEM mesh series bit-identically and print/check their SHA-256 checksums.

    python meshes/make_meshes.py            # print the checksums
    python meshes/make_meshes.py --write    # also write meshes/<name>.npz (points p, triangles t)
    python meshes/make_meshes.py --check    # compare with meshes/checksums.txt (exit 1 on mismatch)

The meshes are pure functions of (h, grading, length, depth, tip_ratio) in csplow/fem/mesh.py.
"""

import hashlib
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from csplow.fem.mesh import plow_mesh_arrays  # noqa: E402

HERE = Path(__file__).resolve().parent
SERIES = {
    # name: (h, grading, length, depth, tip_ratio) in plate depths
    # the plow's default domain (moving top): 4.5 d x 1.5 d
    "plow_L4.5_h0.1": (0.1, 4.0, 4.5, 1.5, 8.0),
    "plow_L4.5_h0.07": (0.07, 4.0, 4.5, 1.5, 8.0),
    "plow_L4.5_h0.05": (0.05, 4.0, 4.5, 1.5, 8.0),
    # the fixed top's domain, 3 d x 1.5 d (the benchmark's series)
    "plow_h0.1": (0.1, 4.0, 3.0, 1.5, 8.0),
    "plow_h0.07": (0.07, 4.0, 3.0, 1.5, 8.0),
    "plow_h0.05": (0.05, 4.0, 3.0, 1.5, 8.0),
    "plow_h0.028": (0.028, 4.0, 3.0, 1.5, 8.0),
    "plow_h0.0125": (0.0125, 4.0, 3.0, 1.5, 8.0),
    "wall_h0.1": (0.1, 4.0, 3.0, 1.0, 8.0),
    "wall_h0.05": (0.05, 4.0, 3.0, 1.0, 8.0),
    "wall_h0.025": (0.025, 4.0, 3.0, 1.0, 8.0),
}


def checksum(p, t):
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(p, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(t, dtype="<i8").tobytes())
    return h.hexdigest()


def main(argv):
    lines = []
    for name, args in SERIES.items():
        p, t = plow_mesh_arrays(*args[:4], tip_ratio=args[4])
        lines.append(f"{name} {t.shape[1]} {checksum(p, t)}")
        if "--write" in argv:
            np.savez_compressed(HERE / f"{name}.npz", p=p, t=t)
    text = "\n".join(lines) + "\n"
    if "--check" in argv:
        ref = (HERE / "checksums.txt").read_text()
        if ref != text:
            print("mismatch:\n" + text)
            return 1
        print("all meshes regenerate bit-identically")
        return 0
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
