"""paragraph.unwrap, measure_distortion and atlas_overlaps on shapes built in numpy and on real
meshes: valid atlases (no flips, inside the unit square, no overlaps), one chart per primitive,
quads kept whole, and a flat disk mapped almost isometrically.

Run with PYTHONPATH=<build>/python:<repo>.
"""

import math
import pathlib

import numpy as np
import pytest

import paragraph

DATA = pathlib.Path(__file__).resolve().parent.parent / "data"


# ----------------------------------------------------------------------------- shapes


def flat_disk(rings=8, segments=32, radius=1.0):
    """A planar disk in z = 0: a centre vertex and `rings` concentric rings (Delaunay-like)."""
    pos = [(0.0, 0.0, 0.0)]
    for i in range(1, rings + 1):
        r = radius * i / rings
        for j in range(segments):
            phi = 2 * math.pi * (j + 0.5 * (i % 2)) / segments
            pos.append((r * math.cos(phi), r * math.sin(phi), 0.0))

    def ring(i, j):
        return 1 + (i - 1) * segments + j % segments

    tris = [(0, ring(1, j), ring(1, j + 1)) for j in range(segments)]
    for i in range(1, rings):
        for j in range(segments):
            if i % 2:  # ring i is shifted by half a step
                tris += [(ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)),
                         (ring(i, j), ring(i + 1, j), ring(i + 1, j + 1))]
            else:
                tris += [(ring(i, j), ring(i + 1, j), ring(i, j + 1)),
                         (ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1))]
    tris = np.array(tris, dtype=np.int32)
    pos = np.array(pos)
    # Counter-clockwise seen from +z.
    a, b, c = pos[tris[:, 0]], pos[tris[:, 1]], pos[tris[:, 2]]
    cw = np.cross(b - a, c - a)[:, 2] < 0
    tris[cw] = tris[cw][:, ::-1]
    return pos, tris


def torus_quads(nu=32, nv=16, major=1.0, minor=0.35):
    """Upright torus (symmetry axis y) as quads (k, 4); f = z has four critical points."""
    u = 2 * np.pi * np.arange(nu) / nu
    v = 2 * np.pi * np.arange(nv) / nv
    uu, vv = np.meshgrid(u, v, indexing="ij")
    x = (major + minor * np.cos(vv)) * np.cos(uu)
    z = (major + minor * np.cos(vv)) * np.sin(uu + 0.01)
    y = minor * np.sin(vv)
    pos = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = i * nv + j
    b = ((i + 1) % nu) * nv + j
    c = ((i + 1) % nu) * nv + (j + 1) % nv
    d = i * nv + (j + 1) % nv
    return pos, np.stack([a, b, c, d], axis=-1).reshape(-1, 4)


def triangulate_quads(quads):
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    ids = np.concatenate([np.arange(len(quads)), np.arange(len(quads))]).astype(np.int32)
    return tris.astype(np.int32), ids


def uv_sphere(rings=12, segments=24):
    pos = [(0.0, 0.0, 1.0)]
    for i in range(1, rings):
        theta = math.pi * i / rings
        for j in range(segments):
            phi = 2 * math.pi * j / segments
            pos.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                        math.cos(theta)))
    pos.append((0.0, 0.0, -1.0))
    south = len(pos) - 1

    def ring(i, j):
        return 1 + (i - 1) * segments + j % segments

    tris = []
    for j in range(segments):
        tris.append((0, ring(1, j), ring(1, j + 1)))
        tris.append((south, ring(rings - 1, j + 1), ring(rings - 1, j)))
    for i in range(1, rings - 1):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            tris += [(a, c, d), (a, d, b)]
    return np.array(pos), np.array(tris, dtype=np.int32)


# ----------------------------------------------------------------------------- checks


