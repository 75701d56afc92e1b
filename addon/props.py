"""Properties of the Para-Graph add-on: scene settings shown in the panel, and the same
definitions reused as operator properties (so the redo panel and scripts see them)."""

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)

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
# Blender enum identifier -> paragraph.unwrap() option value.
WEIGHT_NAMES = {"SHAPE_PRESERVING": "shape-preserving", "UNIFORM": "uniform",
                "MEAN_VALUE": "mean-value"}
DISK_NAMES = {"CIRCLE": "circle", "SQUARE": "square"}
CYLINDER_NAMES = {"SQUARE": "square", "RECTANGLE": "rectangle", "ANNULUS": "annulus"}
CHART_NAMES = {"AUTO": "auto", "PRIMITIVES": "primitives", "COMPONENTS": "components"}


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


def unwrap_properties():
    """Fresh definitions of the chart parameterization options (paper, Section 3) shared by
    ParagraphSettings and the unwrap operator. The unwrap operator also takes every segment
    property except `boundary` (UVs are written per loop, so polygons must stay whole)."""
    return {
        "weights": EnumProperty(
            name="Weights",
            description="Barycentric weights of the chart maps",
            items=(
                ("SHAPE_PRESERVING", "Shape Preserving", "Floater 1997: low stretch"),
                ("MEAN_VALUE", "Mean Value", "Floater 2003"),
                ("UNIFORM", "Uniform", "Tutte: every vertex at the centroid of its neighbours"),
            ),
            default="SHAPE_PRESERVING",
        ),
        "disk": EnumProperty(
            name="Disk Domain",
            description="Domain of cones and bodies",
            items=(("CIRCLE", "Circle", "Unit disk; when relaxing, the chart's conformal flattening instead"),
                   ("SQUARE", "Square", "Unit square, also as the start of the relaxation")),
            default="CIRCLE",
        ),
        "cylinder": EnumProperty(
            name="Cylinder Domain",
            description="Domain of cylinders",
            items=(
                ("SQUARE", "Square", "Cut along a shortest path and unfolded to a square"),
                ("RECTANGLE", "Rectangle", "Cut and unfolded to a rectangle of the tube's "
                 "aspect ratio: lower stretch on long tubes"),
                ("ANNULUS", "Annulus", "Mapped to an annulus without a cut"),
            ),
            default="SQUARE",
        ),
        "charts": EnumProperty(
            name="Charts",
            description="How faces are grouped into UV islands",
            items=(
                ("AUTO", "Auto", "One island per part where that keeps the stretch within the "
                 "threshold, else one per primitive"),
                ("PRIMITIVES", "Per Primitive", "One island per primitive (cone, cylinder, body)"),
                ("COMPONENTS", "Per Part", "One island per connected part: handles are cut "
                 "along their contours"),
            ),
            default="AUTO",
        ),
        "relax": BoolProperty(
            name="Relax",
            description="Let chart boundaries move to lower the stretch (stays injective); off "
                        "keeps the exact circle / square domains",
            default=True,
        ),
        "reduce_stretch": BoolProperty(
            name="Reduce Stretch",
            description="Reweight every chart by its stretch (slower; stays injective)",
            default=False,
        ),
        "stretch_threshold": FloatProperty(
            name="Stretch Threshold",
            description="Normalized L2 stretch aimed at (1 = no distortion; 0: off): cones "
                        "and bodies above it are slit open, charts still above it are split, and "
                        "Auto keeps parts within it as one island. "
                        "Used only with Relax (the exact domains rarely come within it)",
            default=1.1, min=0.0, soft_max=4.0,
        ),
        "margin": FloatProperty(
            name="Margin", description="Gap between charts, as a fraction of the UV square",
            default=0.005, min=0.0, max=0.2, precision=3,
        ),
        "uv_name": StringProperty(
            name="UV Map", description="UV map to write (created if missing, made active)",
            default="ParaGraph",
        ),
        "clear_seams": BoolProperty(
            name="Clear Seams",
            description="Clear existing seams before marking the chart boundaries and cuts",
            default=False,
        ),
        "write_groups": BoolProperty(
            name="Vertex Groups",
            description="Also write the PG_ vertex groups and the paragraph_primitive face "
            "attribute, as Para-Graph Segment does",
            default=False,
        ),
    }


def unwrap_operator_properties():
    """Properties of the unwrap operator: segment options (without boundary) + unwrap options."""
    properties = segment_properties()
    del properties["boundary"]
    properties.update(unwrap_properties())
    return properties


class ParagraphSettings(bpy.types.PropertyGroup):
    """Scene-wide Para-Graph settings (Scene.paragraph)."""

    __annotations__ = {**segment_properties(), **unwrap_properties()}


def copy_settings(settings, target):
    """Copies every shared segment property from `settings` to `target` (e.g. operator
    properties)."""
    for name in segment_properties():
        setattr(target, name, getattr(settings, name))


def copy_unwrap_settings(settings, target):
    """Copies the scene settings the unwrap operator takes onto its properties."""
    for name in unwrap_operator_properties():
        setattr(target, name, getattr(settings, name))


def register_scene_properties():
    bpy.types.Scene.paragraph = PointerProperty(type=ParagraphSettings)


def unregister_scene_properties():
    del bpy.types.Scene.paragraph


classes = (ParagraphSettings,)
