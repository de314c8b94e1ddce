"""The vineyard in PyBullet (DIRECT mode, CPU renderer): ground mesh, rows, landmarks, Husky.

The primitives of the :class:`~vinenav.sim.layout.Layout` are merged, per material and row, into
static triangle-mesh bodies (:mod:`vinenav.sim.meshes`) whose collision and visual shapes are the
same triangles (few bodies keep ``rayTestBatch`` fast); each body's material is kept in
:attr:`World.material_of` for the LiDAR's intensities. Textures are generated procedurally
(:mod:`vinenav.sim.textures`) into a temporary directory and loaded with ``loadTexture``. The
Husky (``pybullet_data/husky/husky.urdf``) is posed kinematically and is invisible to ray casts
(collision group 0).
"""

from __future__ import annotations

import tempfile
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from vinenav.sim import textures
from vinenav.sim.bullet import native_output_silenced, pybullet, pybullet_data
from vinenav.sim.layout import Layout
from vinenav.sim.meshes import Mesh, box_mesh, cylinder_mesh, merge
from vinenav.sim.terrain import Terrain

MATERIALS = ("none", "soil", "leaves", "bark", "wood", "tape", "wire", "robot")
MATERIAL_CODE = {name: code for code, name in enumerate(MATERIALS)}
TEXTURE_VARIANTS = {"soil": 6, "leaves": 4, "bark": 2, "wood": 2, "tape": 1}
TEXTURE_SIZE = {"soil": 512, "leaves": 512, "bark": 256, "wood": 256, "tape": 128}
TEXTURE_METRES = {"leaves": 1.5, "bark": 0.5, "wood": 0.6, "tape": 0.4}
PATCH_CELLS = 16
WIRE_RGBA = (0.55, 0.55, 0.55, 1.0)
HUSKY_URDF = "husky/husky.urdf"


@dataclass
class World:
    """A built vineyard in one PyBullet client.

    Attributes:
        client: the PyBullet physics client id.
        terrain: the ground heights the ground mesh was built from.
        layout: the placed primitives.
        material_of: body id → material code (index into :data:`MATERIALS`).
        husky: body id of the Husky model.
        wheel_joints: joint indices of front_left, front_right, rear_left, rear_right wheels.
    """

    client: int
    terrain: Terrain
    layout: Layout
    material_of: NDArray[np.int8]
    husky: int
    wheel_joints: tuple[int, int, int, int]

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)


def build_world(
    terrain: Terrain, layout: Layout, rng: np.random.Generator, textured: bool = True
) -> World:
    """Connect a DIRECT PyBullet client and build ground, primitives and the Husky in it.

    Without ``textured`` (no camera to see them) no texture is made: the geometry, and so every
    ray cast, is the same.
    """
    client = pybullet.connect(pybullet.DIRECT)
    materials: dict[int, str] = {}
    texture_ids: dict[str, list[int]] = {}
    if textured:
        with tempfile.TemporaryDirectory(prefix="vinenav_tex_") as tmp:
            texture_ids = _load_textures(client, Path(tmp), rng)
    for body in _ground_bodies(client, terrain, texture_ids.get("soil", []), rng):
        materials[body] = "soil"
    groups: dict[tuple[str, int], list[Mesh]] = defaultdict(list)
    for cyl in layout.cylinders:
        mesh = cylinder_mesh(cyl, TEXTURE_METRES.get(cyl.material, 1.0), rng)
        groups[(cyl.material, round(cyl.y / layout.row_spacing_m))].append(mesh)
    for box in layout.boxes:
        mesh = box_mesh(box, TEXTURE_METRES.get(box.material, 1.0), rng)
        groups[(box.material, round(box.center[1] / layout.row_spacing_m))].append(mesh)
    for (material, _), group in groups.items():
        pool = texture_ids.get(material)
        texture = None if pool is None else pool[int(rng.integers(len(pool)))]
        rgba = WIRE_RGBA if material == "wire" else (1.0, 1.0, 1.0, 1.0)
        materials[_mesh_body(client, merge(group), texture, rgba)] = material
    husky, wheels = _load_husky(client)
    materials[husky] = "robot"
    table = np.zeros(max(materials) + 1, dtype=np.int8)
    for body, material in materials.items():
        table[body] = MATERIAL_CODE[material]
    return World(client, terrain, layout, table, husky, wheels)


def _load_textures(client: int, folder: Path, rng: np.random.Generator) -> dict[str, list[int]]:
    ids: dict[str, list[int]] = {}
    for material, variants in TEXTURE_VARIANTS.items():
        make = textures.GENERATORS[material]
        ids[material] = []
        for k in range(variants):
            path = folder / f"{material}_{k}.png"
            image = make(rng, TEXTURE_SIZE[material])[..., ::-1]
            cv2.imwrite(str(path), image, [cv2.IMWRITE_PNG_COMPRESSION, 0])
            ids[material].append(pybullet.loadTexture(str(path), physicsClientId=client))
    return ids


