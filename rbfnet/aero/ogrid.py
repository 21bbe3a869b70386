"""A structured O-grid around a symmetric NACA 4-digit airfoil, written as an OpenFOAM polyMesh.

The mesh of the OpenFOAM levels (:mod:`rbfnet.aero.openfoam`): one cell thick in z (``empty``
front and back, a 2-D case), ``n_around`` cells around the airfoil and ``n_radial`` outwards to a
circle of ``radius`` chords about mid-chord. Lengths are in chords here and scaled to metres when
written. Why not blockMesh: its transfinite O-grid skews the near-wall cells (non-orthogonality
81 deg in the project's probe); here grid lines leave the wall along its normal and blend into
radial lines from mid-chord further out, which keeps the worst face near 60 deg.

Geometry: the closed-trailing-edge NACA 00tt thickness law (last coefficient -0.1036, so the
surface ends at x = c). Surface points are spaced by arc length with clustering at both ends,
``s = L (u - a sin(2 pi u) / (2 pi))``, u uniform, a = ``clustering``. Radial spacing grows
geometrically from ``first_cell`` so that the layers reach ``radius``.

Point and cell numbering (i around, counter-clockwise from the trailing edge over the upper
surface; j outwards; k = 0, 1 the two z planes)::

    point (i, j, k) = k (n_radial + 1) n_around + j n_around + (i mod n_around)
    cell  (i, j)    = j n_around + (i mod n_around)

Patches: ``wall`` (the airfoil, j = 0), ``farfield`` (j = n_radial), ``frontAndBack`` (empty).
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = ["OGrid", "surface", "grid_points", "polymesh", "write_polymesh", "quality"]


@dataclass(frozen=True)
class OGrid:
    """O-grid parameters (lengths in chords).

    Args:
        n_around: cells around the airfoil (even).
        n_radial: cells from the wall to the far field.
        first_cell: wall-normal height of the first cell (chords); 2e-4 gives y+ of order 30 at
            Re = 6e6 (wall functions), and resolves the trailing edge for the inviscid level.
        radius: far-field radius about mid-chord (chords).
        thickness: t/c of the NACA 00tt section.
        span: z thickness of the one-cell slab (chords).
        clustering: end clustering of the surface points, 0 (uniform arc length) ... <1.
    """

    n_around: int = 200
    n_radial: int = 90
    first_cell: float = 2e-4
    radius: float = 20.0
    thickness: float = 0.12
    span: float = 0.1
    clustering: float = 0.72

    def __post_init__(self):
        if self.n_around < 8 or self.n_around % 2:
            raise ValueError(f"OGrid: n_around must be an even number >= 8, got {self.n_around}")
        if self.n_radial < 2:
            raise ValueError(f"OGrid: n_radial must be >= 2, got {self.n_radial}")
        if not 0 < self.first_cell * self.n_radial < self.radius:
            raise ValueError(
                f"OGrid: first_cell {self.first_cell} x {self.n_radial} cells cannot reach radius {self.radius}"
            )
        if not 0 <= self.clustering < 1:
            raise ValueError(f"OGrid: clustering must lie in [0, 1), got {self.clustering}")

    @property
    def cells(self) -> int:
        return self.n_around * self.n_radial

    def key(self) -> dict:
        """What identifies the mesh (for result caches)."""
        return {"kind": "ogrid", **asdict(self)}


def _half_thickness(x: np.ndarray, t: float) -> np.ndarray:
    """NACA 00tt half thickness with a closed trailing edge (x, y in chords)."""
    return 5.0 * t * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)


def surface(grid: OGrid) -> np.ndarray:
    """(n_around, 2) surface points (chords), counter-clockwise from the trailing edge (1, 0)."""
    half = grid.n_around // 2
    beta = np.linspace(0.0, math.pi, 4001)
    xd = 0.5 * (1.0 - np.cos(beta))  # dense LE -> TE, clustered at both ends
    yd = _half_thickness(xd, grid.thickness)
    sd = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(xd), np.diff(yd)))])
    u = np.linspace(0.0, 1.0, half + 1)
    s = sd[-1] * (u - grid.clustering * np.sin(2 * math.pi * u) / (2 * math.pi))
    xu, yu = np.interp(s, sd, xd), np.interp(s, sd, yd)  # upper surface, LE (u = 0) to TE (u = 1)
    # TE -> upper -> LE -> lower (TE again is point 0): half + half points
    x = np.concatenate([xu[::-1], xu[1:-1]])
    y = np.concatenate([yu[::-1], -yu[1:-1]])
    return np.stack([x, y], axis=1)


def _growth(h1: float, n: int, length: float) -> float:
    """Ratio r with h1 (r^n - 1) / (r - 1) = length (bisection; r > 1)."""
    lo, hi = 1.0 + 1e-12, 2.0
    while h1 * (hi**n - 1) / (hi - 1) < length:
        hi *= 1.5
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if h1 * (mid**n - 1) / (mid - 1) < length else (lo, mid)
    return 0.5 * (lo + hi)


def _smooth_periodic(angle: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing (sigma in points) of an unwrapped angle around a closed curve.

    The angle turns by 2 pi once around; that linear trend is taken out, the periodic rest is
    convolved, and the trend is put back."""
    if sigma < 0.3:
        return angle
    n = len(angle)
    trend = (angle[-1] - angle[0] + (angle[1] - angle[0])) * np.arange(n) / n
    rest = angle - trend
    k = np.arange(-int(4 * sigma) - 1, int(4 * sigma) + 2)
    w = np.exp(-0.5 * (k / sigma) ** 2)
    w /= w.sum()
    idx = (np.arange(n)[:, None] + k[None, :]) % n  # (n, taps), periodic
    return (rest[idx] * w).sum(axis=1) + trend


