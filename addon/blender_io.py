"""The only module that touches bpy mesh data: mesh -> arrays, and results -> vertex groups and a
face attribute. Bulk data moves through foreach_get / foreach_set into numpy."""

import contextlib
from dataclasses import dataclass

import bpy
import numpy as np

GROUP_PREFIX = "PG_"
FACE_ATTRIBUTE = "paragraph_primitive"


class MeshDataError(ValueError):
    """The Blender data cannot be used as asked (missing group or attribute, empty mesh)."""


@dataclass
class MeshArrays:
    positions: np.ndarray    # float64 (n, 3), in the requested space
    triangles: np.ndarray    # int32 (m, 3), from mesh.loop_triangles
    polygon_ids: np.ndarray  # int32 (m,), polygon of each triangle
    num_polygons: int


@contextlib.contextmanager
def object_mode(obj):
    """Runs the body in Object Mode (the mesh data block is stale in Edit Mode) and returns to
    the previous mode afterwards, also on error."""
    previous = obj.mode
    if previous != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    try:
        yield
    finally:
        if previous != "OBJECT" and obj.mode != previous:
            bpy.ops.object.mode_set(mode=previous)


def _matrix(obj):
    return np.array(obj.matrix_world, dtype=np.float64)


def read_mesh(obj, world=True):
    """Positions (world or local), triangles and polygon ids of a mesh object in Object Mode."""
    mesh = obj.data
    n = len(mesh.vertices)
    positions = np.empty(n * 3, dtype=np.float64)
    mesh.vertices.foreach_get("co", positions)
    positions = positions.reshape(n, 3)
    if world:
        m = _matrix(obj)
        positions = positions @ m[:3, :3].T + m[:3, 3]
    mesh.calc_loop_triangles()
    k = len(mesh.loop_triangles)
    triangles = np.empty(k * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", triangles)
    polygon_ids = np.empty(k, dtype=np.int32)
    mesh.loop_triangles.foreach_get("polygon_index", polygon_ids)
    return MeshArrays(positions, triangles.reshape(k, 3), polygon_ids, len(mesh.polygons))


def read_custom_field(obj, source, name):
    """One float per vertex from a vertex group ('VERTEX_GROUP', weight 0 where unassigned) or a
    FLOAT attribute on the POINT domain ('ATTRIBUTE'). Raises MeshDataError."""
    mesh = obj.data
    n = len(mesh.vertices)
    if not name:
        raise MeshDataError("custom field: no vertex group or attribute name given")
    if source == "VERTEX_GROUP":
        group = obj.vertex_groups.get(name)
        if group is None:
            raise MeshDataError(f"custom field: object '{obj.name}' has no vertex group '{name}'")
        # Blender has no bulk accessor for deform weights; the bmesh deform layer is the
        # cheapest per-vertex read (one dict lookup each).
        import bmesh

        bm = bmesh.new()
        try:
            bm.from_mesh(mesh)
            layer = bm.verts.layers.deform.active
            if layer is None:
                return np.zeros(n, dtype=np.float64)
            index = group.index
            return np.fromiter((v[layer].get(index, 0.0) for v in bm.verts), dtype=np.float64,
                               count=n)
        finally:
            bm.free()
    if source == "ATTRIBUTE":
        attribute = mesh.attributes.get(name)
        if attribute is None:
            raise MeshDataError(f"custom field: mesh '{mesh.name}' has no attribute '{name}'")
        if attribute.domain != "POINT" or attribute.data_type != "FLOAT":
            raise MeshDataError(
                f"custom field: attribute '{name}' is {attribute.data_type} on {attribute.domain}; "
                "a FLOAT attribute on POINT is needed")
        values = np.empty(n, dtype=np.float32)
        attribute.data.foreach_get("value", values)
        return values.astype(np.float64)
    raise MeshDataError(f"custom field: unknown source '{source}'")


def write_segmentation(obj, groups, face_labels):
    """Replaces the PG_ vertex groups with `groups` (a list of (name, vertex indices)), weight 1,
    and writes `face_labels` (int per polygon) into the INT FACE attribute paragraph_primitive.
    Call only after everything was computed: this is where the object changes."""
    mesh = obj.data
    if len(face_labels) != len(mesh.polygons):
        raise MeshDataError(f"{len(face_labels)} face labels for {len(mesh.polygons)} polygons")
    for group in [g for g in obj.vertex_groups if g.name.startswith(GROUP_PREFIX)]:
        obj.vertex_groups.remove(group)
    for name, indices in groups:
        group = obj.vertex_groups.new(name=name)
        group.add(np.asarray(indices, dtype=np.int64).tolist(), 1.0, "REPLACE")
    old = mesh.attributes.get(FACE_ATTRIBUTE)
    if old is not None:
        mesh.attributes.remove(old)
    attribute = mesh.attributes.new(FACE_ATTRIBUTE, "INT", "FACE")
    attribute.data.foreach_set("value", np.ascontiguousarray(face_labels, dtype=np.int32))
    mesh.update()


def new_object_from_arrays(obj, name, positions, triangles, world=True):
    """A new mesh object beside `obj` (same collections and transform) made of `triangles`.
    `positions` are in world space if `world`, else in obj's local space."""
    positions = np.asarray(positions, dtype=np.float64)
    if world:
        inverse = np.linalg.inv(_matrix(obj))
        positions = positions @ inverse[:3, :3].T + inverse[:3, 3]
    mesh = bpy.data.meshes.new(name)
    n, m = len(positions), len(triangles)
    mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", positions.astype(np.float32).ravel())
    mesh.loops.add(3 * m)
    mesh.loops.foreach_set("vertex_index", np.ascontiguousarray(triangles, dtype=np.int32).ravel())
    mesh.polygons.add(m)
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * m, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    mesh.validate()
    new = bpy.data.objects.new(name, mesh)
    new.matrix_world = obj.matrix_world.copy()
    collections = obj.users_collection or (bpy.context.scene.collection,)
    for collection in collections:
        collection.objects.link(new)
    return new
