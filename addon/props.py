"""Properties of the Para-Graph add-on: scene settings shown in the panel, and the same
definitions reused as operator properties (so the redo panel and scripts see them)."""

import bpy
from bpy.props import EnumProperty, FloatVectorProperty, IntProperty, PointerProperty, StringProperty

# Blender enum identifier -> paragraph.segment() field name.
FIELD_NAMES = {
    "HEIGHT": "height",
    "DISTANCE": "distance",
    "GEODESIC": "geodesic",
    "INTEGRAL_GEODESIC": "integral-geodesic",
    "CURVATURE_EXTREMA": "curvature-extrema",
    "CUSTOM": "custom",
}
BOUNDARY_NAMES = {"EDGES": "edges", "EXACT": "exact"}
AXIS_VECTORS = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def segment_properties():
    """Fresh property definitions shared by ParagraphSettings and the segment operator."""
    return {
        "field": EnumProperty(
            name="Field",
            description="Mapping function f whose Reeb graph defines the primitives",
            items=(
                ("HEIGHT", "Height", "Height along an axis"),
                ("DISTANCE", "Distance", "Euclidean distance from the area barycenter"),
                ("GEODESIC", "Geodesic", "Geodesic distance from a farthest-point seed"),
                ("INTEGRAL_GEODESIC", "Integral Geodesic",
                 "Sum of geodesic distances from spread base points"),
                ("CURVATURE_EXTREMA", "Curvature Extrema",
                 "Geodesic distance from curvature extrema"),
                ("CUSTOM", "Custom", "Values of a vertex group or a float point attribute"),
            ),
            default="HEIGHT",
        ),
        "axis": EnumProperty(
            name="Axis",
            description="Direction of the height field",
            items=(
                ("AUTO", "Auto", "Longest axis of the bounding box"),
                ("X", "X", ""),
                ("Y", "Y", ""),
                ("Z", "Z", ""),
                ("CUSTOM", "Custom", "The Axis Vector below"),
            ),
            default="Z",
        ),
        "axis_vector": FloatVectorProperty(
            name="Axis Vector", description="Height direction when Axis is Custom",
            size=3, default=(0.0, 0.0, 1.0), subtype="XYZ",
        ),
        "space": EnumProperty(
            name="Space",
            description="Coordinates in which the field is computed",
            items=(
                ("WORLD", "World", "As seen in the viewport (object transform applied)"),
                ("LOCAL", "Local", "The mesh's own coordinates"),
            ),
            default="WORLD",
        ),
        "levels": IntProperty(
            name="Levels", description="Contour levels per connected component",
            default=16, min=1, soft_max=128,
        ),
        "base_points": IntProperty(
            name="Base Points", description="Base points of the integral geodesic field",
            default=24, min=1, soft_max=256,
        ),
        "boundary": EnumProperty(
            name="Boundary",
            description="How region boundaries are placed",
            items=(
                ("EDGES", "Along Edges", "Boundaries follow existing edges; the mesh is "
                 "unchanged and polygons are never split"),
                ("EXACT", "Exact", "Iso-contours are inserted into a new, split copy of the "
                 "object; the original is left alone"),
            ),
            default="EDGES",
        ),
        "custom_source": EnumProperty(
            name="Source",
            description="Where the custom field is read from",
            items=(
                ("VERTEX_GROUP", "Vertex Group", "Weights of a vertex group (0 if unassigned)"),
                ("ATTRIBUTE", "Attribute", "A float attribute on the point domain"),
            ),
            default="VERTEX_GROUP",
        ),
        "custom_name": StringProperty(
            name="Name", description="Vertex group or attribute holding the custom field",
        ),
    }


class ParagraphSettings(bpy.types.PropertyGroup):
    """Scene-wide Para-Graph settings (Scene.paragraph)."""

    __annotations__ = segment_properties()


def copy_settings(settings, target):
    """Copies every shared property from `settings` to `target` (e.g. operator properties)."""
    for name in segment_properties():
        setattr(target, name, getattr(settings, name))


def register_scene_properties():
    bpy.types.Scene.paragraph = PointerProperty(type=ParagraphSettings)


def unregister_scene_properties():
    del bpy.types.Scene.paragraph


classes = (ParagraphSettings,)