def grid_points(grid: OGrid) -> np.ndarray:
    """(n_radial + 1, n_around, 2) grid points (chords); row 0 is the surface.

    Each layer steps out along a direction that blends the (smoothed) wall normal into the radial
    direction from mid-chord over the first 1.5 chords; the smoothing widens with distance so
    that the normals' jump at the sharp trailing edge spreads over many cells.
    """
    P = surface(grid)
    n, N = grid.n_radial, grid.n_around
    r = _growth(grid.first_cell, n, grid.radius - 0.5)
    d = np.concatenate([[0.0], grid.first_cell * np.cumsum(r ** np.arange(n))])  # (n + 1,) wall distance
    tangent = np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0)
    normal = np.unwrap(np.arctan2(-tangent[:, 0], tangent[:, 1]))  # outward (CCW curve)
    centre = np.array([0.5, 0.0])
    radial = np.unwrap(np.arctan2(P[:, 1] - centre[1], P[:, 0] - centre[0]))
    radial += 2 * math.pi * np.round((normal.mean() - radial.mean()) / (2 * math.pi))
    pts = np.empty((n + 1, N, 2))
    pts[0] = P
    blend_length = 1.5
    for j in range(n):
        dm = 0.5 * (d[j] + d[j + 1])
        b = min(dm / blend_length, 1.0)
        sigma = 1.0 + 40.0 * math.sqrt(b)
        b = b * b * (3 - 2 * b)  # smoothstep
        psi = (1 - b) * _smooth_periodic(normal, sigma) + b * radial
        pts[j + 1] = pts[j] + (d[j + 1] - d[j]) * np.stack([np.cos(psi), np.sin(psi)], axis=1)
    return pts