def assert_valid_atlas(result, positions, triangles, polygon_ids=None):
    seg = result.segmentation
    m = len(seg.triangles)
    uv = result.corner_uv
    assert uv.shape == (3 * m, 2) and uv.dtype == np.float64
    assert np.all(np.isfinite(uv))
    assert uv.min() >= 0.0 and uv.max() <= 1.0, "a corner uv is outside [0, 1]^2"
    # One chart per primitive (or per component in single-chart mode), and the charts
    # partition the faces.
    if all(c["type"] == "component" for c in result.charts):
        assert len(result.charts) == len(seg.components)
    else:
        assert sorted(c["primitive"] for c in result.charts) == list(range(len(seg.primitives)))
    faces = np.concatenate(result.chart_faces)
    assert np.array_equal(np.sort(faces), np.arange(m))
    for c in result.charts:
        if c["type"] != "component":
            assert np.array_equal(np.sort(c["faces"]),
                                  np.sort(seg.primitives[c["primitive"]]["faces"]))
            assert c["type"] == seg.primitives[c["primitive"]]["type"]
        assert c["flipped"] == 0 and c["injective"], c
    assert result.total["flipped"] == 0 and result.total["degenerate"] == 0
    assert not paragraph.atlas_overlaps(uv, result.chart_faces)
    # Independent measurement on the segmented mesh agrees: nothing flipped.
    again = paragraph.measure_distortion(seg.positions, seg.triangles, uv)
    assert again["flipped"] == 0 and again["degenerate"] == 0
    assert again["l2_normalized"] == pytest.approx(result.total["l2_normalized"], rel=1e-9)
    # Seams: vertex pairs u < v that are edges of the segmented mesh.
    seams = result.seam_edges
    assert seams.ndim == 2 and seams.shape[1] == 2 and seams.dtype == np.int32
    assert np.all(seams[:, 0] < seams[:, 1])
    t = seg.triangles
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    edge_set = set(map(tuple, edges.tolist()))
    assert all(tuple(e) in edge_set for e in seams.tolist())
    # The uv is continuous across every edge that is not a seam.
    assert_continuous_off_seams(result)
    # In the input's own corner order (what Blender reads), no triangle is flipped either
    # unless segment() had to reorient it.
    if seg.reoriented_faces == 0:
        corner = result.corner_uv_for(triangles)
        d = paragraph.measure_distortion(positions, triangles, corner)
        assert d["flipped"] == 0
    if polygon_ids is not None:
        assert_polygons_consistent(result, triangles, polygon_ids)


def assert_continuous_off_seams(result):
    seg = result.segmentation
    t = seg.triangles
    uv = result.corner_uv
    seams = set(map(tuple, result.seam_edges.tolist()))
    first = {}
    for f in range(len(t)):
        for c in range(3):
            u, v = int(t[f, c]), int(t[f, (c + 1) % 3])
            key = (min(u, v), max(u, v))
            ends = {u: uv[3 * f + c], v: uv[3 * f + (c + 1) % 3]}
            if key in seams:
                continue
            if key in first:
                other = first[key]
                for w in key:
                    np.testing.assert_array_equal(ends[w], other[w], err_msg=f"edge {key}")
            else:
                first[key] = ends


def assert_polygons_consistent(result, triangles, polygon_ids):
    """Every corner of one polygon at one vertex has one uv (as Blender stores it per loop)."""
    corner = result.corner_uv_for(triangles)
    vertex = np.asarray(triangles).ravel()
    polygon = np.repeat(np.asarray(polygon_ids), 3)
    key = polygon.astype(np.int64) * (vertex.max() + 1) + vertex
    order = np.argsort(key, kind="stable")
    k, c = key[order], corner[order]
    same = k[1:] == k[:-1]
    assert np.array_equal(c[1:][same], c[:-1][same]), "a polygon's corners disagree"


# ----------------------------------------------------------------------------- tests


def test_flat_disk_is_nearly_isometric():
    pos, tris = flat_disk()
    result = paragraph.unwrap(pos, tris, axis="z")
    assert len(result.charts) == 1
    assert_valid_atlas(result, pos, tris)
    assert result.total["l2_normalized"] < 1.1
    assert result.seam_edges.shape == (0, 2)  # one chart, no cut: nothing to mark
    boundary = result.charts[0]
    assert boundary["domain"] == "unfolded" and boundary["cuts"] == []
    # A planar chart is developable: laid out triangle by triangle, it lies flat exactly.
    assert result.total["l2_normalized"] < 1 + 1e-9 and result.total["linf_normalized"] < 1 + 1e-9