def _mesh_body(
    client: int, mesh: Mesh, texture: int | None, rgba: tuple[float, float, float, float]
) -> int:
    """A static body whose collision and visual shapes are both ``mesh``."""
    vertices = mesh.vertices.tolist()
    indices = mesh.triangles.ravel().tolist()
    visual = pybullet.createVisualShape(
        pybullet.GEOM_MESH, vertices=vertices, indices=indices, uvs=mesh.uvs.tolist(),
        normals=mesh.normals.tolist(), rgbaColor=list(rgba), physicsClientId=client,
    )  # fmt: skip
    collision = pybullet.createCollisionShape(
        pybullet.GEOM_MESH, vertices=vertices, indices=indices,
        flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=client,
    )  # fmt: skip
    body = int(pybullet.createMultiBody(0, collision, visual, physicsClientId=client))
    if texture is not None:
        pybullet.changeVisualShape(body, -1, textureUniqueId=texture, physicsClientId=client)
    return body


def _ground_bodies(
    client: int, terrain: Terrain, soil_ids: list[int], rng: np.random.Generator
) -> list[int]:
    """Ground mesh in patches of PATCH_CELLS² cells, each with its own texture and UV turn."""
    ny, nx = terrain.shape
    normals = terrain.vertex_normals()
    bodies = []
    for iy0 in range(0, ny - 1, PATCH_CELLS):
        for ix0 in range(0, nx - 1, PATCH_CELLS):
            iy1, ix1 = min(iy0 + PATCH_CELLS, ny - 1), min(ix0 + PATCH_CELLS, nx - 1)
            py, px = np.mgrid[iy0 : iy1 + 1, ix0 : ix1 + 1]
            verts = np.stack(
                [terrain.x0_m + px * terrain.grid_m, terrain.y0_m + py * terrain.grid_m,
                 terrain.heights_m[py, px]], axis=-1,
            ).reshape(-1, 3)  # fmt: skip
            uv = np.stack([(px - ix0) / PATCH_CELLS, (py - iy0) / PATCH_CELLS], axis=-1)
            if uv.shape[0] == uv.shape[1]:
                uv = np.rot90(uv, int(rng.integers(4)), axes=(0, 1))
            cols = ix1 - ix0 + 1
            a = (np.arange(iy1 - iy0)[:, None] * cols + np.arange(ix1 - ix0)[None, :]).ravel()
            tris = np.stack([a, a + 1, a + cols + 1, a, a + cols + 1, a + cols], axis=1)
            mesh = Mesh(verts, normals[py, px].reshape(-1, 3), uv.reshape(-1, 2),
                        tris.reshape(-1, 3))  # fmt: skip
            texture = soil_ids[int(rng.integers(len(soil_ids)))] if soil_ids else None
            bodies.append(_mesh_body(client, mesh, texture, (1.0, 1.0, 1.0, 1.0)))
    return bodies


def _load_husky(client: int) -> tuple[int, tuple[int, int, int, int]]:
    path = str(Path(pybullet_data.getDataPath()) / HUSKY_URDF)
    with native_output_silenced():
        husky = pybullet.loadURDF(path, useFixedBase=True, physicsClientId=client)
    names = {}
    for j in range(pybullet.getNumJoints(husky, physicsClientId=client)):
        info = pybullet.getJointInfo(husky, j, physicsClientId=client)
        names[info[1].decode()] = j
    for link in range(-1, pybullet.getNumJoints(husky, physicsClientId=client)):
        pybullet.setCollisionFilterGroupMask(husky, link, 0, 0, physicsClientId=client)
    order = ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel")
    fl, fr, rl, rr = (names[n] for n in order)
    return husky, (fl, fr, rl, rr)


def pose_husky(
    world: World,
    T_map_base: NDArray[np.float64],
    quat_xyzw: NDArray[np.float64],
    wheel_angles_rad: NDArray[np.float64],
    base_height_m: float,
) -> None:
    """Place the Husky model: its root is base_footprint, ``base_height_m`` below base_link."""
    footprint = T_map_base[:3, 3] - base_height_m * T_map_base[:3, 2]
    pybullet.resetBasePositionAndOrientation(
        world.husky, footprint.tolist(), quat_xyzw.tolist(), physicsClientId=world.client
    )
    for joint, angle in zip(world.wheel_joints, wheel_angles_rad, strict=True):
        pybullet.resetJointState(world.husky, joint, float(angle), physicsClientId=world.client)
