"""uv.paragraph_unwrap in headless Blender: a UV map per loop inside the unit square, seams equal
to the atlas's seam edges, no flipped triangles in the read-back UVs, Object and Edit Mode, and a
failing run that leaves the mesh as it was."""

import math
import pathlib

import bpy
import numpy as np
import pytest

import paragraph


def activate(obj):
    for other in bpy.context.scene.objects:
        if other is not obj:
            other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj


def upright_torus():
    bpy.ops.mesh.primitive_torus_add(major_segments=48, minor_segments=16, major_radius=1.0,
                                     minor_radius=0.35, rotation=(math.pi / 2, 0.0, 0.0))
    return bpy.context.active_object


def subdivided_cube():
    bpy.ops.mesh.primitive_cube_add(size=2.0)
    obj = bpy.context.active_object
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.mesh.subdivide(number_cuts=6)
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def uv_sphere():
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16)
    return bpy.context.active_object


DATA = pathlib.Path(__file__).resolve().parents[1] / "data"


def off_object(name):
    """A plain OFF file of tests/data as a Blender object, its polygons kept."""
    records = [line.split("#")[0].split() for line in (DATA / name).read_text().splitlines()]
    records = [r for r in records if r]
    assert records[0] == ["OFF"]
    nv, nf = int(records[1][0]), int(records[1][1])
    verts = [tuple(map(float, r[:3])) for r in records[2 : 2 + nv]]
    faces = [tuple(map(int, r[1 : 1 + int(r[0])])) for r in records[2 + nv : 2 + nv + nf]]
    from test_addon import object_from_data
    return object_from_data(name, verts, faces)


def non_manifold_object():
    mesh = bpy.data.meshes.new("bad")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)], [],
                     [(0, 1, 2), (1, 0, 3), (0, 1, 4)])
    mesh.update()
    obj = bpy.data.objects.new("bad", mesh)
    bpy.context.scene.collection.objects.link(obj)
    mesh.uv_layers.new(name="UVMap")
    layer = mesh.uv_layers["UVMap"]
    layer.data.foreach_set("uv", np.linspace(0, 1, 2 * len(mesh.loops), dtype=np.float32))
    mesh.edges[0].use_seam = True
    return activate(obj)


def loop_uvs(mesh, name):
    layer = mesh.uv_layers[name]
    uv = np.empty(2 * len(layer.data), dtype=np.float32)
    layer.data.foreach_get("uv", uv)
    return uv.reshape(-1, 2)


def seams(mesh):
    s = np.empty(len(mesh.edges), dtype=bool)
    mesh.edges.foreach_get("use_seam", s)
    return s


def mesh_state(obj):
    """Vertices, loops, edges, every UV map and the seams, as bytes."""
    mesh = obj.data
    co = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    loops = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", loops)
    layers = [(layer.name, loop_uvs(mesh, layer.name).tobytes()) for layer in mesh.uv_layers]
    active = mesh.uv_layers.active.name if mesh.uv_layers.active else None
    groups = [g.name for g in obj.vertex_groups]
    return (co.tobytes(), loops.tobytes(), seams(mesh).tobytes(), layers, active, groups,
            sorted(a.name for a in mesh.attributes), obj.mode)


def triangles_and_corners(obj):
    """World positions, loop triangles and their loops, as the operator reads them."""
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
    loops = np.empty(3 * k, dtype=np.int32)
    mesh.loop_triangles.foreach_get("loops", loops)
    return pos, tris.reshape(k, 3), loops


def execute_unwrap(addon, **settings):
    """Runs the unwrap operator's execute on the active object with its default settings but
    `settings`, through a stand-in for the operator, and returns (status, reports): bpy.ops
    would turn an ERROR report into an exception and swallow the others."""
    reports = []

    class Operator:
        pass

    op = Operator()
    for name, prop in addon.props.unwrap_operator_properties().items():
        setattr(op, name, prop.keywords.get("default", ""))
    op.uv_name = "ParaGraph"
    for name, value in settings.items():
        setattr(op, name, value)
    op.report = lambda kind, message: reports.append((kind, message))
    return addon.operators_uv.UV_OT_paragraph_unwrap.execute(op, bpy.context), reports


