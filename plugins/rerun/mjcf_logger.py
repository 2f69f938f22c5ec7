"""MJCF geometry for Rerun: compile a scene once, turn each body's geoms into Rerun archetypes.

``WorldModel.from_xml`` compiles the MJCF with MuJoCo and sorts the bodies into the *field*
(welded to the world: plane, lines, goals), the *ball* and the *robot* (every other moving
body). Geoms are batched per body and kind, in the body's frame, so that logging one
Transform3D on the body's entity moves all of them. Geoms that MuJoCo's viewer hides by default
(group >= 3) and transparent ones are left out, as are heightfields.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import entities as paths

#: Half extent of a plane MJCF declares infinite (size 0), metres.
INFINITE_PLANE_HALF = 5.0
#: MuJoCo's default geom colour: a material's colour wins over it.
DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)
VISIBLE_GROUPS = 3


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions are (w, x, y, z); Rerun's are (x, y, z, w)."""
    q = np.asarray(q, dtype=np.float64)
    return q[..., [1, 2, 3, 0]]


def _rotate(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by the unit quaternion ``q`` (w, x, y, z)."""
    w, u = q_wxyz[0], np.asarray(q_wxyz[1:])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


@dataclass
class BodyGeometry:
    """The geoms of one body as Rerun archetypes, keyed by the child entity name."""

    name: str
    kind: str  # "field" | "robot" | "ball"
    shapes: dict[str, Any] = field(default_factory=dict)
    pose: tuple[np.ndarray, np.ndarray] | None = None  # field bodies: (xpos, xquat wxyz)
    _batches: dict[str, list[Any]] | None = field(default=None, repr=False, compare=False)

    def component_batches(self) -> dict[str, list[Any]]:
        """``shapes`` as Rerun component batches, serialized once and reused by every rollout."""
        if self._batches is None:
            self._batches = {shape: list(archetype.as_component_batches()) for shape, archetype in self.shapes.items()}
        return self._batches


@dataclass
class WorldModel:
    """A compiled scene, split into the bodies pgrc draws."""

    bodies: dict[str, BodyGeometry]  # body name -> geometry, in MuJoCo's body order
    world_shapes: dict[str, Any]  # geoms of the world body itself (the plane, lines)

    @classmethod
    def from_xml(cls, xml: str) -> "WorldModel":
        import mujoco

        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        bodies: dict[str, BodyGeometry] = {}
        for b in range(1, model.nbody):
            name = body_name(model, b)
            kind = _body_kind(model, b)
            geometry = BodyGeometry(name, kind, _body_shapes(model, b))
            if kind == "field":
                geometry.pose = (data.xpos[b].copy(), data.xquat[b].copy())
            bodies[name] = geometry
        return cls(bodies=bodies, world_shapes=_body_shapes(model, 0))

    def kind(self, body: str) -> str | None:
        """``robot``, ``ball``, ``field``, or None for a body the model does not know."""
        geometry = self.bodies.get(body)
        return geometry.kind if geometry else None


def body_name(model: Any, b: int) -> str:
    import mujoco

    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"


def _body_kind(model: Any, b: int) -> str:
    root = int(model.body_rootid[b])
    if int(model.body_weldid[b]) == 0 and int(model.body_mocapid[b]) < 0:
        return "field"
    if body_name(model, root).lower() == "ball":
        return "ball"
    return "robot"


def log_static_world(rec: Any, world: WorldModel) -> None:
    """Log the field (world geoms and bodies welded to the world) once, static, under world/field."""
    import rerun as rr

    for shape, archetype in world.world_shapes.items():
        rec.log(f"{paths.FIELD}/{shape}", archetype, static=True)
    for geometry in world.bodies.values():
        if geometry.kind != "field" or not geometry.shapes:
            continue
        base = paths.field_body(geometry.name)
        xpos, xquat = geometry.pose
        rec.log(base, rr.Transform3D(translation=xpos, quaternion=wxyz_to_xyzw(xquat)), static=True)
        for shape, archetype in geometry.shapes.items():
            rec.log(f"{base}/{shape}", archetype, static=True)


def log_body_shapes(rec: Any, entity: str, geometry: BodyGeometry | None) -> None:
    """Log a moving body's geoms under ``entity`` (at the recording's current time)."""
    import rerun as rr

    if geometry is None or not geometry.shapes:
        rec.log(f"{entity}/point", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.01))
        return
    for shape, batches in geometry.component_batches().items():
        rec.log(f"{entity}/{shape}", batches)


# -- geoms -> archetypes ------------------------------------------------------------------------


def _geom_rgba(model: Any, g: int) -> np.ndarray:
    rgba = np.asarray(model.geom_rgba[g], dtype=np.float64)
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, DEFAULT_RGBA):
        rgba = np.asarray(model.mat_rgba[mat], dtype=np.float64)
    return rgba


def _body_shapes(model: Any, b: int) -> dict[str, Any]:
    import mujoco

    T = mujoco.mjtGeom
    batches: dict[str, dict[str, list]] = {}
    meshes: dict[str, Any] = {}
    start, count = int(model.body_geomadr[b]), int(model.body_geomnum[b])
    for g in range(start, start + count) if start >= 0 else ():
        rgba = _geom_rgba(model, g)
        if int(model.geom_group[g]) >= VISIBLE_GROUPS or rgba[3] <= 0.0:
            continue
        kind = int(model.geom_type[g])
        pos = np.asarray(model.geom_pos[g], dtype=np.float64)
        quat = np.asarray(model.geom_quat[g], dtype=np.float64)
        size = np.asarray(model.geom_size[g], dtype=np.float64)
        color = np.round(rgba * 255).astype(np.uint8)
        if kind == T.mjGEOM_PLANE:
            half = [s if s > 0 else INFINITE_PLANE_HALF for s in size[:2]]
            _add(batches, "boxes", centers=pos, quaternions=quat, half_sizes=[*half, 0.0], colors=color)
        elif kind == T.mjGEOM_BOX:
            _add(batches, "boxes", centers=pos, quaternions=quat, half_sizes=size, colors=color)
        elif kind == T.mjGEOM_SPHERE:
            _add(batches, "spheres", centers=pos, quaternions=quat, half_sizes=[size[0]] * 3, colors=color)
        elif kind == T.mjGEOM_ELLIPSOID:
            _add(batches, "spheres", centers=pos, quaternions=quat, half_sizes=size, colors=color)
        elif kind == T.mjGEOM_CAPSULE:
            # Rerun's capsule starts at its translation and runs along +z; MuJoCo's is centred.
            end = pos + _rotate(quat, np.array([0.0, 0.0, -size[1]]))
            _add(batches, "capsules", translations=end, quaternions=quat, radii=size[0],
                 lengths=2 * size[1], colors=color)
        elif kind == T.mjGEOM_CYLINDER:
            _add(batches, "cylinders", centers=pos, quaternions=quat, radii=size[0],
                 lengths=2 * size[1], colors=color)
        elif kind == T.mjGEOM_MESH:
            meshes[f"mesh{g}"] = _mesh(model, g, pos, quat, color)
    shapes = {name: _archetype(name, batch) for name, batch in batches.items()}
    shapes.update(meshes)
    return shapes


def _add(batches: dict[str, dict[str, list]], name: str, **fields: Any) -> None:
    batch = batches.setdefault(name, {})
    for key, value in fields.items():
        value = np.asarray(value)
        if key == "quaternions":
            value = wxyz_to_xyzw(value)
        batch.setdefault(key, []).append(value)


def _archetype(name: str, batch: dict[str, list]) -> Any:
    import rerun as rr

    fields = {key: np.stack(values) for key, values in batch.items()}
    solid = rr.components.FillMode.Solid
    if name == "boxes":
        return rr.Boxes3D(fill_mode=solid, **fields)
    if name == "spheres":
        return rr.Ellipsoids3D(fill_mode=solid, **fields)
    if name == "capsules":
        return rr.Capsules3D(fill_mode=solid, **fields)
    return rr.Cylinders3D(fill_mode=solid, **fields)


def _mesh(model: Any, g: int, pos: np.ndarray, quat: np.ndarray, color: np.ndarray) -> Any:
    """A mesh geom as Mesh3D with its vertices placed in the body frame, smooth normals."""
    import rerun as rr

    m = int(model.geom_dataid[g])
    v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
    f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
    vertices = _rotate(quat, np.asarray(model.mesh_vert[v0 : v0 + nv], dtype=np.float64)) + pos
    faces = np.asarray(model.mesh_face[f0 : f0 + nf], dtype=np.uint32)
    tri = vertices[faces]
    face_normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals = np.zeros_like(vertices)
    for corner in range(3):
        np.add.at(normals, faces[:, corner], face_normals)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces, vertex_normals=normals,
                     albedo_factor=color)
