"""Reproducible meshes: criss-cross triangulations of graded tensor grids (pure numpy, bit-identical).

Coordinates are in plate depths d, the plate on x = 0 from z = -1 (tip) to z = 0 (surface), the
material ahead of it at 0 < x < L, -H < z < 0. Each grid cell is split into four triangles by its
centre ("union jack"), so no diagonal direction is preferred by the mesh -- shear bands at any angle
cross the same kind of element pattern.
"""

from __future__ import annotations

import numpy as np


# how far ahead of the plate the mesh keeps its finest spacing h (d): the passive wedge and its band (fem.fine_length)
FINE_LENGTH = 1.8


def graded_nodes(a: float, b: float, h: float, fine: tuple[float, float], grading: float) -> np.ndarray:
    """1D nodes on [a, b]: spacing h inside ``fine`` = (f0, f1), growing by 1.25 per cell outside,
    capped at grading * h. Deterministic float arithmetic (bit-identical on every machine)."""
    f0, f1 = max(a, fine[0]), min(b, fine[1])
    n = max(1, int(np.ceil((f1 - f0) / h - 1e-9)))
    core = list(np.linspace(f0, f1, n + 1))
    hmax = grading * h

    def grow(start, end, direction):
        pts, x, dx = [], start, h
        while (end - x) * direction > 1e-12:
            dx = min(dx * 1.25, hmax)
            x = x + direction * dx
            if (end - x) * direction < 0.5 * dx:
                x = end
            pts.append(x)
        return pts

    left = grow(f0, a, -1.0)[::-1] if f0 > a else []
    right = grow(f1, b, 1.0) if f1 < b else []
    return np.array(left + core + right, dtype=float)


def tip_graded(nodes: np.ndarray, centre: float, h: float, ratio: float) -> np.ndarray:
    """Replace the nodes within ``reach`` of ``centre`` by a geometric series from spacing h/ratio at
    the centre to h (factor 1.3 per cell), keeping the other nodes: local refinement towards the
    plate tip, where the velocity jumps and the band starts."""
    if ratio <= 1.0:
        return nodes
    sizes = [h / ratio]
    while sizes[-1] * 1.3 < h:
        sizes.append(sizes[-1] * 1.3)
    offs = np.cumsum(sizes)
    reach = offs[-1]
    lo, hi = nodes.min(), nodes.max()
    keep = nodes[np.abs(nodes - centre) > reach + 0.5 * h]
    new = [centre]
    new += [centre + o for o in offs if centre + o < hi - 1e-12]
    new += [centre - o for o in offs if centre - o > lo + 1e-12]
    out = np.unique(np.concatenate([keep, np.array(new)]))
    return out


def criss_cross(xs: np.ndarray, zs: np.ndarray):
    """Points (2, N) and triangles (3, 4 nx nz) of the union-jack split of the tensor grid xs × zs."""
    nx, nz = len(xs) - 1, len(zs) - 1
    X, Z = np.meshgrid(xs, zs, indexing="ij")
    corners = np.vstack([X.ravel(), Z.ravel()])
    cx = 0.5 * (xs[:-1] + xs[1:])
    cz = 0.5 * (zs[:-1] + zs[1:])
    CX, CZ = np.meshgrid(cx, cz, indexing="ij")
    centres = np.vstack([CX.ravel(), CZ.ravel()])
    p = np.hstack([corners, centres])
    i, j = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
    i, j = i.ravel(), j.ravel()
    v00 = i * (nz + 1) + j
    v10 = (i + 1) * (nz + 1) + j
    v11 = (i + 1) * (nz + 1) + j + 1
    v01 = i * (nz + 1) + j + 1
    c = corners.shape[1] + i * nz + j
    t = np.hstack([
        np.vstack([v00, v10, c]), np.vstack([v10, v11, c]),
        np.vstack([v11, v01, c]), np.vstack([v01, v00, c]),
    ])
    return p, t


def plow_grid(h: float, grading: float, length: float, depth: float, tip: float = 1.0, tip_ratio: float = 8.0,
              fine_length: float = FINE_LENGTH):
    """The grid lines (xs, zs) of the plow mesh (see :func:`plow_mesh_arrays`); the moving top
    (:mod:`csplow.fem.surface`) moves the nodes of each column x = xs[i] vertically."""
    xs = graded_nodes(0.0, length, h, (0.0, fine_length), grading)
    zlo = -depth
    fine_lo = max(zlo, -1.2 * tip)
    zs = graded_nodes(zlo, 0.0, h, (fine_lo, 0.0), grading)
    if not np.any(np.abs(zs + tip) < 1e-12) and depth > tip:
        zs = np.sort(np.append(zs[np.abs(zs + tip) > 0.3 * h], -tip))
    xs = tip_graded(xs, 0.0, h, tip_ratio)
    zs = tip_graded(zs, -tip, h, tip_ratio)
    return xs, zs


def plow_mesh_arrays(h: float, grading: float, length: float, depth: float, tip: float = 1.0,
                     tip_ratio: float = 8.0, fine_length: float = FINE_LENGTH):
    """Points and triangles of the plow domain [0, length] × [-depth, 0] (units of d).

    Fine (spacing h) over the passive wedge and its band, 0 <= x <= fine_length (1.8 by default),
    -min(depth, 1.2) <= z <= 0; the tip depth z = -tip is always a grid line.
    """
    return criss_cross(*plow_grid(h, grading, length, depth, tip, tip_ratio, fine_length))


def plow_mesh(h: float, grading: float = 4.0, length: float = 3.0, depth: float = 1.5, tip: float = 1.0,
              tip_ratio: float = 8.0, fine_length: float = FINE_LENGTH):
    """A scikit-fem ``MeshTri`` of the plow domain (see :func:`plow_mesh_arrays`)."""
    from skfem import MeshTri

    p, t = plow_mesh_arrays(h, grading, length, depth, tip, tip_ratio, fine_length)
    return MeshTri(p, t)


def rectangle_mesh(nx: int, nz: int, x0=0.0, x1=1.0, z0=0.0, z1=1.0):
    """A uniform criss-cross ``MeshTri`` of a rectangle (verification problems)."""
    from skfem import MeshTri

    p, t = criss_cross(np.linspace(x0, x1, nx + 1), np.linspace(z0, z1, nz + 1))
    return MeshTri(p, t)
