"""End-to-end tests of the `paragraph` command (native/cli/main.cpp).

The binary comes from $PARAGRAPH_CLI (default /work/main/build/paragraph); the tests are skipped
only when it does not exist.
"""
import json
import os
import struct
import subprocess
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
CLI = Path(os.environ.get("PARAGRAPH_CLI", "/work/main/build/paragraph"))

pytestmark = pytest.mark.skipif(not CLI.is_file(), reason=f"CLI not built: {CLI}")


def run(*args, check=None):
    proc = subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, timeout=300)
    if check is not None:
        assert proc.returncode == check, (proc.returncode, proc.stdout, proc.stderr)
    return proc


def input_face_sizes(path: Path) -> list:
    """Corner counts of the faces of an OBJ or OFF file as written (an n-gon is one face)."""
    if path.suffix == ".obj":
        return [len(line.split()) - 1 for line in path.read_text().splitlines() if line.startswith("f ")]
    records = [line.split("#")[0].split() for line in path.read_text().splitlines()]
    records = [r for r in records if r]
    assert records[0] == ["OFF"]
    nv, nf = int(records[1][0]), int(records[1][1])
    return [int(r[0]) for r in records[2 + nv : 2 + nv + nf]]


def input_face_count(path: Path) -> int:
    return len(input_face_sizes(path))


def write_nonmanifold_obj(path: Path) -> None:
    # Three triangles on edge (1, 2): a non-manifold edge.
    path.write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\n"
        "f 1 2 3\nf 2 1 4\nf 1 2 5\n"
    )


# --- help and usage --------------------------------------------------------------------------


def test_help_lists_segment():
    out = run("--help", check=0).stdout
    assert "usage: paragraph" in out and "segment" in out


def test_segment_help_lists_options():
    out = run("segment", "--help", check=0).stdout
    for opt in ("--field", "--axis", "--levels", "--boundary", "--json", "--labels", "--out", "--quiet"):
        assert opt in out


@pytest.mark.parametrize(
    "args, fragment",
    [
        ((), "usage"),
        (("frobnicate",), "unknown command 'frobnicate'"),
        (("segment",), "missing MESH"),
        (("segment", DATA / "torus.off", "--levels", "abc"), "--levels"),
        (("segment", DATA / "torus.off", "--field", "banana"), "unknown field 'banana'"),
        (("segment", DATA / "torus.off", "--boundary", "round"), "--boundary"),
        (("segment", DATA / "torus.off", "--axis", "w"), "--axis"),
        (("segment", DATA / "torus.off", "--bogus"), "unknown option '--bogus'"),
    ],
)
def test_usage_errors_exit_2(args, fragment):
    proc = run(*args)
    assert proc.returncode == 2
    assert fragment in proc.stderr


# --- the summary and the report ----------------------------------------------------------------


def test_summary_on_torus():
    out = run("segment", DATA / "torus.off", check=0).stdout
    assert "1200 vertices" in out and "2400 faces" in out
    assert "genus 1" in out
    assert "cycles == genus: yes" in out
    assert "primitives" in out and "timings" in out
    for word in ("minimum", "maximum", "saddle"):
        assert word in out


def test_quiet_prints_nothing(tmp_path):
    proc = run("segment", DATA / "torus.off", "--quiet", "--json", tmp_path / "r.json", check=0)
    assert proc.stdout == ""
    assert (tmp_path / "r.json").is_file()


REPORT_KEYS = {"mesh", "reeb", "primitives", "adjacency", "boundary_loops", "notes", "timings_ms", "options"}


def load_report(tmp_path, mesh, *extra):
    path = tmp_path / "report.json"
    run("segment", mesh, "--json", path, "--quiet", *extra, check=0)
    return json.loads(path.read_text())


