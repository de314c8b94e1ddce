"""Triangle meshes of the layout's primitives, merged per body, with texture coordinates.

PyBullet ray casts cost grow with the number of bodies, so each group of primitives (one material
of one row) becomes one static triangle mesh used for both collision and rendering: the LiDAR hits
exactly the triangles the camera draws. Each face gets its own random window of the texture,
sized by the face's metres over the texture's physical size, so neighbouring faces never show
the same tile. Vertices in the world frame (metres); triangles counter-clockwise seen from outside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.sim.layout import Box, Cylinder

Array = NDArray[np.float64]
CYLINDER_SIDES = 16
# the six faces of a box: (normal axis, sign, tangent axis u, tangent axis v)
_FACES = ((0, 1, 1, 2), (0, -1, 1, 2), (1, 1, 0, 2), (1, -1, 0, 2), (2, 1, 0, 1), (2, -1, 0, 1))


@dataclass(frozen=True, eq=False)
class Mesh:
    """Vertices (N, 3) m, unit normals (N, 3), texture coordinates (N, 2), triangles (M, 3)."""

    vertices: Array
    normals: Array
    uvs: Array
    triangles: NDArray[np.int64]


def _window(rng: np.random.Generator, extent: Array) -> Array:
    """A random UV origin so that a window of ``extent`` (in texture units) fits when it can."""
    room = np.clip(1.0 - extent, 0.0, None)
    return np.asarray(rng.uniform(0.0, 1.0, 2) * room)


def box_mesh(box: Box, texture_size_m: float, rng: np.random.Generator) -> Mesh:
    """Six quads of an axis-aligned box."""
    center, half = np.asarray(box.center), np.asarray(box.half_extents)
    verts: list[Array] = []
    normals: list[Array] = []
    uvs: list[Array] = []
    tris: list[list[int]] = []
    for axis, sign, ua, va in _FACES:
        n = np.zeros(3)
        n[axis] = sign
        du, dv = np.zeros(3), np.zeros(3)
        du[ua], dv[va] = half[ua], half[va]
        if np.dot(np.cross(du, dv), n) < 0:
            du = -du
        base = center + n * half[axis]
        corners = [base - du - dv, base + du - dv, base + du + dv, base - du + dv]
        extent = np.array([2.0 * half[ua], 2.0 * half[va]]) / texture_size_m
        origin = _window(rng, extent)
        k = len(verts)
        verts += corners
        normals += [n] * 4
        du_uv, dv_uv = np.array([extent[0], 0.0]), np.array([0.0, extent[1]])
        uvs += [origin, origin + du_uv, origin + extent, origin + dv_uv]
        tris += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
    return Mesh(np.array(verts), np.array(normals), np.array(uvs), np.array(tris))


def cylinder_mesh(cyl: Cylinder, texture_size_m: float, rng: np.random.Generator) -> Mesh:
    """A :data:`CYLINDER_SIDES`-sided prism with a top cap (its base is in the ground)."""
    n = CYLINDER_SIDES
    angles = np.linspace(0.0, 2.0 * np.pi, n + 1)
    ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(n + 1)])
    axis = np.array([cyl.x, cyl.y, cyl.z])
    bottom = axis + cyl.radius * ring
    up = np.array([0.0, 0.0, cyl.height])
    top = bottom + up
    circumference = 2.0 * np.pi * cyl.radius / texture_size_m
    origin = _window(rng, np.array([circumference, cyl.height / texture_size_m]))
    u = origin[0] + circumference * angles / (2.0 * np.pi)
    uv_bottom = np.column_stack([u, np.full(n + 1, origin[1])])
    uv_top = np.column_stack([u, np.full(n + 1, origin[1] + cyl.height / texture_size_m)])
    i = np.arange(n)
    side = np.concatenate(
        [np.column_stack([i, i + 1, n + 1 + i + 1]), np.column_stack([i, n + 1 + i + 1, n + 1 + i])]
    )
    centre_top = 2 * (n + 1)
    cap = np.column_stack([np.full(n, centre_top), n + 1 + i, n + 1 + i + 1])
    verts = np.vstack([bottom, top, axis + up])
    normals = np.vstack([ring, ring, [[0.0, 0.0, 1.0]]])
    uvs = np.vstack([uv_bottom, uv_top, [uv_top[0]]])
    return Mesh(verts, normals, uvs, np.vstack([side, cap]).astype(np.int64))


def merge(meshes: list[Mesh]) -> Mesh:
    """One mesh holding all of ``meshes``."""
    offsets = np.cumsum([0] + [m.vertices.shape[0] for m in meshes[:-1]])
    return Mesh(
        np.vstack([m.vertices for m in meshes]),
        np.vstack([m.normals for m in meshes]),
        np.vstack([m.uvs for m in meshes]),
        np.vstack([m.triangles + k for m, k in zip(meshes, offsets, strict=True)]),
    )