def check_unwrapped(obj, name="ParaGraph", expect_charts=None):
    mesh = obj.data
    assert name in mesh.uv_layers
    assert mesh.uv_layers.active.name == name
    uv = loop_uvs(mesh, name)
    assert len(uv) == len(mesh.loops)
    assert np.all(np.isfinite(uv)) and uv.min() >= 0.0 and uv.max() <= 1.0
    pos, tris, loops = triangles_and_corners(obj)
    corner_uv = uv[loops].astype(np.float64)
    measured = paragraph.measure_distortion(pos, tris, corner_uv)
    assert measured["flipped"] == 0 and measured["degenerate"] == 0
    # The seams marked are exactly the atlas's seam edges (same segmentation, recomputed).
    ids = np.empty(len(tris), dtype=np.int32)
    mesh.loop_triangles.foreach_get("polygon_index", ids)
    result = paragraph.unwrap(pos, tris, ids, axis=(0.0, 0.0, 1.0))
    edges = np.empty(2 * len(mesh.edges), dtype=np.int32)
    mesh.edges.foreach_get("vertices", edges)
    marked = {tuple(sorted(e)) for e in edges.reshape(-1, 2)[seams(mesh)].tolist()}
    expected = set(map(tuple, result.seam_edges.tolist()))
    assert len(marked) > 0
    assert marked == expected
    if expect_charts is not None:
        assert len(result.charts) == expect_charts
    return result


def test_registered(addon):
    assert hasattr(bpy.types, "UV_OT_paragraph_unwrap")
    assert bpy.ops.uv.paragraph_unwrap.get_rna_type().name == "Para-Graph Unwrap"
    entries = [f.__name__ for f in bpy.types.VIEW3D_MT_uv_map._dyn_ui_initialize()]
    assert "_uv_menu_entry" in entries


def test_torus(scene):
    obj = upright_torus()
    assert bpy.ops.uv.paragraph_unwrap() == {"FINISHED"}
    result = check_unwrapped(obj)
    assert result.segmentation.cycles == 1


@pytest.mark.parametrize("make", [subdivided_cube, uv_sphere])
def test_quad_meshes(scene, make):
    obj = make()
    assert any(p.loop_total == 4 for p in obj.data.polygons)
    assert bpy.ops.uv.paragraph_unwrap() == {"FINISHED"}
    check_unwrapped(obj)


def test_quad_mesh_whose_handles_are_cut(scene):
    # Coarse quads of genus 2 with 3 holes, each handle only a few polygons around: contours
    # cannot split them, so the segmentation cuts them along cycles with a strip of whole
    # polygons beside each (until handle cuts kept clear of their region's loops, one handle
    # was left to the chart). Every loop gets one uv.
    obj = off_object("double-torus-3-holes.off")
    assert sum(p.loop_total > 3 for p in obj.data.polygons) > 150
    assert bpy.ops.uv.paragraph_unwrap() == {"FINISHED"}
    result = check_unwrapped(obj)
    assert result.segmentation.cycles == 2
    assert not result.segmentation.check()
    assert any("cut a handle" in note for note in result.segmentation.notes)


def test_wireframe_of_quads(scene):
    # The Wireframe modifier's struts are a few quads around: the segmentation leaves handles
    # in a primitive that no contour splits, and its chart is replaced by disks grown on it,
    # each quad whole in one of them (every loop gets one uv).
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2)
    obj = bpy.context.object
    obj.modifiers.new("wire", "WIREFRAME").thickness = 0.03
    bpy.ops.object.modifier_apply(modifier="wire")
    assert all(p.loop_total == 4 for p in obj.data.polygons)
    assert bpy.ops.uv.paragraph_unwrap() == {"FINISHED"}
    result = check_unwrapped(obj)
    assert any("disk charts of bounded curvature instead" in note for note in result.notes)
    assert result.total["l2_normalized"] < 1.25