def test_flat_disk_on_the_papers_circle():
    pos, tris = flat_disk()
    result = paragraph.unwrap(pos, tris, axis="z", relax=False)
    assert result.charts[0]["domain"] == "circle"
    assert_valid_atlas(result, pos, tris)
    assert result.total["l2_normalized"] < 1.1


def test_sphere():
    pos, tris = uv_sphere()
    result = paragraph.unwrap(pos, tris, axis="z")
    assert_valid_atlas(result, pos, tris)
    assert result.segmentation.counts["cone"] >= 2


def test_upright_torus_quads():
    pos, quads = torus_quads()
    tris, ids = triangulate_quads(quads)
    result = paragraph.unwrap(pos, tris, ids, axis="z")
    assert_valid_atlas(result, pos, tris, ids)
    # Genus 1: some chart needed a cut, so some seam is not on a primitive boundary.
    assert any(c["cuts"] for c in result.charts)


@pytest.mark.parametrize("weights", paragraph.WEIGHTS)
@pytest.mark.parametrize("cylinder", paragraph.CYLINDER_DOMAINS)
def test_options_on_torus(weights, cylinder):
    pos, quads = torus_quads(nu=24, nv=12)
    tris, ids = triangulate_quads(quads)
    result = paragraph.unwrap(pos, tris, ids, axis="z", weights=weights, cylinder=cylinder)
    assert_valid_atlas(result, pos, tris, ids)
    domains = {c["domain"] for c in result.charts if c["type"] == "cylinder"}
    # Relaxed, a cut cylinder starts from the rectangle, whichever of the two was asked for.
    start = "annulus" if cylinder == "annulus" else "rectangle"
    assert domains <= {start, start + "+relaxed"}


def test_relaxation_lowers_stretch_and_stays_valid():
    pos, quads = torus_quads(nu=48, nv=24)
    tris, ids = triangulate_quads(quads)
    fixed = paragraph.unwrap(pos, tris, ids, axis="z", relax=False)
    relaxed = paragraph.unwrap(pos, tris, ids, axis="z")
    assert_valid_atlas(relaxed, pos, tris, ids)
    assert relaxed.total["l2_normalized"] < fixed.total["l2_normalized"]
    assert all(c["domain"] in ("circle", "square") for c in fixed.charts)


def test_large_charts_go_through_a_coarse_chart_at_about_the_same_stretch():
    # The threshold scaled down to this torus: its one chart (about 13,000 vertices) is mapped
    # coarse, then refined; with 0 it is relaxed at full size.
    pos, quads = torus_quads(nu=160, nv=80)
    tris, ids = triangulate_quads(quads)
    full = paragraph.unwrap(pos, tris, ids, axis="z", charts="components", coarse_chart_vertices=0)
    coarse = paragraph.unwrap(pos, tris, ids, axis="z", charts="components", coarse_chart_vertices=6000)
    assert_valid_atlas(coarse, pos, tris, ids)
    notes = [n for c in coarse.charts for n in c["notes"]]
    assert any(n.startswith("relaxed as a coarse chart") for n in notes)
    assert not any(n.startswith("relaxed as a coarse chart") for c in full.charts for n in c["notes"])
    assert coarse.total["l2_normalized"] < full.total["l2_normalized"] + 0.01
    assert paragraph.DEFAULT_COARSE_CHART_VERTICES == 15000


def test_square_disk_domain():
    pos, tris = uv_sphere()
    result = paragraph.unwrap(pos, tris, axis="z", disk="square", relax=False)
    assert_valid_atlas(result, pos, tris)
    assert {c["domain"] for c in result.charts if c["type"] == "cone"} == {"square"}
    # Relaxed, the square is still the start asked for; the default circle's place is taken by
    # the conformal flattening.
    relaxed = paragraph.unwrap(pos, tris, axis="z", disk="square", charts="primitives")
    assert_valid_atlas(relaxed, pos, tris)
    assert {c["domain"] for c in relaxed.charts if c["type"] == "cone"} <= {"square", "square+relaxed"}
    default = paragraph.unwrap(pos, tris, axis="z", charts="primitives")
    assert {c["domain"] for c in default.charts if c["type"] == "cone"} <= {"conformal", "conformal+relaxed"}


