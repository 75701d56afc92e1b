"""Properties of the paragraph Python module on shapes built in numpy and on real meshes.

Run with PYTHONPATH=<build>/python:<repo>.
"""

import json
import math
import pathlib

import numpy as np
import pytest

import paragraph

DATA = pathlib.Path(__file__).resolve().parent.parent / "data"


# ----------------------------------------------------------------------------- shapes


def uv_sphere(rings=12, segments=24, radius=1.0):
    """Closed sphere: two poles and `rings - 1` latitude rings."""
    pos = [(0.0, 0.0, radius)]
    for i in range(1, rings):
        theta = math.pi * i / rings
        for j in range(segments):
            phi = 2 * math.pi * j / segments
            pos.append((radius * math.sin(theta) * math.cos(phi),
                        radius * math.sin(theta) * math.sin(phi), radius * math.cos(theta)))
    pos.append((0.0, 0.0, -radius))
    south = len(pos) - 1

    def ring(i, j):
        return 1 + (i - 1) * segments + j % segments

    tris = []
    for j in range(segments):
        tris.append((0, ring(1, j), ring(1, j + 1)))
        tris.append((south, ring(rings - 1, j + 1), ring(rings - 1, j)))
    for i in range(1, rings - 1):
        for j in range(segments):
            a, b = ring(i, j), ring(i, j + 1)
            c, d = ring(i + 1, j), ring(i + 1, j + 1)
            tris += [(a, c, d), (a, d, b)]
    return np.array(pos), np.array(tris, dtype=np.int32)


def torus_quads(nu=32, nv=16, major=1.0, minor=0.35, upright=True):
    """Torus as a quad grid; upright: the symmetry axis is y, so f = z has 4 critical points.

    Returns positions and quads (k, 4)."""
    u = 2 * np.pi * np.arange(nu) / nu
    v = 2 * np.pi * np.arange(nv) / nv
    uu, vv = np.meshgrid(u, v, indexing="ij")
    # A small tilt keeps the two saddles at different heights (a generic height function).
    x = (major + minor * np.cos(vv)) * np.cos(uu)
    z = (major + minor * np.cos(vv)) * np.sin(uu + 0.01)
    y = minor * np.sin(vv)
    if not upright:
        y, z = z, y
    pos = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    idx = np.arange(nu * nv).reshape(nu, nv)
    a = idx
    b = np.roll(idx, -1, axis=0)
    c = np.roll(np.roll(idx, -1, axis=0), -1, axis=1)
    d = np.roll(idx, -1, axis=1)
    quads = np.stack([a, b, c, d], axis=-1).reshape(-1, 4)
    return pos, quads


def triangulate_quads(quads):
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    ids = np.concatenate([np.arange(len(quads)), np.arange(len(quads))]).astype(np.int32)
    return tris.astype(np.int32), ids


def vertical_torus(**kw):
    pos, quads = torus_quads(**kw)
    tris, _ = triangulate_quads(quads)
    return pos, tris


def open_cylinder(rings=10, segments=24, radius=0.5, height=2.0):
    pos = []
    for i in range(rings + 1):
        for j in range(segments):
            phi = 2 * math.pi * j / segments
            pos.append((radius * math.cos(phi), radius * math.sin(phi), height * i / rings))
    tris = []
    for i in range(rings):
        for j in range(segments):
            a = i * segments + j
            b = i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            tris += [(a, b, d), (a, d, c)]
    return np.array(pos), np.array(tris, dtype=np.int32)


def two_components():
    sp, st = uv_sphere()
    tp, tt = vertical_torus()
    tp = tp + np.array([4.0, 0.0, 0.0])
    return np.concatenate([sp, tp]), np.concatenate([st, tt + len(sp)]).astype(np.int32)


def euler_characteristic(triangles):
    t = np.asarray(triangles)
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    e = len(np.unique(edges, axis=0))
    v = len(np.unique(t))
    return v - e + len(t)


def assert_valid_segmentation(seg, num_faces, chi):
    prims = seg.primitives
    pof = seg.primitive_of_face
    assert pof.dtype == np.int32 and pof.shape == (num_faces,)
    faces = np.concatenate([p["faces"] for p in prims])
    # Every face in exactly one primitive, and primitive_of_face agrees.
    np.testing.assert_array_equal(np.sort(faces), np.arange(num_faces))
    for p in prims:
        assert p["faces"].dtype == np.int32
        assert np.all(pof[p["faces"]] == p["id"])
        k = len(p["loops"])
        expected = {1: "cone", 2: "cylinder"}.get(k, "body")
        assert p["type"] == expected, (p["id"], k, p["type"])
        assert p["genus"] == 0
    assert sum(2 - len(p["loops"]) for p in prims) == chi
    assert seg.check() == []