def test_quad_with_three_corners_in_a_line(scene):
    # Blender splits the quad along its straight side, into a triangle of zero area that the
    # segmentation refuses (CGAL's mpi.off failed so); the add-on triangulates it again.
    from test_addon import object_from_data
    obj = object_from_data("straight", [(0, 0, 0), (1, 0, 0), (2, 0, 0), (2, 1, 0), (1, 1, 0), (0, 1, 0)],
                           [(0, 1, 2, 4), (2, 3, 4), (0, 4, 5)])
    obj.data.calc_loop_triangles()
    assert [0, 1, 2] in [sorted(t.vertices) for t in obj.data.loop_triangles]  # the flat one
    assert bpy.ops.uv.paragraph_unwrap() == {"FINISHED"}
    uv = loop_uvs(obj.data, "ParaGraph").astype(np.float64)
    polygon = obj.data.polygons[0]
    corners = uv[polygon.loop_start:polygon.loop_start + 4]
    x, y = corners[:, 0], corners[:, 1]
    area = 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert area > 0  # the quad maps counter-clockwise, its straight side still straight-ish
    assert bpy.ops.mesh.paragraph_segment() == {"FINISHED"}


def test_seam_pairs_map_to_mesh_edges(scene, addon):
    from addon import operators_uv
    mesh = subdivided_cube().data
    edges = np.empty(2 * len(mesh.edges), dtype=np.int32)
    mesh.edges.foreach_get("vertices", edges)
    edges = edges.reshape(-1, 2)
    chosen = np.array([7, 3, 40, 3])  # in any order, one twice, pairs either way round
    pairs = edges[chosen]
    pairs[1] = pairs[1][::-1]
    identity = np.arange(len(mesh.vertices))
    found = operators_uv.plan_seam_edges(mesh, pairs, identity)
    assert found.tolist() == [3, 7, 40]
    # A pair that is no edge (a face diagonal of the subdivided cube) is refused, naming it.
    face = mesh.polygons[0].vertices
    with pytest.raises(ValueError, match=rf"seam \({face[0]}, {face[2]}\) is not an edge"):
        operators_uv.plan_seam_edges(mesh, np.array([edges[7], [face[0], face[2]]]), identity)
    assert len(operators_uv.plan_seam_edges(mesh, np.zeros((0, 2), dtype=np.int32), identity)) == 0


def test_edit_mode_and_existing_seams(scene):
    obj = upright_torus()
    obj.data.uv_layers.new(name="UVMap")
    obj.data.edges[0].use_seam = True
    bpy.ops.object.mode_set(mode="EDIT")
    assert bpy.ops.uv.paragraph_unwrap(uv_name="Atlas") == {"FINISHED"}
    assert obj.mode == "EDIT"
    bpy.ops.object.mode_set(mode="OBJECT")
    assert "UVMap" in obj.data.uv_layers and "Atlas" in obj.data.uv_layers
    assert obj.data.edges[0].use_seam  # kept: clear_seams is off
    # With clear_seams the marked seams are exactly ours.
    assert bpy.ops.uv.paragraph_unwrap(uv_name="Atlas", clear_seams=True) == {"FINISHED"}
    check_unwrapped(obj, name="Atlas")


def test_write_groups(scene):
    obj = upright_torus()
    assert bpy.ops.uv.paragraph_unwrap(write_groups=True) == {"FINISHED"}
    names = [g.name for g in obj.vertex_groups]
    assert names and all(n.startswith("PG_") for n in names)
    assert "paragraph_primitive" in obj.data.attributes


def test_failure_leaves_mesh_untouched(scene, addon):
    obj = non_manifold_object()
    before = mesh_state(obj)
    with pytest.raises(RuntimeError, match="non-manifold"):
        bpy.ops.uv.paragraph_unwrap(clear_seams=True, write_groups=True)
    assert mesh_state(obj) == before
    # The return value, seen through execute (bpy.ops turns the ERROR report into an exception).
    status, reports = execute_unwrap(addon, clear_seams=True, write_groups=True)
    assert status == {"CANCELLED"}
    assert reports and reports[0][0] == {"ERROR"} and "manifold" in reports[0][1]
    # ... and says where Blender shows the defect.
    assert "Select All by Trait > Non Manifold" in reports[0][1]
    assert mesh_state(obj) == before


