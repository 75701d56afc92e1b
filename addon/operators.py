"""Operators of the Para-Graph add-on. They compute everything first and write to the object only
after success, so a failing operator leaves the mesh exactly as it was."""

import bpy
import numpy as np

from . import blender_io, props

try:  # the native module (the `paragraph` wheel, or build/python on PYTHONPATH)
    import paragraph
    NATIVE_IMPORT_ERROR = None
except ImportError as error:  # register still works; the operator reports it
    paragraph = None
    NATIVE_IMPORT_ERROR = str(error)


def segment_kwargs(options, custom_values=None, boundary=None):
    """paragraph.segment() keyword arguments from operator-style options (enum identifiers).
    boundary: a BOUNDARY_NAMES key overriding options.boundary (for operators without it)."""
    field = props.FIELD_NAMES[options.field]
    kwargs = {"field": field, "levels": options.levels,
              "boundary": props.BOUNDARY_NAMES[boundary or options.boundary]}
    if field == "height" and options.axis != "AUTO":
        kwargs["axis"] = (tuple(options.axis_vector) if options.axis == "CUSTOM"
                          else props.AXIS_VECTORS[options.axis])
    if field == "integral-geodesic":
        kwargs["base_points"] = options.base_points
    if field == "custom":
        kwargs["custom_field"] = custom_values
    return kwargs


def segment_arrays(arrays, options, custom_values=None):
    """Runs paragraph.segment on MeshArrays with operator-style options (enum identifiers)."""
    kwargs = segment_kwargs(options, custom_values)
    return paragraph.segment(arrays.positions, arrays.triangles, arrays.polygon_ids, **kwargs)


def plan_groups(seg, on_input):
    """(name, vertex indices) per primitive, e.g. ('PG_cone_0', array). on_input: indices of
    the input mesh (through source_vertex; 'edges' mode), else of seg's own mesh."""
    triangles = seg.triangles
    source_vertex = seg.source_vertex
    groups = []
    for p in seg.primitives:
        vertices = np.unique(triangles[p["faces"]])
        if on_input:
            vertices = source_vertex[vertices]
            if np.any(vertices < 0):
                raise ValueError("inserted vertices cannot be written onto the input mesh")
        groups.append((f"{blender_io.GROUP_PREFIX}{p['type']}_{p['id']}", vertices))
    return groups


def plan_face_labels(seg, polygon_ids, num_polygons):
    """Primitive id per input polygon. In 'edges' mode a polygon never spans two primitives;
    this is checked, as a split polygon could not be labelled."""
    labels = np.full(num_polygons, -1, dtype=np.int32)
    polygon_of_face = polygon_ids[seg.source_face]
    primitive = seg.primitive_of_face
    labels[polygon_of_face] = primitive
    if np.any(labels[polygon_of_face] != primitive):
        raise ValueError("a polygon was split between primitives")
    if np.any(labels < 0):
        raise ValueError(f"{int(np.sum(labels < 0))} polygons have no triangle")
    return labels


def summary(seg):
    c = seg.counts
    return (f"Para-Graph: {len(seg.primitives)} primitives ({c['cone']} cones, "
            f"{c['cylinder']} cylinders, {c['body']} bodies), {seg.cycles} Reeb cycles")


# Where Blender shows or mends what the native checks refuse, keyed by the start of their message.
BLENDER_HINTS = (
    (("non-manifold vertex", "non-manifold edge"),
     "in Edit Mode, Select > Select All by Trait > Non Manifold selects them"),
    (("degenerate face",), "Mesh > Clean Up > Degenerate Dissolve removes them"),
)


def error_report(error):
    """The operator's report of a failure: the message, and for a mesh defect the Blender
    command that shows or mends it."""
    message = str(error)
    for starts, hint in BLENDER_HINTS:
        if message.startswith(starts):
            return f"Para-Graph: {message} ({hint})"
    return f"Para-Graph: {message}"


def poll_active_mesh(context):
    obj = context.active_object
    return obj is not None and obj.type == "MESH"


def active_mesh_or_report(operator, context):
    """The active mesh object, or None after reporting why the operator cannot run."""
    obj = context.active_object
    if obj is None or obj.type != "MESH":
        operator.report({"ERROR"}, "Para-Graph: the active object is not a mesh")
        return None
    if paragraph is None:
        operator.report({"ERROR"}, "Para-Graph: the native module 'paragraph' is missing "
                        f"({NATIVE_IMPORT_ERROR})")
        return None
    return obj


class MESH_OT_paragraph_segment(bpy.types.Operator):
    """Segment the active mesh into cones, cylinders and bodies (vertex groups PG_*, face
    attribute paragraph_primitive)"""

    bl_idname = "mesh.paragraph_segment"
    bl_label = "Para-Graph Segment"
    bl_options = {"REGISTER", "UNDO"}

    __annotations__ = props.segment_properties()

    @classmethod
    def poll(cls, context):
        return poll_active_mesh(context)

    def execute(self, context):
        obj = active_mesh_or_report(self, context)
        if obj is None:
            return {"CANCELLED"}
        world = self.space == "WORLD"
        with blender_io.busy_cursor(context), blender_io.object_mode(obj):
            try:
                arrays = blender_io.read_mesh(obj, world=world)
                custom = None
                if self.field == "CUSTOM":
                    custom = blender_io.read_custom_field(obj, self.custom_source,
                                                          self.custom_name)
                seg = segment_arrays(arrays, self, custom)
                if self.boundary == "EXACT":  # written onto a new, split copy
                    groups = plan_groups(seg, on_input=False)
                    labels = seg.primitive_of_face
                else:
                    groups = plan_groups(seg, on_input=True)
                    labels = plan_face_labels(seg, arrays.polygon_ids, arrays.num_polygons)
            except (paragraph.ParagraphError, ValueError) as error:
                self.report({"ERROR"}, error_report(error))
                return {"CANCELLED"}
            target = obj
            if self.boundary == "EXACT":
                target = blender_io.new_object_from_arrays(
                    obj, obj.name + ".paragraph", seg.positions, seg.triangles, world=world)
            blender_io.write_segmentation(target, groups, labels)
        self.report({"INFO"}, summary(seg) + ("" if target is obj else f" -> '{target.name}'"))
        problems = seg.check()
        if problems:
            self.report({"WARNING"}, "Para-Graph: guarantees not met: " + "; ".join(problems[:3]))
        return {"FINISHED"}


classes = (MESH_OT_paragraph_segment,)
