"""The Para-Graph add-on in headless Blender: vertex groups, the face attribute, quads and n-gons
kept whole, and a failing run that leaves the mesh byte-identical."""

import math
import re

import bpy
import numpy as np
import pytest

import paragraph

GROUP = re.compile(r"^PG_(cone|cylinder|body)_(\d+)$")


# ----------------------------------------------------------------------------- helpers


def activate(obj):
    for other in bpy.context.scene.objects:
        if other is not None and other is not obj:
            other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj


def upright_torus(major_segments=48, minor_segments=16):
    bpy.ops.mesh.primitive_torus_add(major_segments=major_segments,
                                     minor_segments=minor_segments,
                                     major_radius=1.0, minor_radius=0.35,
                                     rotation=(math.pi / 2, 0.0, 0.0))
    return bpy.context.active_object


def object_from_data(name, vertices, faces):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(vertices, [], faces)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return activate(obj)


def membership(obj):
    """bool (num_vertices, num_groups): vertex v is in group g (weight > 0)."""
    mesh = obj.data
    table = np.zeros((len(mesh.vertices), len(obj.vertex_groups)), dtype=bool)
    for v in mesh.vertices:
        for g in v.groups:
            if g.weight > 0:
                table[v.index, g.group] = True
    return table


def face_labels(mesh):
    attribute = mesh.attributes["paragraph_primitive"]
    values = np.empty(len(attribute.data), dtype=np.int32)
    attribute.data.foreach_get("value", values)
    return attribute, values