def polymesh(grid: OGrid, chord_m: float = 1.0) -> dict:
    """The polyMesh arrays: points (P, 3) m, faces (F, 4), owner (F,), neighbour (F_internal,),
    patches [(name, type, start, count)], all in OpenFOAM's order (internal faces sorted by owner
    then neighbour; each face's normal points out of its owner)."""
    N, n = grid.n_around, grid.n_radial
    xy = grid_points(grid).reshape(-1, 2) * chord_m
    n2 = xy.shape[0]  # points per plane
    span = grid.span * chord_m
    points = np.concatenate([np.c_[xy, np.zeros(n2)], np.c_[xy, np.full(n2, span)]])
    i, j = np.meshgrid(np.arange(N), np.arange(n), indexing="xy")  # (n, N) cell indices
    i, j = i.ravel(), j.ravel()

    def pid(ii, jj, kk):
        return kk * n2 + jj * N + (ii % N)

    def cid(ii, jj):
        return jj * N + (ii % N)

    corners = np.stack([pid(i, j, 0), pid(i + 1, j, 0), pid(i + 1, j + 1, 0), pid(i, j + 1, 0)], axis=1)
    centres = np.concatenate([points[corners].mean(axis=1)[:, :2], np.full((len(i), 1), span / 2)], axis=1)

    def oriented(faces, owner, towards):
        """Flip faces whose normal does not point from the owner's centre towards ``towards``."""
        q = points[faces]
        nrm = np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])
        flip = np.einsum("ij,ij->i", nrm, towards - centres[owner]) < 0
        faces = faces.copy()
        faces[flip] = faces[flip][:, ::-1]
        return faces

    # internal: faces on radial lines i (cells (i-1, j) | (i, j)) and on rings j (cells (i, j-1) | (i, j))
    a, b = cid(i - 1, j), cid(i, j)
    own_r, nb_r = np.minimum(a, b), np.maximum(a, b)
    f_r = np.stack([pid(i, j, 0), pid(i, j + 1, 0), pid(i, j + 1, 1), pid(i, j, 1)], axis=1)
    ring = j >= 1
    own_c, nb_c = cid(i[ring], j[ring] - 1), cid(i[ring], j[ring])
    ii, jj = i[ring], j[ring]
    f_c = np.stack([pid(ii, jj, 0), pid(ii + 1, jj, 0), pid(ii + 1, jj, 1), pid(ii, jj, 1)], axis=1)
    own = np.concatenate([own_r, own_c])
    nb = np.concatenate([nb_r, nb_c])
    faces = oriented(np.concatenate([f_r, f_c]), own, centres[nb])
    order = np.lexsort((nb, own))
    faces, own, nb = faces[order], own[order], nb[order]
    patches, all_faces, all_owner = [], [faces], [own]
    start = len(faces)

    def add(name, kind, f, o):
        nonlocal start
        fc = points[f].mean(axis=1)
        all_faces.append(oriented(f, o, 2 * fc - centres[o]))  # outwards: away from the owner
        all_owner.append(o)
        patches.append((name, kind, start, len(f)))
        start += len(f)

    i0 = np.arange(N)
    add(
        "wall",
        "wall",
        np.stack([pid(i0, 0, 0), pid(i0 + 1, 0, 0), pid(i0 + 1, 0, 1), pid(i0, 0, 1)], axis=1),
        cid(i0, 0),
    )
    add(
        "farfield",
        "patch",
        np.stack([pid(i0, n, 0), pid(i0 + 1, n, 0), pid(i0 + 1, n, 1), pid(i0, n, 1)], axis=1),
        cid(i0, n - 1),
    )
    fb = np.concatenate([corners, corners + n2])  # k = 0 then k = 1 planes
    add("frontAndBack", "empty", fb, np.concatenate([cid(i, j), cid(i, j)]))
    return {
        "points": points,
        "faces": np.concatenate(all_faces),
        "owner": np.concatenate(all_owner),
        "neighbour": nb,
        "patches": patches,
    }


def _header(cls: str, obj: str, note: str = "") -> str:
    return (
        'FoamFile\n{\n    version 2.0;\n    format ascii;\n    class %s;\n    location "constant/polyMesh";\n'
        "    object %s;\n%s}\n" % (cls, obj, f'    note "{note}";\n' if note else "")
    )