def test_report_keys_and_consistency(tmp_path):
    rep = load_report(tmp_path, DATA / "fertility.off")
    assert REPORT_KEYS <= rep.keys()
    mesh = rep["mesh"]
    for k in ("vertices", "faces", "triangles", "components", "boundary_loops", "genus", "reoriented_faces"):
        assert k in mesh
    assert mesh["faces"] == input_face_count(DATA / "fertility.off")
    assert mesh["genus"]["total"] == sum(mesh["genus"]["per_component"]) == 4
    assert set(rep["timings_ms"]) >= {"validate", "field", "reeb", "primitives", "total"}
    assert rep["options"]["field"] == "height" and rep["options"]["levels"] == 16

    prims = rep["primitives"]
    assert prims, "no primitives"
    expected_type = {1: "cone", 2: "cylinder"}
    for p in prims:
        assert {"id", "component", "type", "faces", "boundary_loops", "genus", "area", "barycenter"} <= p.keys()
        assert p["genus"] == 0
        assert p["type"] == expected_type.get(p["boundary_loops"], "body")
        assert p["area"] > 0 and len(p["barycenter"]) == 3
    # Primitives partition the faces of the segmented mesh.
    assert sum(p["faces"] for p in prims) == mesh["segmented_triangles"]

    # Every contour is shared by two distinct primitives, and each primitive's loop count equals
    # the adjacency and mesh-boundary loops that name it.
    ids = {p["id"] for p in prims}
    loops_of = {p["id"]: 0 for p in prims}
    for a in rep["adjacency"]:
        assert a["a"] in ids and a["b"] in ids and a["a"] != a["b"]
        assert a["loop_vertices"] >= 3
        loops_of[a["a"]] += 1
        loops_of[a["b"]] += 1
    for b in rep["boundary_loops"]:
        loops_of[b["primitive"]] += 1
    for p in prims:
        assert loops_of[p["id"]] == p["boundary_loops"], p

    reeb = rep["reeb"]
    assert reeb["nodes"] == sum(len(c["nodes"]) for c in reeb["components"])
    assert reeb["arcs"] == sum(len(c["arcs"]) for c in reeb["components"])
    for comp in reeb["components"]:
        n = len(comp["nodes"])
        for node in comp["nodes"]:
            assert isinstance(node["kind"], str) and node["kind"]
        for arc in comp["arcs"]:
            assert 0 <= arc["a"] < n and 0 <= arc["b"] < n and arc["regions"] >= 0
    assert rep["violations"] == []


@pytest.mark.parametrize("name, genus", [("eight.off", 2), ("torus.off", 1), ("fertility.off", 4)])
def test_cycles_equal_genus(tmp_path, name, genus):
    rep = load_report(tmp_path, DATA / name)
    assert rep["mesh"]["genus"]["total"] == genus
    assert rep["reeb"]["cycles"] == genus
    for comp in rep["reeb"]["components"]:
        assert comp["cycles"] == comp["genus"]
        # cycles = arcs - nodes + 1 on a connected component
        assert len(comp["arcs"]) - len(comp["nodes"]) + 1 == comp["cycles"]


def test_boundary_loops_reported(tmp_path):
    rep = load_report(tmp_path, DATA / "eight.open.off")
    assert rep["mesh"]["boundary_loops"] > 0
    assert len(rep["boundary_loops"]) == rep["mesh"]["boundary_loops"]


def test_exact_boundary_and_other_fields(tmp_path):
    rep = load_report(tmp_path, DATA / "torus.off", "--boundary", "exact", "--field", "geodesic")
    assert rep["options"]["boundary"] == "exact" and rep["options"]["field"] == "geodesic"
    assert rep["reeb"]["cycles"] == 1
    assert rep["mesh"]["segmented_triangles"] >= rep["mesh"]["triangles"]


# --- labels ---------------------------------------------------------------------------------------


def test_labels_one_line_per_input_face(tmp_path):
    labels = tmp_path / "labels.txt"
    report = tmp_path / "report.json"
    mesh = DATA / "horse_quad.obj"
    run("segment", mesh, "--labels", labels, "--json", report, "--quiet", check=0)
    lines = labels.read_text().splitlines()
    assert len(lines) == 2398 == input_face_count(mesh)
    values = [int(x) for x in lines]
    ids = {p["id"] for p in json.loads(report.read_text())["primitives"]}
    assert set(values) == ids  # every face labelled with a real primitive, every primitive used


def test_labels_match_primitive_face_counts_on_triangles(tmp_path):
    labels = tmp_path / "labels.txt"
    report = tmp_path / "report.json"
    run("segment", DATA / "eight.off", "--labels", labels, "--json", report, "--quiet", check=0)
    values = [int(x) for x in labels.read_text().splitlines()]
    rep = json.loads(report.read_text())
    for p in rep["primitives"]:
        assert values.count(p["id"]) == p["faces"]


# --- --out ----------------------------------------------------------------------------------------


def decode_png(data: bytes):
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n : pos + 12 + n])
        assert zlib.crc32(kind + body) & 0xFFFFFFFF == crc, kind
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    width, height = header[0], header[1]
    raw = zlib.decompress(idat)  # also checks Adler-32
    assert len(raw) == height * (1 + 3 * width)
    return width, height, raw