def test_reversed_polygons_are_reported(scene, addon):
    # Polygons wound against their neighbours are turned round for the segmentation; in their own
    # winding their UVs are then mirrored, which the operator says, naming the first.
    obj = subdivided_cube()
    flipped = [5, 17, 40]
    for i in flipped:
        obj.data.polygons[i].flip()
    obj.data.update()
    status, reports = execute_unwrap(addon)
    assert status == {"FINISHED"}
    warnings = [m for kind, m in reports if kind == {"WARNING"}]
    assert len(warnings) == 1 and "3 polygons (first 5) wound against their neighbours" in warnings[0]
    pos, tris, loops = triangles_and_corners(obj)
    measured = paragraph.measure_distortion(pos, tris, loop_uvs(obj.data, "ParaGraph")[loops].astype(np.float64))
    assert measured["flipped"] == 2 * len(flipped)  # the quads' triangles, and only those
    for i in flipped:  # turned back: nothing to say
        obj.data.polygons[i].flip()
    obj.data.update()
    status, reports = execute_unwrap(addon)
    assert status == {"FINISHED"} and not [m for kind, m in reports if kind == {"WARNING"}]


def test_bad_uv_name_changes_nothing(scene):
    obj = upright_torus()
    before = mesh_state(obj)
    with pytest.raises(RuntimeError, match="no UV map name"):
        bpy.ops.uv.paragraph_unwrap(uv_name="")
    assert mesh_state(obj) == before


def test_panel_and_uv_menu_draw(scene, addon):
    from test_addon import RecordingLayout  # the stand-in for UILayout

    upright_torus()
    log, menu_log = [], []

    class Panel:
        layout = RecordingLayout(log)

    addon.ui.VIEW3D_PT_paragraph_unwrap.draw(Panel(), bpy.context)
    assert ("operator", "uv.paragraph_unwrap") in log
    drawn = {entry[1] for entry in log if entry[0] == "prop"}
    assert drawn == set(addon.props.unwrap_properties())
    assert not any(entry[0] == "inactive" for entry in log)
    # The stretch threshold only applies to relaxed charts: greyed out without relaxation.
    bpy.context.scene.paragraph.relax = False
    log.clear()
    addon.ui.VIEW3D_PT_paragraph_unwrap.draw(Panel(), bpy.context)
    assert [entry[1] for entry in log if entry[0] == "inactive"] == ["stretch_threshold"]
    bpy.context.scene.paragraph.relax = True

    class Menu:
        layout = RecordingLayout(menu_log)

    addon.ui._uv_menu_entry(Menu(), bpy.context)
    assert ("operator", "uv.paragraph_unwrap") in menu_log
    assert bpy.types.VIEW3D_MT_uv_map in addon.ui.UV_MENUS


def uv_islands(mesh, name="ParaGraph"):
    """Connected components of loops joined by their polygon, or by one vertex and an
    identical uv."""
    uv = loop_uvs(mesh, name)
    vertex = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", vertex)
    parent = list(range(len(mesh.loops)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def join(a, b):
        parent[find(a)] = find(b)

    for p in mesh.polygons:
        for k in range(1, p.loop_total):
            join(p.loop_start, p.loop_start + k)
    first = {}
    for i in range(len(mesh.loops)):
        key = (int(vertex[i]), float(uv[i, 0]), float(uv[i, 1]))
        if key in first:
            join(i, first[key])
        else:
            first[key] = i
    return len({find(i) for i in range(len(mesh.loops))})


def test_chart_layouts(scene):
    # Auto keeps the torus in one island; per primitive gives one island per primitive.
    obj = upright_torus()
    assert bpy.ops.uv.paragraph_unwrap() == {"FINISHED"}
    assert uv_islands(obj.data) == 1
    assert bpy.ops.uv.paragraph_unwrap(charts="PRIMITIVES", clear_seams=True) == {"FINISHED"}
    pos, tris, _ = triangles_and_corners(obj)
    primitives = len(paragraph.segment(pos, tris, axis=(0.0, 0.0, 1.0)).primitives)
    assert uv_islands(obj.data) == primitives > 1