def test_reduce_stretch_does_not_increase_stretch():
    pos, tris = uv_sphere(rings=16, segments=32)
    # The guarantee is the reweighting's, on the barycentric maps (relaxation starts from them).
    plain = paragraph.unwrap(pos, tris, axis="z", relax=False)
    reduced = paragraph.unwrap(pos, tris, axis="z", reduce_stretch=True, relax=False)
    assert_valid_atlas(reduced, pos, tris)
    for a, b in zip(sorted(plain.charts, key=lambda c: c["primitive"]),
                    sorted(reduced.charts, key=lambda c: c["primitive"])):
        assert b["l2_normalized"] <= a["l2_normalized"] * (1 + 1e-9)


@pytest.mark.parametrize("name", ["eight.off", "torus.off", "fertility.off", "horse_quad.obj",
                                  "eight.open.off"])
def test_real_meshes(name):
    pos, tris, ids = paragraph.read_mesh(DATA / name)
    result = paragraph.unwrap(pos, tris, ids)
    assert_valid_atlas(result, pos, tris, ids)
    per_primitive = paragraph.unwrap(pos, tris, ids, charts="primitives", stretch_threshold=0)
    assert_valid_atlas(per_primitive, pos, tris, ids)
    assert len(per_primitive.charts) == len(per_primitive.segmentation.primitives)


def test_auto_layout_keeps_low_stretch_components_whole():
    # A torus opens into one chart within the default 1.1; the cow does not, and is charted
    # per primitive, split until the atlas is within it.
    pos, tris, ids = paragraph.read_mesh(DATA / "torus.off")
    torus = paragraph.unwrap(pos, tris, ids)
    assert [c["type"] for c in torus.charts] == ["component"]
    assert torus.total["l2_normalized"] <= paragraph.DEFAULT_STRETCH_THRESHOLD
    assert any("kept as one chart" in n for n in torus.notes)
    pos, tris, ids = paragraph.read_mesh(DATA / "spot.obj")
    cow = paragraph.unwrap(pos, tris, ids)
    assert_valid_atlas(cow, pos, tris, ids)
    assert all(c["type"] != "component" for c in cow.charts)
    assert any("charted per primitive" in n for n in cow.notes)
    assert cow.total["l2_normalized"] <= paragraph.DEFAULT_STRETCH_THRESHOLD


def test_stretch_threshold_lowers_the_worst_chart_and_stays_valid():
    pos, tris, ids = paragraph.read_mesh(DATA / "eight.off")
    base = paragraph.unwrap(pos, tris, ids, charts="primitives", stretch_threshold=0)
    worst = max(c["l2_normalized"] for c in base.charts)
    split = paragraph.unwrap(pos, tris, ids, charts="primitives", stretch_threshold=0.5 * (1 + worst))
    assert_valid_atlas(split, pos, tris, ids)
    # The worst chart went below it: split into more charts, or (a cone) cut from its tip.
    tip_cuts = [n for c in split.charts for n in c["notes"] if "cut from its tip" in n]
    assert len(split.charts) > len(base.charts) or tip_cuts
    assert max(c["l2_normalized"] for c in split.charts) < worst
    assert len(split.charts) == len(split.segmentation.primitives)