def test_out_directory(tmp_path):
    out = tmp_path / "nested" / "demo"
    proc = run("segment", DATA / "eight.off", "--out", out, check=0)
    assert str(out) in proc.stdout
    names = sorted(p.name for p in out.iterdir())
    assert names == ["labels.txt", "report.json", "segmentation.ply", "segmentation.png"]
    rep = json.loads((out / "report.json").read_text())
    assert len((out / "labels.txt").read_text().splitlines()) == rep["mesh"]["faces"]
    ply = (out / "segmentation.ply").read_text(errors="replace")
    assert ply.startswith("ply") and "red" in ply
    width, height, raw = decode_png((out / "segmentation.png").read_bytes())
    assert width >= 512 and height >= 256
    # Not blank: white background plus many other colors.
    pixels = {raw[i : i + 3] for i in range(1, len(raw) - 3, 3 * 97)}
    assert b"\xff\xff\xff" in pixels and len(pixels) > 20


# --- bad input ------------------------------------------------------------------------------------


def test_nonmanifold_input_fails_cleanly(tmp_path):
    bad = tmp_path / "bad.obj"
    write_nonmanifold_obj(bad)
    out = tmp_path / "out"
    proc = run("segment", bad, "--out", out, "--json", tmp_path / "r.json", "--labels", tmp_path / "l.txt")
    assert proc.returncode == 1
    assert proc.stderr.startswith("paragraph: error:")
    assert "non-manifold" in proc.stderr
    assert not out.exists()
    assert not (tmp_path / "r.json").exists() and not (tmp_path / "l.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.obj"]


def test_failure_leaves_existing_out_directory_empty(tmp_path):
    bad = tmp_path / "bad.obj"
    write_nonmanifold_obj(bad)
    out = tmp_path / "out"
    out.mkdir()
    proc = run("segment", bad, "--out", out)
    assert proc.returncode == 1
    assert list(out.iterdir()) == []


def test_missing_file(tmp_path):
    missing = tmp_path / "no_such_mesh.off"
    out = tmp_path / "out"
    proc = run("segment", missing, "--out", out)
    assert proc.returncode == 1
    assert "paragraph: error:" in proc.stderr and "no_such_mesh.off" in proc.stderr
    assert not out.exists()


def test_unreadable_file(tmp_path):
    junk = tmp_path / "junk.off"
    junk.write_text("this is not a mesh\n")
    proc = run("segment", junk)
    assert proc.returncode != 0
    assert "paragraph: error:" in proc.stderr


# --- report details -------------------------------------------------------------------------------


def read_off(path: Path):
    tokens = [t for line in path.read_text().splitlines() for t in line.split("#")[0].split()]
    nv, nf = int(tokens[1]), int(tokens[2])
    vals = tokens[4:]
    verts = [tuple(map(float, vals[3 * i : 3 * i + 3])) for i in range(nv)]
    pos, faces = 3 * nv, []
    for _ in range(nf):
        k = int(vals[pos])
        faces.append(tuple(int(x) for x in vals[pos + 1 : pos + 1 + k]))
        pos += 1 + k
    return verts, faces


def test_two_components_report_genus_per_component(tmp_path):
    # torus.off and eight.off side by side in one OBJ: two components, genus 1 and 2.
    lines, offset = [], 0
    for name, shift in (("torus.off", -5.0), ("eight.off", 5.0)):
        verts, faces = read_off(DATA / name)
        lines += [f"v {x + shift} {y} {z}" for x, y, z in verts]
        lines += ["f " + " ".join(str(i + 1 + offset) for i in f) for f in faces]
        offset += len(verts)
    mesh = tmp_path / "pair.obj"
    mesh.write_text("\n".join(lines) + "\n")
    rep = load_report(tmp_path, mesh)
    assert rep["mesh"]["components"] == 2
    assert sorted(rep["mesh"]["genus"]["per_component"]) == [1, 2]
    assert rep["reeb"]["cycles"] == 3 and rep["reeb"]["cycles_equal_genus"]
    assert len(rep["reeb"]["components"]) == 2
    comps = {p["component"] for p in rep["primitives"]}
    assert comps == {c["component"] for c in rep["reeb"]["components"]}
    for c in rep["reeb"]["components"]:
        assert all(rep["primitives"][i]["component"] == c["component"] for i in c["primitives"])
    out = run("segment", mesh, check=0).stdout
    assert "2 components" in out and "genus 3" in out