def world_arrays(obj):
    mesh = obj.data
    n = len(mesh.vertices)
    co = np.empty(3 * n)
    mesh.vertices.foreach_get("co", co)
    m = np.array(obj.matrix_world)
    pos = co.reshape(n, 3) @ m[:3, :3].T + m[:3, 3]
    mesh.calc_loop_triangles()
    k = len(mesh.loop_triangles)
    tris = np.empty(3 * k, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", tris)
    ids = np.empty(k, dtype=np.int32)
    mesh.loop_triangles.foreach_get("polygon_index", ids)
    return pos, tris.reshape(k, 3), ids


def polygon_vertices(mesh):
    loops = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", loops)
    starts = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    totals = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    return [loops[s:s + t] for s, t in zip(starts, totals)]


def assert_consistent(obj):
    """PG_ groups well named, every vertex in a group, every polygon's label a group holding
    all its vertices. Returns {primitive id: type}."""
    mesh = obj.data
    names = [g.name for g in obj.vertex_groups]
    pg = {int(GROUP.match(n).group(2)): (GROUP.match(n).group(1), i)
          for i, n in enumerate(names) if GROUP.match(n)}
    assert len(pg) == len([n for n in names if n.startswith("PG_")])
    assert sorted(pg) == list(range(len(pg)))
    table = membership(obj)
    pg_columns = [i for _, i in pg.values()]
    assert table[:, pg_columns].any(axis=1).all(), "a vertex is in no PG_ group"
    attribute, labels = face_labels(mesh)
    assert attribute.domain == "FACE" and attribute.data_type == "INT"
    assert len(labels) == len(mesh.polygons)
    assert labels.min() >= 0 and labels.max() < len(pg)
    polygons = polygon_vertices(mesh)
    for p, verts in enumerate(polygons):
        column = pg[int(labels[p])][1]
        assert table[verts, column].all(), f"polygon {p} not inside group of primitive {labels[p]}"
    # Each group is exactly the vertices of its polygons.
    for pid, (_, column) in pg.items():
        expected = np.zeros(len(mesh.vertices), dtype=bool)
        for p in np.flatnonzero(labels == pid):
            expected[polygons[p]] = True
        np.testing.assert_array_equal(table[:, column], expected)
    return {pid: t for pid, (t, _) in pg.items()}


ATTRIBUTE_LAYOUT = {  # data_type -> (field, components, numpy dtype) for foreach_get
    "FLOAT": ("value", 1, np.float32), "INT": ("value", 1, np.int32),
    "INT8": ("value", 1, np.int32), "BOOLEAN": ("value", 1, bool),
    "FLOAT_VECTOR": ("vector", 3, np.float32), "FLOAT2": ("vector", 2, np.float32),
    "INT32_2D": ("value", 2, np.int32), "FLOAT_COLOR": ("color", 4, np.float32),
    "BYTE_COLOR": ("color", 4, np.float32), "QUATERNION": ("value", 4, np.float32),
}


def snapshot(obj):
    """Everything the operator could touch, as bytes: every attribute (positions, topology,
    selection, ours), the vertex groups and their weights."""
    mesh = obj.data
    attributes = []
    for a in mesh.attributes:
        field, width, dtype = ATTRIBUTE_LAYOUT[a.data_type]
        values = np.empty(len(a.data) * width, dtype=dtype)
        a.data.foreach_get(field, values)
        attributes.append((a.name, a.domain, a.data_type, values.tobytes()))
    groups = [(g.name, g.index) for g in obj.vertex_groups]
    weights = [tuple((g.group, g.weight) for g in v.groups) for v in mesh.vertices]
    return (sorted(attributes), groups, weights, len(mesh.vertices), len(mesh.edges),
            len(mesh.polygons), obj.mode)


# ----------------------------------------------------------------------------- tests


def test_registered(addon):
    assert hasattr(bpy.types, "MESH_OT_paragraph_segment")
    assert "paragraph_segment" in dir(bpy.ops.mesh)
    assert hasattr(bpy.context.scene, "paragraph")
    assert addon.operators.paragraph is paragraph
    assert set(bpy.types.MESH_OT_paragraph_segment.bl_options) == {"REGISTER", "UNDO"}


def test_upright_torus(scene):
    obj = upright_torus()
    assert bpy.ops.mesh.paragraph_segment(field="HEIGHT", axis="Z") == {"FINISHED"}
    types = assert_consistent(obj)
    counts = {t: list(types.values()).count(t) for t in ("cone", "cylinder", "body")}
    assert counts == {"cone": 2, "cylinder": 2, "body": 2}
    # The add-on agrees with the module on the same world-space arrays.
    pos, tris, ids = world_arrays(obj)
    seg = paragraph.segment(pos, tris, ids, field="height", axis="z")
    assert seg.counts == counts and seg.cycles == 1
    _, labels = face_labels(obj.data)
    labels_from_module = np.full(len(obj.data.polygons), -1)
    labels_from_module[ids] = seg.primitive_of_face
    np.testing.assert_array_equal(labels, labels_from_module)


@pytest.mark.parametrize("field", ["HEIGHT", "DISTANCE", "GEODESIC", "INTEGRAL_GEODESIC",
                                   "CURVATURE_EXTREMA"])
def test_quads_and_ngons_stay_whole(scene, field):
    # Quads on the side, 32-gons on the caps: every polygon gets one label holding all its
    # vertices (checked by assert_consistent), whatever the field.
    bpy.ops.mesh.primitive_cylinder_add(vertices=32, depth=3.0, end_fill_type="NGON")
    obj = bpy.context.active_object
    assert bpy.ops.mesh.paragraph_segment(field=field, levels=12) == {"FINISHED"}
    types = assert_consistent(obj)
    # A genus-0 closed surface: at least a minimum and a maximum, hence two cones.
    assert list(types.values()).count("cone") >= 2


def test_rerun_replaces_groups_and_keeps_others(scene):
    obj = upright_torus()
    keep = obj.vertex_groups.new(name="keep")
    keep.add([0, 1, 2], 0.25, "REPLACE")
    assert bpy.ops.mesh.paragraph_segment(levels=16) == {"FINISHED"}
    assert bpy.ops.mesh.paragraph_segment(field="GEODESIC", levels=4) == {"FINISHED"}
    assert_consistent(obj)
    assert obj.vertex_groups.get("keep") is not None
    assert [g.weight for g in obj.data.vertices[1].groups if g.group == keep.index] == [0.25]
    assert len([a for a in obj.data.attributes if a.name == "paragraph_primitive"]) == 1


def test_edit_mode(scene):
    obj = upright_torus()
    bpy.ops.object.mode_set(mode="EDIT")
    assert bpy.ops.mesh.paragraph_segment() == {"FINISHED"}
    assert obj.mode == "EDIT"
    bpy.ops.object.mode_set(mode="OBJECT")
    assert_consistent(obj)


def test_custom_field_from_attribute_and_group(scene):
    obj = upright_torus()
    mesh = obj.data
    co = np.empty(3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", co)
    y = co.reshape(-1, 3)[:, 1]  # local y is world z after the rotation
    attribute = mesh.attributes.new("height", "FLOAT", "POINT")
    attribute.data.foreach_set("value", y.astype(np.float32))
    assert bpy.ops.mesh.paragraph_segment(field="CUSTOM", custom_source="ATTRIBUTE",
                                          custom_name="height") == {"FINISHED"}
    types = assert_consistent(obj)
    assert sorted(types.values()).count("cone") == 2
    # The same field as a vertex group (weights in [0, 1]).
    group = obj.vertex_groups.new(name="weights")
    w = (y - y.min()) / (y.max() - y.min())
    for value in np.unique(np.round(w, 3)):
        group.add(np.flatnonzero(np.round(w, 3) == value).tolist(), float(value), "REPLACE")
    assert bpy.ops.mesh.paragraph_segment(field="CUSTOM", custom_source="VERTEX_GROUP",
                                          custom_name="weights") == {"FINISHED"}
    assert_consistent(obj)


def test_exact_mode_makes_a_new_object(scene):
    obj = upright_torus()
    before = snapshot(obj)
    assert bpy.ops.mesh.paragraph_segment(boundary="EXACT") == {"FINISHED"}
    assert snapshot(obj) == before
    new = bpy.data.objects[obj.name + ".paragraph"]
    assert len(new.data.polygons) >= len(obj.data.loop_triangles)
    assert_consistent(new)


def non_manifold_object():
    obj = object_from_data("bad", [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)],
                           [(0, 1, 2), (1, 0, 3), (0, 1, 4)])
    group = obj.vertex_groups.new(name="PG_cone_0")  # an old result must survive a failure
    group.add([0, 1], 1.0, "REPLACE")
    attribute = obj.data.attributes.new("paragraph_primitive", "INT", "FACE")
    attribute.data.foreach_set("value", np.array([7, 8, 9], dtype=np.int32))
    return obj


def test_failure_leaves_mesh_untouched(scene):
    obj = non_manifold_object()
    before = snapshot(obj)
    with pytest.raises(RuntimeError, match="non-manifold"):
        bpy.ops.mesh.paragraph_segment()
    assert snapshot(obj) == before


def test_failure_returns_cancelled(scene, addon):
    # bpy.ops turns an ERROR report into RuntimeError; call execute to see the return value.
    obj = non_manifold_object()
    before = snapshot(obj)
    reports = []

    class Fake:
        pass

    op = Fake()
    for name, value in (("field", "HEIGHT"), ("axis", "Z"), ("axis_vector", (0, 0, 1)),
                        ("space", "WORLD"), ("levels", 16), ("base_points", 24),
                        ("boundary", "EDGES"), ("custom_source", "VERTEX_GROUP"),
                        ("custom_name", "")):
        setattr(op, name, value)
    op.report = lambda kind, message: reports.append((kind, message))
    result = addon.operators.MESH_OT_paragraph_segment.execute(op, bpy.context)
    assert result == {"CANCELLED"}
    assert reports and reports[0][0] == {"ERROR"} and "manifold" in reports[0][1]
    assert "Select All by Trait > Non Manifold" in reports[0][1]
    assert snapshot(obj) == before


def test_a_degenerate_polygon_is_named_with_the_command_that_removes_it(scene, addon):
    # A 2x2 grid and, beside it, a triangle of three collinear corners (polygon 4, triangle 8).
    verts = [(x, y, 0) for y in range(3) for x in range(3)] + [(5, 0, 0), (6, 0, 0), (7, 0, 0)]
    quads = [(0, 1, 4, 3), (1, 2, 5, 4), (3, 4, 7, 6), (4, 5, 8, 7), (9, 10, 11)]
    obj = object_from_data("flat", verts, quads)
    before = snapshot(obj)
    with pytest.raises(RuntimeError, match=r"degenerate face: 1 face \(first: 8 \(polygon 4\)\).*"
                                           r"Mesh > Clean Up > Degenerate Dissolve"):
        bpy.ops.mesh.paragraph_segment()
    assert snapshot(obj) == before
    # A failure without a Blender command is reported as it is.
    assert addon.operators.error_report(ValueError("no attribute 'x'")) == "Para-Graph: no attribute 'x'"


def test_missing_custom_source_is_an_error(scene):
    obj = upright_torus()
    before = snapshot(obj)
    with pytest.raises(RuntimeError, match="no attribute 'nothing'"):
        bpy.ops.mesh.paragraph_segment(field="CUSTOM", custom_source="ATTRIBUTE",
                                       custom_name="nothing")
    with pytest.raises(RuntimeError, match="no vertex group 'nothing'"):
        bpy.ops.mesh.paragraph_segment(field="CUSTOM", custom_source="VERTEX_GROUP",
                                       custom_name="nothing")
    assert snapshot(obj) == before


def test_missing_native_module_is_reported(scene, addon, monkeypatch):
    obj = upright_torus()
    before = snapshot(obj)
    monkeypatch.setattr(addon.operators, "paragraph", None)
    monkeypatch.setattr(addon.operators, "NATIVE_IMPORT_ERROR", "No module named 'paragraph'")
    with pytest.raises(RuntimeError, match="native module"):
        bpy.ops.mesh.paragraph_segment()
    assert snapshot(obj) == before


class RecordingLayout:
    """Stands in for bpy.types.UILayout (which cannot be built headless): checks that every
    property drawn exists and records the operators placed."""

    def __init__(self, log):
        self.log = log
        self.enabled = True
        self.active = True
        self.use_property_split = False
        self.use_property_decorate = True

    def prop(self, data, name, **kw):
        assert name in data.bl_rna.properties, name
        self.log.append(("prop", name))
        if not self.active:
            self.log.append(("inactive", name))

    def prop_search(self, data, name, search_data, search_name, **kw):
        assert name in data.bl_rna.properties and hasattr(search_data, search_name)
        self.log.append(("prop_search", name, search_name))

    def operator(self, idname, **kw):
        self.log.append(("operator", idname))

        class Properties:
            pass

        return Properties()

    def column(self, **kw):
        return self

    def row(self, **kw):
        return RecordingLayout(self.log)

    def separator(self, **kw):
        self.log.append(("separator",))


@pytest.mark.parametrize("field", ["HEIGHT", "INTEGRAL_GEODESIC", "CUSTOM"])
def test_panel_and_menu_draw(scene, addon, field):
    obj = upright_torus()
    settings = bpy.context.scene.paragraph
    settings.field = field
    settings.axis = "CUSTOM"
    settings.levels = 5
    log = []

    class Panel:
        layout = RecordingLayout(log)

    bpy.types.VIEW3D_PT_paragraph.draw(Panel(), bpy.context)
    assert ("operator", "mesh.paragraph_segment") in log
    drawn = {entry[1] for entry in log if entry[0].startswith("prop")}
    assert {"field", "levels", "boundary", "space"} <= drawn
    expected = {"HEIGHT": "axis_vector", "INTEGRAL_GEODESIC": "base_points",
                "CUSTOM": "custom_name"}[field]
    assert expected in drawn
    assert bpy.types.VIEW3D_PT_paragraph.bl_category == "Para-Graph"

    menu_log = []

    class Menu:
        layout = RecordingLayout(menu_log)

    addon.ui._menu_entry(Menu(), bpy.context)
    assert ("operator", "mesh.paragraph_segment") in menu_log

    class Target:
        pass

    target = Target()
    addon.props.copy_settings(settings, target)
    assert target.levels == 5 and target.field == field and obj is bpy.context.active_object


def test_busy_cursor_is_restored_when_the_body_fails(addon):
    """The operators show the wait cursor while they run (seconds on a large mesh); an error
    must still give the cursor back. Without a window nothing is done."""
    from addon import blender_io

    calls = []

    class Window:
        def cursor_modal_set(self, cursor):
            calls.append(("set", cursor))

        def cursor_modal_restore(self):
            calls.append(("restore",))

    class Context:
        window = Window()

    with pytest.raises(RuntimeError):
        with blender_io.busy_cursor(Context()):
            raise RuntimeError("the native call failed")
    assert calls == [("set", "WAIT"), ("restore",)]

    class NoWindow:
        window = None

    for context in (NoWindow(), bpy.context):  # the bpy module's own window takes the cursor too
        with blender_io.busy_cursor(context):
            pass