def midpoint_subdivision(pos, tris):
    """Each triangle into four at its edge midpoints."""
    edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    unique, index = np.unique(edges, axis=0, return_inverse=True)
    index = index.ravel()
    mid = len(pos) + np.arange(len(unique))
    pos = np.concatenate([pos, 0.5 * (pos[unique[:, 0]] + pos[unique[:, 1]])])
    m = len(tris)
    ab, bc, ca = mid[index[:m]], mid[index[m:2 * m]], mid[index[2 * m:]]
    a, b, c = tris.T
    tris = np.concatenate([np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return pos, tris.astype(np.int32)


@pytest.fixture(scope="module")
def dense_horse():
    """The horse subdivided three times (307k faces)."""
    pos, tris, _ = paragraph.read_mesh(DATA / "horse_quad.obj")
    for _ in range(3):
        pos, tris = midpoint_subdivision(pos, tris)
    return pos, tris


def test_a_dense_horse_ends_within_the_threshold_per_primitive(dense_horse):
    # One chart per primitive: its large cylinders' rectangles are crowded (stretch in the
    # millions). Such a cylinder is mapped as a body (conformal start, slits) where that does
    # better, else split along a contour of f; either way the atlas ends within the threshold.
    # (Before cylinders could go the body's way, two splits took it to 1.015 in 11 charts.)
    result = paragraph.unwrap(*dense_horse, charts="primitives")
    assert result.total["flipped"] == 0 and result.total["degenerate"] == 0
    assert result.total["l2_normalized"] <= paragraph.DEFAULT_STRETCH_THRESHOLD
    as_bodies = [c for c in result.charts
                 if c["type"] == "cylinder" and any("mapped as a body" in n for n in c["notes"])]
    splits = [n for n in result.notes if n.startswith("split primitive")]
    assert as_bodies or splits
    for chart in result.charts:
        assert chart["injective"]
        assert chart["l2_normalized"] <= paragraph.DEFAULT_STRETCH_THRESHOLD or chart["primitive"] in [
            int(n.split()[3]) for n in result.notes if "no contour of f splits it" in n]


def test_a_dense_horse_is_one_chart_once_slit(dense_horse):
    # As one chart its stretch is far above the threshold (crowding at a protrusion, beyond what
    # the relaxation undoes, so its conformal start is left as it is): large as it is, it is
    # slit open from its most stretched vertex, as the horse itself is, and kept whole. A slit
    # chart's notes begin with those of the chart it replaced, what that chart's map said marked
    # as such: here its coarse chart's, left unrelaxed (that chart was not refined, the slit
    # replacing it).
    result = paragraph.unwrap(*dense_horse)
    assert len(result.charts) == 1
    assert result.total["flipped"] == 0 and result.total["degenerate"] == 0
    assert result.total["l2_normalized"] <= paragraph.DEFAULT_STRETCH_THRESHOLD
    notes = result.charts[0]["notes"]
    replaced = [i for i, n in enumerate(notes) if "not relaxed: the conformal start is crowded" in n]
    slit = [i for i, n in enumerate(notes) if n.startswith("cut from its most stretched vertex")]
    assert len(replaced) == 1 and len(slit) == 1 and replaced[0] < slit[0], notes
    assert notes[replaced[0]].startswith("before this slit: coarse chart: "), notes


def test_a_dense_cow_is_charted_per_primitive_from_its_coarse_chart():
    # The cow subdivided three times (375k faces): as one chart it is above the threshold, which
    # its coarse chart already tells, so that chart is not refined; nor is a cone's map that a
    # slit replaces. Every chart kept is whole and valid, and measured at full size.
    pos, tris, _ = paragraph.read_mesh(DATA / "spot.obj")
    for _ in range(3):
        pos, tris = midpoint_subdivision(pos, tris)
    result = paragraph.unwrap(pos, tris)
    # assert_valid_atlas's checks that vectorize (its per-face loops take a minute here).
    uv = result.corner_uv
    assert uv.shape == (3 * len(tris), 2) and uv.min() >= 0.0 and uv.max() <= 1.0
    assert all(c["flipped"] == 0 and c["injective"] for c in result.charts)
    assert not paragraph.atlas_overlaps(uv, result.chart_faces)
    again = paragraph.measure_distortion(result.segmentation.positions, result.segmentation.triangles, uv)
    assert again["flipped"] == 0 and again["degenerate"] == 0
    assert again["l2_normalized"] == pytest.approx(result.total["l2_normalized"], rel=1e-9)
    assert all(c["type"] == "cone" for c in result.charts)
    summary = next(n for n in result.notes if "charted per primitive" in n)
    assert "(on its coarse chart)" in summary, summary
    assert result.total["l2_normalized"] <= paragraph.DEFAULT_STRETCH_THRESHOLD
    for c in result.charts:
        assert any(n.startswith("cut from its tip") and "(on its coarse chart) -> " in n for n in c["notes"]), c["notes"]
        assert c["notes"][-1].startswith("relaxed as a coarse chart"), c["notes"]
        assert c["l2_normalized"] <= paragraph.DEFAULT_STRETCH_THRESHOLD


def test_margin_keeps_charts_apart():
    pos, quads = torus_quads(nu=24, nv=12)
    tris, ids = triangulate_quads(quads)
    margin = 0.02
    result = paragraph.unwrap(pos, tris, ids, axis="z", margin=margin)
    uv = result.corner_uv
    assert uv.min() >= margin * (1 - 1e-9) and uv.max() <= 1 - margin * (1 - 1e-9)


# ----------------------------------------------------------------------------- the measures


def test_measure_distortion_isometry_and_flip():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    tris = np.array([[0, 1, 2], [1, 3, 2]], dtype=np.int32)
    uv = pos[:, :2] * 0.5 + 0.1  # similarity: normalized stretch 1
    d = paragraph.measure_distortion(pos, tris, uv, corner_uvs=False)
    assert d["flipped"] == 0 and d["l2_normalized"] == pytest.approx(1.0)
    assert d["linf_normalized"] == pytest.approx(1.0)
    assert d["area_3d"] == pytest.approx(1.0) and d["area_uv"] == pytest.approx(0.25)
    corner = uv[tris.ravel()]
    assert paragraph.measure_distortion(pos, tris, corner)["l2"] == pytest.approx(d["l2"])
    mirrored = corner * np.array([-1.0, 1.0])
    assert paragraph.measure_distortion(pos, tris, mirrored)["flipped"] == 2
    stretched = corner * np.array([2.0, 1.0])
    assert paragraph.measure_distortion(pos, tris, stretched)["l2_normalized"] > 1.01
    only = paragraph.measure_distortion(pos, tris, mirrored, faces=[0])
    assert only["flipped"] == 1 and only["area_3d"] == pytest.approx(0.5)


def test_measure_distortion_rejects_bad_input():
    pos = np.eye(3)
    tris = np.array([[0, 1, 2]], dtype=np.int32)
    with pytest.raises(paragraph.InvalidInputError, match="shape"):
        paragraph.measure_distortion(pos, tris, np.zeros((2, 2)))
    with pytest.raises(paragraph.InvalidInputError, match="vertex 5"):
        paragraph.measure_distortion(pos, np.array([[0, 1, 5]]), np.zeros((3, 2)))
    with pytest.raises(paragraph.InvalidInputError, match="non-finite"):
        paragraph.measure_distortion(pos, tris, np.full((3, 2), np.nan))
    with pytest.raises(paragraph.InvalidInputError, match="faces"):
        paragraph.measure_distortion(pos, tris, np.zeros((3, 2)), faces=[1])


def test_atlas_overlaps_detects_overlap():
    a = np.array([[0, 0], [1, 0], [0, 1]], dtype=float)
    apart = np.concatenate([a * 0.4, a * 0.4 + 0.5])
    assert not paragraph.atlas_overlaps(apart, [[0], [1]])
    touching = np.concatenate([a * 0.5, np.array([[0.5, 0], [0.5, 0.5], [0, 0.5]])])
    assert not paragraph.atlas_overlaps(touching, [[0], [1]])  # shared edge only
    overlapping = np.concatenate([a * 0.5, a * 0.5 + 0.1])
    overlaps, pairs = paragraph.atlas_overlaps(overlapping, [[0], [1]], return_pairs=True)
    assert overlaps and pairs.tolist() == [[0, 1]]
    with pytest.raises(paragraph.InvalidInputError):
        paragraph.atlas_overlaps(overlapping, [[0, 2]])


def test_packed_charts_from_unwrap_are_checked_for_overlap():
    pos, tris = uv_sphere()
    result = paragraph.unwrap(pos, tris, axis="z", charts="primitives")
    uv = result.corner_uv.copy()
    # Move chart 1 onto chart 0: now they overlap.
    f0, f1 = result.chart_faces[0], result.chart_faces[1]
    rows0 = (3 * f0[:, None] + np.arange(3)).ravel()
    rows1 = (3 * f1[:, None] + np.arange(3)).ravel()
    uv[rows1] += uv[rows0].mean(axis=0) - uv[rows1].mean(axis=0)
    assert paragraph.atlas_overlaps(uv, result.chart_faces)


# ----------------------------------------------------------------------------- options


@pytest.mark.parametrize("kwargs,name", [
    ({"weights": "cotangent"}, "weights"),
    ({"disk": "hexagon"}, "disk"),
    ({"cylinder": "disk"}, "cylinder"),
    ({"reduce_stretch": "yes"}, "reduce_stretch"),
    ({"stretch_threshold": -1.0}, "stretch_threshold"),
    ({"stretch_threshold": 0.5}, "stretch_threshold"),
    ({"charts": "islands"}, "charts"),
    ({"margin": 0.3}, "margin"),
    ({"margin": 0.21}, "margin"),
    ({"margin": "wide"}, "margin"),
    ({"levels": 0}, "levels"),
    ({"coarse_chart_vertices": -1}, "coarse_chart_vertices"),
])
def test_bad_options(kwargs, name):
    pos, tris = uv_sphere(rings=4, segments=8)
    with pytest.raises(ValueError, match=name):
        paragraph.unwrap(pos, tris, **kwargs)


def test_margin_and_threshold_take_the_cli_s_ranges():
    pos, tris = uv_sphere(rings=4, segments=8)
    paragraph.unwrap(pos, tris, margin=0.2)  # the CLI's and the add-on's largest
    paragraph.unwrap(pos, tris, stretch_threshold=1.0)


def test_invalid_mesh_raises():
    pos = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)], dtype=float)
    tris = np.array([(0, 1, 2), (1, 0, 3), (0, 1, 4)])
    with pytest.raises(paragraph.InvalidInputError, match="non-manifold"):
        paragraph.unwrap(pos, tris)