def test_report_escapes_file_names(tmp_path):
    odd = tmp_path / 'we"ird\\name\tx.off'
    odd.write_bytes((DATA / "torus.off").read_bytes())
    rep = load_report(tmp_path, odd)
    assert rep["source"] == str(odd)


# --- paragraph unwrap ---------------------------------------------------------------------------


def read_uv_obj(path: Path):
    """(positions, uvs, faces) of an OBJ written by unwrap; faces as lists of (v, vt), 0-based."""
    vs, vts, faces = [], [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if parts[0] == "v":
            vs.append(tuple(map(float, parts[1:4])))
        elif parts[0] == "vt":
            vts.append(tuple(map(float, parts[1:3])))
        elif parts[0] == "f":
            corners = []
            for token in parts[1:]:
                v, vt = token.split("/")[:2]
                corners.append((int(v) - 1, int(vt) - 1))
            faces.append(corners)
    return vs, vts, faces


def unwrap(tmp_path, mesh, *extra):
    out = tmp_path / "uv"
    paths = {"obj": out / "unwrap.obj", "json": out / "unwrap.json", "svg": out / "uv.svg", "png": out / "uv.png"}
    proc = run("unwrap", DATA / mesh, "--out", paths["obj"], "--json", paths["json"], "--svg", paths["svg"],
               "--png", paths["png"], *extra, check=0)
    return proc, paths


def test_help_lists_unwrap():
    assert "unwrap" in run("--help", check=0).stdout
    out = run("unwrap", "--help", check=0).stdout
    for opt in ("--out", "--json", "--svg", "--png", "--weights", "--disk", "--cylinder", "--reduce-stretch",
                "--charts", "--stretch-threshold", "--margin", "--field", "--levels", "--boundary"):
        assert opt in out


@pytest.mark.parametrize("mesh", ["eight.off", "torus.off", "horse_quad.obj", "eight.open.off", "double-torus-3-holes.off"])
def test_unwrap_end_to_end(tmp_path, mesh):
    import xml.etree.ElementTree as ET

    proc, paths = unwrap(tmp_path, mesh)
    for p in paths.values():
        assert str(p) in proc.stdout
    vs, vts, faces = read_uv_obj(paths["obj"])
    src = DATA / mesh
    # The input's polygons, one vt per corner (edges mode): a quad stays a quad.
    assert sorted(len(f) for f in faces) == sorted(input_face_sizes(src))
    for f in faces:
        assert len(f) >= 3
        for v, vt in f:
            assert 0 <= v < len(vs) and 0 <= vt < len(vts)
    assert len(set(vts)) == len(vts)  # equal vt written once
    for u, v in vts:
        assert 0.0 <= u <= 1.0 and 0.0 <= v <= 1.0
    rep = json.loads(paths["json"].read_text())
    assert rep["format"] == "paragraph-unwrap-report"
    for key in ("mesh", "reeb", "primitives", "primitive_counts", "adjacency", "timings_ms", "options"):
        assert key in rep
    assert rep["atlas"]["flipped"] == 0
    assert rep["atlas"]["overlaps"] is False
    assert rep["atlas"]["charts"] == len(rep["charts"])
    assert rep["atlas_options"]["charts"] == "auto"
    # Charts (auto layout): whole components, and primitives of the other components, which
    # together cover every triangle once.
    assert sum(c["faces"] for c in rep["charts"]) == rep["mesh"]["segmented_triangles"]
    prims = [c["primitive"] for c in rep["charts"] if c["type"] != "component"]
    assert len(set(prims)) == len(prims) and set(prims) <= {p["id"] for p in rep["primitives"]}
    assert sum(c["flipped"] for c in rep["charts"]) == 0
    assert rep["timings_ms"]["param"] >= 0 and rep["timings_ms"]["pack"] >= 0
    for c in rep["charts"]:
        assert c["type"] in ("cone", "cylinder", "body", "component") and c["domain"]
        assert (c["primitive"] == -1) == (c["type"] == "component")
        assert c["l2_normalized"] is None or c["l2_normalized"] >= 1 - 1e-9
    # Seams exist exactly where a vertex has more than one vt, and only then.
    vt_of_vertex = {}
    for f in faces:
        for v, vt in f:
            vt_of_vertex.setdefault(v, set()).add(vt)
    assert (rep["atlas"]["seam_edges"] > 0) == any(len(s) > 1 for s in vt_of_vertex.values())
    root = ET.parse(paths["svg"]).getroot()
    assert root.tag.endswith("svg")
    assert len([e for e in root.iter() if e.tag.endswith("path") and e.get("id", "").startswith("chart")]) == len(
        rep["charts"])
    width, height, raw = decode_png(paths["png"].read_bytes())
    assert width == height == 1024
    pixels = {raw[i : i + 3] for i in range(1, len(raw) - 3, 3 * 97)}
    assert b"\xff\xff\xff" in pixels and len(pixels) > 5


@pytest.mark.parametrize("layout", ["primitives", "components"])
def test_unwrap_chart_layouts(tmp_path, layout):
    proc, paths = unwrap(tmp_path, "fertility.off", "--charts", layout)
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(paths["json"].read_text())
    assert rep["atlas_options"]["charts"] == layout
    assert rep["atlas"]["flipped"] == 0 and rep["atlas"]["overlaps"] is False
    if layout == "components":
        assert [c["type"] for c in rep["charts"]] == ["component"]
    else:
        # One chart per primitive, more after adaptive splits (which add primitives too).
        assert sorted(c["primitive"] for c in rep["charts"]) == sorted(p["id"] for p in rep["primitives"])


def test_unwrap_exact_mode_writes_segmented_triangles(tmp_path):
    proc, paths = unwrap(tmp_path, "eight.off", "--boundary", "exact", "--levels", "8")
    rep = json.loads(paths["json"].read_text())
    _, vts, faces = read_uv_obj(paths["obj"])
    assert len(faces) == rep["mesh"]["segmented_triangles"]
    assert all(len(f) == 3 for f in faces)
    assert all(0 <= u <= 1 and 0 <= v <= 1 for u, v in vts)
    assert rep["atlas"]["flipped"] == 0 and rep["atlas"]["overlaps"] is False


def test_unwrap_chart_options_reach_the_report(tmp_path):
    proc, paths = unwrap(tmp_path, "torus.off", "--weights", "mean-value", "--disk", "square", "--margin", "0.02",
                         "--fixed-boundary", "--coarse-charts", "0")
    rep = json.loads(paths["json"].read_text())
    assert rep["atlas_options"]["coarse_chart_vertices"] == 0
    assert rep["atlas_options"]["weights"] == "mean-value"
    assert rep["atlas_options"]["disk"] == "square"
    assert rep["atlas_options"]["margin"] == pytest.approx(0.02)
    assert {c["domain"] for c in rep["charts"] if c["type"] != "cylinder"} == {"square"}


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("unwrap", DATA / "torus.off"), "--out"),
        (("unwrap", DATA / "torus.off", "--out", "x.ply"), ".obj"),
        (("unwrap", DATA / "torus.off", "--out", "x.obj", "--weights", "cotan"), "--weights"),
        (("unwrap", DATA / "torus.off", "--out", "x.obj", "--cylinder", "disk"), "--cylinder"),
        (("unwrap", DATA / "torus.off", "--out", "x.obj", "--margin", "-1"), "--margin"),
        (("unwrap", DATA / "torus.off", "--out", "x.obj", "--stretch-threshold", "0.5"), "--stretch-threshold"),
        (("unwrap", DATA / "torus.off", "--out", "x.obj", "--charts", "islands"), "--charts"),
        (("unwrap", DATA / "torus.off", "--out", "x.obj", "--coarse-charts", "-5"), "--coarse-charts"),
    ],
)
def test_unwrap_usage_errors_exit_2(args, fragment):
    proc = run(*args)
    assert proc.returncode == 2
    assert fragment in proc.stderr
    assert not Path("x.obj").exists()


def test_unwrap_bad_input_writes_nothing(tmp_path):
    bad = tmp_path / "bad.obj"
    write_nonmanifold_obj(bad)
    out = tmp_path / "out"
    proc = run("unwrap", bad, "--out", out / "u.obj", "--json", out / "u.json", "--svg", out / "u.svg",
               "--png", out / "u.png")
    assert proc.returncode == 1
    assert proc.stderr.startswith("paragraph: error:") and "non-manifold" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.obj"]
    missing = run("unwrap", tmp_path / "nope.off", "--out", tmp_path / "n.obj")
    assert missing.returncode == 1 and not (tmp_path / "n.obj").exists()