# ----------------------------------------------------------------------------- shapes in code


def test_sphere_gives_two_cones():
    pos, tris = uv_sphere()
    seg = paragraph.segment(pos, tris, field="height", axis="z")
    assert_valid_segmentation(seg, len(tris), 2)
    assert seg.counts == {"cone": 2, "cylinder": 0, "body": 0}
    assert seg.cycles == 0
    assert len(seg.loops) == 1
    loop = seg.loops[0]
    assert {loop["primitive_a"], loop["primitive_b"]} == {0, 1}


def test_vertical_torus_height():
    pos, tris = vertical_torus()
    seg = paragraph.segment(pos, tris, field="height", axis="z")
    assert_valid_segmentation(seg, len(tris), 0)
    assert seg.counts == {"cone": 2, "cylinder": 2, "body": 2}
    assert seg.cycles == 1
    (component,) = seg.components
    assert component["genus"] == 1
    reeb = component["reeb"]
    assert reeb["cycles"] == 1
    kinds = sorted(n["kind"] for n in reeb["nodes"])
    assert kinds.count("saddle") == 2 and "minimum" in kinds and "maximum" in kinds
    for arc in reeb["arcs"]:
        assert 0 <= arc["node_a"] < len(reeb["nodes"]) and 0 <= arc["node_b"] < len(reeb["nodes"])
    # Shape graph: cones and cylinders attach to bodies only (paper, Section 4).
    types = {p["id"]: p["type"] for p in seg.primitives}
    assert len(seg.shape_graph) == 6
    for a, b, _ in seg.shape_graph:
        assert "body" in (types[a], types[b])


def test_field_is_per_vertex_and_follows_axis():
    pos, tris = vertical_torus()
    seg = paragraph.segment(pos, tris, field="height", axis=[0.0, 0.0, 2.0])
    assert seg.field.dtype == np.float64 and seg.field.shape == (len(pos),)
    # Height along z, up to a positive affine map and tie-breaking.
    order = np.argsort(pos[:, 2], kind="stable")
    assert np.corrcoef(seg.field, pos[:, 2])[0, 1] > 0.999
    assert seg.field[order[0]] <= seg.field[order[-1]]


def test_open_cylinder():
    pos, tris = open_cylinder()
    seg = paragraph.segment(pos, tris, field="height", axis="z")
    assert_valid_segmentation(seg, len(tris), 0)
    assert seg.counts["cone"] == 0 and seg.counts["body"] == 0
    assert seg.counts["cylinder"] >= 1
    assert seg.cycles == 0
    boundary = [l for l in seg.loops if l["primitive_b"] == -1]
    assert len(boundary) == 2


def test_two_components():
    pos, tris = two_components()
    seg = paragraph.segment(pos, tris, field="height", axis="z")
    assert_valid_segmentation(seg, len(tris), 2 + 0)
    assert len(seg.components) == 2
    assert seg.cycles == 1
    assert sorted(c["genus"] for c in seg.components) == [0, 1]
    for c in seg.components:
        for pid in c["primitives"]:
            assert seg.primitives[pid]["component"] == c["component"]


def test_accepts_lists_and_other_dtypes():
    pos, tris = uv_sphere(rings=6, segments=8)
    seg = paragraph.segment(pos.astype(np.float32).tolist(), tris.astype(np.int64).tolist(),
                            axis="z")
    assert seg.counts["cone"] == 2
    assert seg.positions.dtype == np.float64 and seg.triangles.dtype == np.int32


@pytest.mark.parametrize("field", paragraph.FIELDS)
def test_every_field_on_a_torus(field):
    pos, tris = vertical_torus()
    kw = {}
    if field == "custom":
        kw["custom_field"] = pos[:, 2] + 0.1 * pos[:, 0]
    if field == "geodesic":
        kw["sources"] = [0]
    seg = paragraph.segment(pos, tris, field=field, **kw)
    assert_valid_segmentation(seg, len(tris), 0)
    assert seg.cycles == 1