def test_corner_uv_for_follows_input_orientation():
    pos, tris = uv_sphere(rings=6, segments=12)
    flipped = tris.copy()
    flipped[::7] = flipped[::7][:, ::-1]  # inconsistent input: segment() reorients these
    result = paragraph.unwrap(pos, flipped, axis="z")
    assert result.segmentation.reoriented_faces > 0
    corner = result.corner_uv_for(flipped)
    seg_uv = result.corner_uv.reshape(-1, 3, 2)
    seg_tris = result.segmentation.triangles
    mine = corner.reshape(-1, 3, 2)
    for f in range(len(flipped)):
        for c in range(3):
            j = int(np.flatnonzero(seg_tris[f] == flipped[f, c])[0])
            np.testing.assert_array_equal(mine[f, c], seg_uv[f, j])
    with pytest.raises(ValueError, match="not a segmented triangle"):
        result.corner_uv_for(np.roll(flipped, 1, axis=0))


def test_repr_and_timings():
    pos, tris = uv_sphere(rings=6, segments=12)
    result = paragraph.unwrap(pos, tris, axis="z")
    assert repr(result).startswith("<paragraph.Unwrap: ")
    assert set(result.timings) >= {"param_ms", "pack_ms", "total_ms"}
    assert all(v >= 0 for v in result.timings.values())
    assert isinstance(result.segmentation, paragraph.Segmentation)


def test_components_layout_gives_one_chart_per_component():
    pos, tris, ids = paragraph.read_mesh(str(DATA / "eight.off"))
    result = paragraph.unwrap(pos, tris, ids, charts="components")
    assert len(result.charts) == 1
    assert result.charts[0]["type"] == "component"
    assert_valid_atlas(result, pos, tris, ids)