def write_polymesh(grid: OGrid, case_dir: str | os.PathLike, chord_m: float = 1.0) -> dict:
    """Write ``case_dir/constant/polyMesh`` (points, faces, owner, neighbour, boundary); returns
    :func:`quality` of the mesh."""
    m = polymesh(grid, chord_m)
    out = Path(case_dir) / "constant" / "polyMesh"
    out.mkdir(parents=True, exist_ok=True)
    n_cells = grid.cells
    note = f"nPoints:{len(m['points'])} nCells:{n_cells} nFaces:{len(m['faces'])} nInternalFaces:{len(m['neighbour'])}"

    def labels(name, arr):
        body = "\n".join(map(str, arr.tolist()))
        (out / name).write_text(_header("labelList", name, note) + f"{len(arr)}\n(\n{body}\n)\n")

    pts = "\n".join(f"({x:.12g} {y:.12g} {z:.12g})" for x, y, z in m["points"].tolist())
    (out / "points").write_text(_header("vectorField", "points") + f"{len(m['points'])}\n(\n{pts}\n)\n")
    fcs = "\n".join("4(%d %d %d %d)" % tuple(f) for f in m["faces"].tolist())
    (out / "faces").write_text(_header("faceList", "faces") + f"{len(m['faces'])}\n(\n{fcs}\n)\n")
    labels("owner", m["owner"])
    labels("neighbour", m["neighbour"])
    lines = [f"{len(m['patches'])}\n("]
    for name, kind, start, count in m["patches"]:
        group = "        inGroups 1(wall);\n" if kind == "wall" else ""
        lines.append(
            f"    {name}\n    {{\n        type {kind};\n{group}        nFaces {count};\n        startFace {start};\n    }}"
        )
    lines.append(")")
    (out / "boundary").write_text(_header("polyBoundaryMesh", "boundary") + "\n".join(lines) + "\n")
    return quality(m, n_cells)


def quality(mesh: dict, n_cells: int) -> dict:
    """Cell volumes (must be > 0), closure of every cell (sum of its outward face area vectors,
    relative to its surface), and the face non-orthogonality (deg) of internal faces."""
    pts, faces, own, nb = mesh["points"], mesh["faces"], mesh["owner"], mesh["neighbour"]
    q = pts[faces]
    area = 0.5 * (np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]) + np.cross(q[:, 2] - q[:, 0], q[:, 3] - q[:, 0]))
    fc = q.mean(axis=1)
    # volume by the divergence theorem: V = 1/3 sum over faces of (x_f . S_f), owner +, neighbour -
    flux = np.einsum("ij,ij->i", fc, area) / 3.0
    vol = np.bincount(own, flux, n_cells) - np.bincount(nb, flux[: len(nb)], n_cells)
    closure = np.zeros((n_cells, 3))
    for d in range(3):
        closure[:, d] = np.bincount(own, area[:, d], n_cells) - np.bincount(nb, area[: len(nb), d], n_cells)
    surf = np.bincount(own, np.linalg.norm(area, axis=1), n_cells) + np.bincount(
        nb, np.linalg.norm(area[: len(nb)], axis=1), n_cells
    )
    centre = np.zeros((n_cells, 3))
    for d in range(3):  # volume-weighted centres are not needed for the angle: face-averaged ones do
        centre[:, d] = np.bincount(own, fc[:, d], n_cells) + np.bincount(nb, fc[: len(nb), d], n_cells)
    count = np.bincount(own, minlength=n_cells) + np.bincount(nb, minlength=n_cells)
    centre /= count[:, None]
    dvec = centre[nb] - centre[own[: len(nb)]]
    s = area[: len(nb)]
    cosang = np.einsum("ij,ij->i", dvec, s) / (np.linalg.norm(dvec, axis=1) * np.linalg.norm(s, axis=1))
    nonortho = np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))
    return {
        "cells": int(n_cells),
        "min_volume": float(vol.min()),
        "max_open": float((np.linalg.norm(closure, axis=1) / surf).max()),
        "max_non_orthogonality_deg": float(nonortho.max()),
        "mean_non_orthogonality_deg": float(nonortho.mean()),
    }