def test_exact_boundary_mode_maps_back_to_input():
    pos, tris = vertical_torus()
    seg = paragraph.segment(pos, tris, field="height", axis="z", boundary="exact")
    m = len(seg.triangles)
    assert m >= len(tris)
    assert_valid_segmentation(seg, m, 0)
    src = seg.source_face
    assert src.shape == (m,) and src.min() >= 0 and src.max() < len(tris)
    assert len(np.unique(src)) == len(tris)  # every input face is covered
    sv = seg.source_vertex
    np.testing.assert_array_equal(seg.positions[sv >= 0], pos[sv[sv >= 0]])


def test_quads_are_never_split():
    pos, quads = torus_quads(nu=24, nv=12)
    tris, ids = triangulate_quads(quads)
    for field in ("height", "distance", "geodesic"):
        seg = paragraph.segment(pos, tris, ids, field=field)
        pof = seg.primitive_of_face
        half = len(quads)
        np.testing.assert_array_equal(pof[:half], pof[half:])
        labels, split = seg.polygon_labels()
        assert split == 0
        np.testing.assert_array_equal(labels, pof[:half])


def test_split_primitive():
    pos, tris = vertical_torus()
    seg = paragraph.segment(pos, tris, field="height", axis="z")
    cylinder = next(p for p in seg.primitives if p["type"] == "cylinder")
    f = seg.field[np.unique(seg.triangles[cylinder["faces"]])]
    pieces = seg.split_primitive(cylinder["id"], float(0.5 * (f.min() + f.max())))
    assert pieces[0] == cylinder["id"] and len(pieces) >= 2
    assert_valid_segmentation(seg, len(tris), 0)
    assert seg.counts["cylinder"] >= 3
    with pytest.raises(paragraph.InvalidInputError):
        seg.split_primitive(cylinder["id"], float(seg.field.max() + 1.0))


def test_report_json():
    pos, tris = vertical_torus()
    seg = paragraph.segment(pos, tris, field="height", axis="z")
    report = json.loads(seg.report_json())
    assert isinstance(report, dict)
    text = json.dumps(report)
    assert "cylinder" in text and "body" in text


def test_timings_notes_repr():
    pos, tris = uv_sphere()
    seg = paragraph.segment(pos, tris)
    assert set(seg.timings) == {"validate_ms", "field_ms", "reeb_ms", "primitives_ms"}
    assert all(v >= 0 for v in seg.timings.values())
    assert isinstance(seg.notes, list)
    assert "2 cones" in repr(seg)


# ----------------------------------------------------------------------------- errors


def test_exception_hierarchy():
    assert issubclass(paragraph.InvalidInputError, ValueError)
    assert issubclass(paragraph.InvalidInputError, paragraph.ParagraphError)
    for cls in (paragraph.TopologyError, paragraph.SolverError):
        assert issubclass(cls, RuntimeError) and issubclass(cls, paragraph.ParagraphError)
    assert issubclass(paragraph.IOError, OSError)
    assert issubclass(paragraph.IOError, paragraph.ParagraphError)
    assert paragraph.IOError is not OSError


def _tetra():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    tris = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]], dtype=np.int32)
    return pos, tris


def _non_manifold_edge():
    # Three triangles on the edge (0, 1).
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], dtype=float)
    tris = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]], dtype=np.int32)
    return pos, tris


def _invalid_cases():
    pos, tris = _tetra()
    nan = pos.copy()
    nan[2, 1] = np.nan
    out = tris.copy()
    out[1, 2] = 7
    return {
        "nan": (nan, tris, ("nan", "finite")),
        "out-of-range": (pos, out, ("range", "index")),
        "non-manifold": (*_non_manifold_edge(), ("manifold",)),
        "wrong-shape": (pos[:, :2], tris, ("shape", "(4, 2)")),
        "wrong-triangle-shape": (pos, tris[:, :2], ("shape", "(4, 2)")),
        "empty": (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int32), ("empty",)),
        "float-indices": (pos, tris.astype(float) + 0.5, ("integer",)),
    }


@pytest.mark.parametrize("case", sorted(_invalid_cases()))
def test_invalid_input(case):
    pos, tris, words = _invalid_cases()[case]
    for call in (paragraph.segment, paragraph.validate_mesh):
        with pytest.raises(paragraph.InvalidInputError) as info:
            call(pos, tris)
        assert isinstance(info.value, ValueError)
        message = str(info.value).lower()
        assert any(w in message for w in words), message


