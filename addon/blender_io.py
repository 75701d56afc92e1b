"""The only module that touches bpy mesh data: mesh -> arrays, and results -> vertex groups and a
face attribute. Bulk data moves through foreach_get / foreach_set into numpy."""

import contextlib
from dataclasses import dataclass

import bpy
import numpy as np

try:
    import paragraph
except ImportError:  # reported by the operators (operators.paragraph is None)
    paragraph = None

GROUP_PREFIX = "PG_"
FACE_ATTRIBUTE = "paragraph_primitive"


class MeshDataError(ValueError):
    """The Blender data cannot be used as asked (missing group or attribute, empty mesh)."""


@dataclass
class MeshArrays:
    positions: np.ndarray    # float64 (n, 3), in the requested space
    triangles: np.ndarray    # int32 (m, 3): mesh.loop_triangles, flat ones mended
    polygon_ids: np.ndarray  # int32 (m,), polygon of each triangle
    num_polygons: int
    triangle_loops: np.ndarray = None  # int32 (m, 3), the loop of each triangle corner
    num_loops: int = 0


@contextlib.contextmanager
def busy_cursor(context):
    """Shows the wait cursor while the body runs: a large mesh takes seconds, and the window
    does not redraw meanwhile. Nothing without a window."""
    window = getattr(context, "window", None)
    if window is None:
        yield
        return
    window.cursor_modal_set("WAIT")
    try:
        yield
    finally:
        window.cursor_modal_restore()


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


# Mesh data is read and written through its attributes where Blender keeps it in one (positions,
# edges, corners, UV maps, seams): a bulk copy, where the per-element RNA collections convert
# element by element (on a 684k-face mesh, edge seams took 1.1 s to set that way, against
# milliseconds through the attribute). The RNA way stays as the fallback.
def _attribute(mesh, name, domain, data_type):
    """The attribute `name` of the mesh if it lives on `domain` with `data_type`, else None."""
    attribute = mesh.attributes.get(name)
    if attribute is None or attribute.domain != domain or attribute.data_type != data_type:
        return None
    return attribute


def _transfer(attribute, prop, collection, collection_prop, array, write=False):
    """foreach_get (or foreach_set if `write`) of `array` through the attribute if there is one,
    else through the RNA collection."""
    data, name = (attribute.data, prop) if attribute is not None else (collection, collection_prop)
    (data.foreach_set if write else data.foreach_get)(name, array)


# The edges' use_seam flags: a hidden attribute up to Blender 4.x, a public one from 5.0 (which
# renames the old one when it opens an older file). Only this version's name is taken, so that
# a user's attribute that happens to have the other name is never mistaken for the seams.
SEAM_ATTRIBUTE = "uv_seam" if bpy.app.version >= (5, 0, 0) else ".uv_seam"


def _seam_attribute(mesh):
    """The BOOLEAN EDGE attribute that holds the edges' use_seam, made if the mesh has none yet
    (marking an edge as a seam creates it; the edge's flag is then put back), or None if this
    Blender keeps seams elsewhere."""
    attribute = _attribute(mesh, SEAM_ATTRIBUTE, "EDGE", "BOOLEAN")
    if attribute is None and len(mesh.edges) and SEAM_ATTRIBUTE not in mesh.attributes:
        edge = mesh.edges[0]
        was = edge.use_seam
        edge.use_seam = True
        edge.use_seam = was
        attribute = _attribute(mesh, SEAM_ATTRIBUTE, "EDGE", "BOOLEAN")
    return attribute


