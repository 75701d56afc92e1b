"""The unwrap operator: segments the active mesh, parameterizes it into one packed atlas of
charts per primitive or per part (paper, Section 3) and writes it as a UV map with seams. As in operators.py, everything is
computed and checked first and written only after success."""

import bpy
import numpy as np

from . import blender_io, operators, props

paragraph = operators.paragraph  # None if the native module is missing


def unwrap_arrays(arrays, options, custom_values=None):
    """Runs paragraph.unwrap on MeshArrays with operator-style options (always 'edges' mode:
    UVs are per loop, so a polygon must never be split)."""
    kwargs = operators.segment_kwargs(options, custom_values, boundary="EDGES")
    return paragraph.unwrap(
        arrays.positions, arrays.triangles, arrays.polygon_ids,
        weights=props.WEIGHT_NAMES[options.weights], disk=props.DISK_NAMES[options.disk],
        cylinder=props.CYLINDER_NAMES[options.cylinder], reduce_stretch=options.reduce_stretch,
        relax=options.relax, charts=props.CHART_NAMES[options.charts],
        stretch_threshold=options.stretch_threshold if options.relax else 0.0,
        margin=options.margin, **kwargs)


def plan_loop_uvs(arrays, result):
    """float64 (num_loops, 2): the uv of every loop, each loop mapped through the loop triangles
    to its corner of the atlas. Raises ValueError if the triangles of one polygon disagree on a
    loop's uv (a chart cut ran through the polygon) or a loop is in no triangle."""
    corner_uv = result.corner_uv_for(arrays.triangles)  # row 3t + c: loop triangle t, corner c
    loops = arrays.triangle_loops.ravel()
    loop_uv = np.full((arrays.num_loops, 2), np.nan)
    loop_uv[loops] = corner_uv
    covered = np.zeros(arrays.num_loops, dtype=bool)
    covered[loops] = True
    if not covered.all():
        raise ValueError(f"{int((~covered).sum())} loops are in no triangle (degenerate polygons?)")
    disagree = np.any(loop_uv[loops] != corner_uv, axis=1)
    if disagree.any():
        corner = int(np.flatnonzero(disagree)[0])
        polygon = int(arrays.polygon_ids[corner // 3])
        count = len(np.unique(arrays.polygon_ids[np.flatnonzero(disagree) // 3]))
        raise ValueError(
            f"a chart seam runs through polygon {polygon} ({count} polygons in all): its "
            f"triangles give loop {int(loops[corner])} different uvs. Triangulate those polygons "
            "or change the field or levels")
    return loop_uv


def plan_seam_edges(mesh, seam_vertex_pairs, source_vertex):
    """Indices (ascending) of the mesh's edges that are seams, from the seam vertex pairs (of the
    segmentation's mesh; mapped to the input through source_vertex). Raises ValueError if a pair
    is not an edge of the mesh."""
    edges = blender_io.edge_vertices(mesh).astype(np.int64)
    if len(seam_vertex_pairs) == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = source_vertex[np.asarray(seam_vertex_pairs)].astype(np.int64)
    if np.any(pairs < 0):
        raise ValueError("a seam runs through a vertex the segmentation inserted")
    n = max(len(mesh.vertices), 1)
    edge_keys = np.minimum(edges[:, 0], edges[:, 1]) * n + np.maximum(edges[:, 0], edges[:, 1])
    keys = np.minimum(pairs[:, 0], pairs[:, 1]) * n + np.maximum(pairs[:, 0], pairs[:, 1])
    # The seams are few and the edges many: the edges are looked up among the sorted seams.
    seam_keys = np.unique(keys)
    position = np.clip(np.searchsorted(seam_keys, edge_keys), 0, len(seam_keys) - 1)
    found = np.flatnonzero(seam_keys[position] == edge_keys)
    missing = ~np.isin(keys, edge_keys[found])
    if missing.any():
        u, v = pairs[np.flatnonzero(missing)[0]]
        raise ValueError(f"seam ({u}, {v}) is not an edge of the mesh (it runs through a "
                         f"polygon); {len(np.unique(keys[missing]))} such seams")
    return found


def reversed_polygons(arrays, seg):
    """Indices of the polygons whose triangles segment() turned round to orient their part
    consistently: their winding disagrees with their neighbours', so their UVs come out
    mirrored in their own winding."""
    mapped = seg.source_vertex[seg.triangles]
    kept = np.zeros(len(mapped), dtype=bool)
    for shift in range(3):
        kept |= np.all(np.roll(mapped, shift, axis=1) == arrays.triangles, axis=1)
    return np.unique(arrays.polygon_ids[~kept])


def summary(result, seams):
    t = result.total
    return (f"Para-Graph: {len(result.charts)} charts, {seams} seam edges, stretch L2 "
            f"{t['l2_normalized']:.3f} / Linf {t['linf_normalized']:.3f}, {t['flipped']} flipped")


class UV_OT_paragraph_unwrap(bpy.types.Operator):
    """Segment the active mesh into cones, cylinders and bodies and unwrap every primitive into
    one packed UV map, marking chart boundaries and cuts as seams"""

    bl_idname = "uv.paragraph_unwrap"
    bl_label = "Para-Graph Unwrap"
    bl_options = {"REGISTER", "UNDO"}

    __annotations__ = props.unwrap_operator_properties()

    @classmethod
    def poll(cls, context):
        return operators.poll_active_mesh(context)

    def execute(self, context):
        obj = operators.active_mesh_or_report(self, context)
        if obj is None:
            return {"CANCELLED"}
        # Edit Mode changes are flushed, and the mode restored after.
        with blender_io.busy_cursor(context), blender_io.object_mode(obj):
            try:
                mesh = obj.data
                blender_io.check_uv_layer_name(mesh, self.uv_name)
                arrays = blender_io.read_mesh(obj, world=self.space == "WORLD")
                custom = None
                if self.field == "CUSTOM":
                    custom = blender_io.read_custom_field(obj, self.custom_source,
                                                          self.custom_name)
                result = unwrap_arrays(arrays, self, custom)
                seg = result.segmentation
                loop_uv = plan_loop_uvs(arrays, result)
                seams = plan_seam_edges(mesh, result.seam_edges, seg.source_vertex)
                if self.write_groups:
                    groups = operators.plan_groups(seg, on_input=True)
                    labels = operators.plan_face_labels(seg, arrays.polygon_ids,
                                                        arrays.num_polygons)
            except (paragraph.ParagraphError, ValueError) as error:
                self.report({"ERROR"}, operators.error_report(error))
                return {"CANCELLED"}
            blender_io.write_uvs_and_seams(obj, self.uv_name, loop_uv, seams, self.clear_seams)
            if self.write_groups:
                blender_io.write_segmentation(obj, groups, labels)
        self.report({"INFO"}, summary(result, len(seams)))
        turned = reversed_polygons(arrays, seg) if seg.reoriented_faces else []
        if len(turned):
            count = f"{len(turned)} polygons" if len(turned) > 1 else "1 polygon"
            self.report({"WARNING"}, f"Para-Graph: {count} (first {int(turned[0])}) wound against "
                        "their neighbours: their UVs are mirrored; Mesh > Normals > Recalculate "
                        "Outside, then unwrap again")
        bad = [c for c in result.charts if not c["injective"]]
        if bad:
            self.report({"WARNING"}, f"Para-Graph: {len(bad)} charts are not injective "
                        f"(primitives {', '.join(str(c['primitive']) for c in bad[:5])})")
        return {"FINISHED"}


classes = (UV_OT_paragraph_unwrap,)