def test_mend_flat_polygons():
    # A quad split along its three corners in a line (as Blender may), and a flat triangle of
    # its own: only the quad can be mended, keeping its corners and its rows.
    pos = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0], [3, 0, 0], [4, 0, 0], [5, 0, 0]], float)
    tri = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    ids = np.array([0, 0, 1])
    # Unmended it is refused, the triangle named with its polygon.
    with pytest.raises(paragraph.InvalidInputError, match=r"degenerate face: 1 face \(first: 0 \(polygon 7\)\)"):
        paragraph.validate_mesh(pos, tri[:2], [7, 7])
    mended, changed = paragraph.mend_flat_polygons(pos, tri, ids)
    assert mended.dtype == np.int32 and mended.shape == (3, 3)
    assert changed.tolist() == [0]
    assert sorted(set(mended[:2].ravel().tolist())) == [0, 1, 2, 3]
    assert mended[2].tolist() == [4, 5, 6]
    paragraph.validate_mesh(pos, mended[:2], ids[:2])  # no longer degenerate
    with pytest.raises(paragraph.InvalidInputError, match="polygon_ids"):
        paragraph.mend_flat_polygons(pos, tri, ids[:2])


def test_polygon_ids_of_wrong_size():
    pos, tris = _tetra()
    with pytest.raises(paragraph.InvalidInputError, match="polygon_ids"):
        paragraph.segment(pos, tris, polygon_ids=[0, 1, 2])


@pytest.mark.parametrize("kwargs, name", [
    ({"field": "heat"}, "field"),
    ({"boundary": "smooth"}, "boundary"),
    ({"levels": 0}, "levels"),
    ({"levels": 2.5}, "levels"),
    ({"axis": "w"}, "axis"),
    ({"axis": [0, 0, 0]}, "axis"),
    ({"axis": [1, 2]}, "axis"),
    ({"field": "distance", "axis": "z"}, "axis"),
    ({"field": "distance", "center": [0, 0]}, "center"),
    ({"field": "custom"}, "custom_field"),
    ({"field": "custom", "custom_field": [0.0, 1.0]}, "custom_field"),
    ({"field": "custom", "custom_field": [0.0, 1.0, np.nan, 2.0]}, "custom_field"),
    ({"field": "geodesic", "sources": []}, "sources"),
    ({"base_points": 0, "field": "integral-geodesic"}, "base_points"),
])
def test_bad_options(kwargs, name):
    pos, tris = _tetra()
    with pytest.raises(ValueError, match=name):
        paragraph.segment(pos, tris, **kwargs)


@pytest.mark.parametrize("which", ["positions", "triangles"])
def test_none_for_an_array_is_named(which):
    pos, tris = _tetra()
    args = {"positions": pos, "triangles": tris, which: None}
    with pytest.raises(paragraph.InvalidInputError, match=f"{which} is None, expected an array"):
        paragraph.segment(args["positions"], args["triangles"])


def test_non_finite_custom_field_is_invalid_input():
    pos, tris = _tetra()
    with pytest.raises(paragraph.InvalidInputError, match="custom_field has 1 non-finite values, first at vertex 2"):
        paragraph.segment(pos, tris, field="custom", custom_field=[0.0, 1.0, np.nan, 2.0])


def test_out_of_range_source():
    pos, tris = _tetra()
    with pytest.raises(paragraph.InvalidInputError):
        paragraph.segment(pos, tris, field="geodesic", sources=[99])


def test_read_mesh_missing_file(tmp_path):
    with pytest.raises(paragraph.IOError):
        paragraph.read_mesh(tmp_path / "missing.off")


# ----------------------------------------------------------------------------- real meshes

REAL = [("torus.off", 1), ("eight.off", 2), ("fertility.off", 4)]


def test_read_mesh_arrays():
    pos, tris, ids = paragraph.read_mesh(DATA / "torus.off")
    assert pos.dtype == np.float64 and pos.shape == (1200, 3)
    assert tris.dtype == np.int32 and tris.shape == (2400, 3)
    assert ids.dtype == np.int32 and ids.shape == (2400,)
    assert euler_characteristic(tris) == 0


@pytest.mark.parametrize("name, genus", REAL)
@pytest.mark.parametrize("field", paragraph.FIELDS)
def test_real_mesh_cycles_equal_genus(name, genus, field):
    path = DATA / name
    pos, tris, ids = paragraph.read_mesh(path)
    kw = {}
    if field == "custom":
        kw["custom_field"] = pos @ np.array([0.3, 0.5, 0.8])
    seg = paragraph.segment(pos, tris, ids, field=field, **kw)
    chi = euler_characteristic(tris)
    assert chi == 2 - 2 * genus
    assert_valid_segmentation(seg, len(tris), chi)
    assert seg.cycles == genus
    assert sum(c["genus"] for c in seg.components) == genus