def read_mesh(obj, world=True):
    """Positions (world or local), triangles and polygon ids of a mesh object in Object Mode."""
    mesh = obj.data
    n = len(mesh.vertices)
    co = np.empty(n * 3, dtype=np.float32)
    _transfer(_attribute(mesh, "position", "POINT", "FLOAT_VECTOR"), "vector", mesh.vertices, "co", co)
    positions = co.astype(np.float64).reshape(n, 3)
    if world:
        m = _matrix(obj)
        positions = positions @ m[:3, :3].T + m[:3, 3]
    mesh.calc_loop_triangles()
    k = len(mesh.loop_triangles)
    triangle_loops = np.empty(k * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("loops", triangle_loops)
    corner_vert = _attribute(mesh, ".corner_vert", "CORNER", "INT")
    if corner_vert is not None:
        loop_vertex = np.empty(len(mesh.loops), dtype=np.int32)
        corner_vert.data.foreach_get("value", loop_vertex)
        triangles = loop_vertex[triangle_loops]
    else:
        triangles = np.empty(k * 3, dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", triangles)
    polygon_ids = np.empty(k, dtype=np.int32)
    if hasattr(mesh, "loop_triangle_polygons"):
        mesh.loop_triangle_polygons.foreach_get("value", polygon_ids)
    else:
        mesh.loop_triangles.foreach_get("polygon_index", polygon_ids)
    triangles, triangle_loops = triangles.reshape(k, 3), triangle_loops.reshape(k, 3)
    if paragraph is not None:
        triangles = _mend_flat_polygons(mesh, positions, triangles, polygon_ids, triangle_loops)
    return MeshArrays(positions, triangles, polygon_ids, len(mesh.polygons), triangle_loops,
                      len(mesh.loops))


def _mend_flat_polygons(mesh, positions, triangles, polygon_ids, triangle_loops):
    """Blender may split a polygon with three corners in a line along that line (a triangle of
    zero area, which segment() rejects); such polygons are triangulated again by the native ear
    clipping, and their triangle corners (triangle_loops, in place) follow their vertices."""
    mended_triangles, mended = paragraph.mend_flat_polygons(positions, triangles, polygon_ids)
    if not len(mended):
        return triangles
    loop_of = {}  # polygon -> {vertex: its loop}
    for row in np.flatnonzero(np.isin(polygon_ids, mended)):
        p = int(polygon_ids[row])
        if p not in loop_of:
            polygon = mesh.polygons[p]
            loop_of[p] = {v: polygon.loop_start + i for i, v in enumerate(polygon.vertices)}
        triangle_loops[row] = [loop_of[p][int(v)] for v in mended_triangles[row]]
    return mended_triangles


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


def edge_vertices(mesh):
    """int32 (E, 2): the two vertices of every edge."""
    edges = np.empty(2 * len(mesh.edges), dtype=np.int32)
    _transfer(_attribute(mesh, ".edge_verts", "EDGE", "INT32_2D"), "value", mesh.edges, "vertices", edges)
    return edges.reshape(-1, 2)


def check_uv_layer_name(mesh, name):
    """Raises MeshDataError if a UV map `name` could not be written (empty name, an existing
    attribute of that name that is not a UV map, or no room for one more UV map)."""
    if not name:
        raise MeshDataError("no UV map name given")
    if name in mesh.uv_layers:
        return
    if name in mesh.attributes:
        raise MeshDataError(f"mesh '{mesh.name}' has an attribute '{name}' that is not a UV map")
    if len(mesh.uv_layers) >= 8:
        raise MeshDataError(f"mesh '{mesh.name}' already has 8 UV maps, the most Blender allows")


def write_uvs_and_seams(obj, uv_name, loop_uv, seam_edge_indices, clear_seams):
    """Writes `loop_uv` (float (num_loops, 2)) into the UV map `uv_name` (created if missing)
    and makes it active; marks the edges `seam_edge_indices` as seams, clearing the others
    first if `clear_seams`. Call only after everything was computed and check_uv_layer_name
    passed: this is where the object changes."""
    mesh = obj.data
    if len(loop_uv) != len(mesh.loops):
        raise MeshDataError(f"{len(loop_uv)} loop uvs for {len(mesh.loops)} loops")
    layer = mesh.uv_layers.get(uv_name)
    if layer is None:
        layer = mesh.uv_layers.new(name=uv_name)
        if layer is None:
            raise MeshDataError(f"could not create UV map '{uv_name}'")
    _transfer(_attribute(mesh, layer.name, "CORNER", "FLOAT2"), "vector", layer.data, "uv",
              np.ascontiguousarray(loop_uv, dtype=np.float32).ravel(), write=True)
    mesh.uv_layers.active = layer
    seams = np.zeros(len(mesh.edges), dtype=bool)
    seam_attribute = _seam_attribute(mesh)
    if not clear_seams:
        _transfer(seam_attribute, "value", mesh.edges, "use_seam", seams)
    seams[np.asarray(seam_edge_indices, dtype=np.int64)] = True
    _transfer(seam_attribute, "value", mesh.edges, "use_seam", seams, write=True)
    mesh.update()
