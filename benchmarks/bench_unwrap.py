"""Unwrap benchmark: Para-Graph's atlas (default auto layout, and one chart per primitive)
against Blender's Smart UV Project, and Blender's Angle Based (ABF) and Conformal (LSCM)
unwrap run on the seams of Para-Graph's default atlas.

A program that prints a table, not a test. Every result is measured the same way: per-corner
UVs read back (for Blender, from the UV map of a triangle mesh), then paragraph.measure_distortion
(normalized L2 / L-infinity stretch, exact flip test) and UV islands counted as connected
components of corners that share a triangle or a vertex and an identical uv.

    PYTHONPATH=build/python .venv/bin/python benchmarks/bench_unwrap.py [--max-faces N] [--full] [--repeat N]
    PYTHONPATH=build/python .venv/bin/python benchmarks/bench_unwrap.py --subdivided [--min-faces N] [--max-faces N] [--repeat N]
        [--face-order children|quarters|blender]

The default atlas and Smart UV Project run --repeat times (3), taking turns, and their median
times are reported; every other method runs once. --subdivided runs instead the meshes of
tests/data subdivided 1-to-4 (midpoint rule) to at least --min-faces (SUBDIVIDED_FACES by
default), with only those two methods: real shapes at the sizes of the speed target
(--min-faces 500000 --max-faces 700000: those that land at 500-700k faces, about the
target's 600k).
"""

import argparse
import math
import pathlib
import sys
import time

import numpy as np

import paragraph

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
MESHES = ("torus.off", "eight.off", "fertility.off", "kitten.nf20k.off", "bob_tri.obj", "spot.obj")
TORI = ((100, 50), (200, 100), (400, 200), (548, 274))  # 10k, 40k, 160k, ~300k faces
BIG_TORUS = (768, 384)  # ~590k faces
CARDS = 30_000  # separate quads, as foliage or particle cards: one chart each
SUBDIVIDED_ONLY = ("horse_quad.obj",)  # cut into many primitives: mid-sized charts
ABF_LIMIT = 150_000
SUBDIVIDED_FACES = 140_000


def torus(nu, nv, major=1.0, minor=0.35):
    """Upright torus triangulated from an nu x nv quad grid (2 nu nv faces)."""
    u = 2 * np.pi * np.arange(nu) / nu
    v = 2 * np.pi * np.arange(nv) / nv
    uu, vv = np.meshgrid(u, v, indexing="ij")
    x = (major + minor * np.cos(vv)) * np.cos(uu)
    z = (major + minor * np.cos(vv)) * np.sin(uu + 0.01)
    y = minor * np.sin(vv)
    pos = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = i * nv + j, ((i + 1) % nu) * nv + j
    c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
    quads = np.stack([a, b, c, d], axis=-1).reshape(-1, 4)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.int32)
    return pos, tris


def cards(count, seed=1):
    """count separate quads (two triangles each, one polygon id per quad), at random places and
    turns in a 100-unit cube, as a mesh of foliage or particle cards."""
    rng = np.random.default_rng(seed)
    corners = np.array([[-0.5, 0, 0], [0.5, 0, 0], [0.5, 0, 1], [-0.5, 0, 1]])
    turn = rng.uniform(0, 2 * np.pi, count)
    rot = np.zeros((count, 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = (
        np.cos(turn), -np.sin(turn), np.sin(turn), np.cos(turn), 1)
    pos = (np.einsum("nij,kj->nki", rot, corners) + rng.uniform(0, 100, (count, 1, 3))).reshape(-1, 3)
    base = 4 * np.arange(count)[:, None]
    tris = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]]).astype(np.int32)
    ids = np.concatenate([np.arange(count), np.arange(count)]).astype(np.int32)
    return pos, tris, ids


def subdivide(positions, triangles, order="children"):
    """One 1-to-4 split of every triangle at its edges' midpoints (shared midpoints, so a
    closed manifold stays one). order "children": the four children of triangle i are
    triangles 4i .. 4i+3, near each other as a subdivision tool leaves them; "quarters": child k
    of every triangle in the k-th quarter of the list (the benchmark's order until 2026-12-24).
    The order matters to speed, Smart UV Project's most of all (docs/benchmarks.md)."""
    if order not in ("children", "quarters"):
        raise ValueError(f"subdivide: order must be 'children' or 'quarters', not {order!r}")
    m = len(triangles)
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    edges.sort(axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    midpoint = len(positions) + np.arange(len(unique))
    positions = np.concatenate([positions, 0.5 * (positions[unique[:, 0]] + positions[unique[:, 1]])])
    ab, bc, ca = midpoint[inverse[:m]], midpoint[inverse[m:2 * m]], midpoint[inverse[2 * m:]]
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    children = np.stack([np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))],
                        axis=1 if order == "children" else 0)
    return positions, children.reshape(-1, 3).astype(np.int32)


def blender_subdivide(positions, triangles):
    """One 1-to-4 split by Blender's own Subdivide (bmesh subdivide_edges, one cut): its
    positions, and its triangles in the order Blender leaves them."""
    import bmesh
    import bpy

    mesh = bpy.data.meshes.new("subdivide")
    bm = bmesh.new()
    try:
        mesh.from_pydata(positions.tolist(), [], triangles.tolist())
        bm.from_mesh(mesh)
        bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=1, use_grid_fill=True)
        bm.to_mesh(mesh)
        sides = np.empty(len(mesh.polygons), dtype=np.int32)
        mesh.polygons.foreach_get("loop_total", sides)
        if np.any(sides != 3):
            raise RuntimeError(f"Blender's Subdivide left {np.count_nonzero(sides != 3)} faces that are not triangles")
        corners = np.empty(3 * len(mesh.polygons), dtype=np.int32)
        mesh.polygons.foreach_get("vertices", corners)
        co = np.empty(3 * len(mesh.vertices), dtype=np.float32)
        mesh.vertices.foreach_get("co", co)
    finally:
        bm.free()
        bpy.data.meshes.remove(mesh)
    return co.reshape(-1, 3).astype(np.float64), corners.reshape(-1, 3)


def islands(triangles, corner_uv):
    """Connected components of corners: the three corners of a triangle are joined, and so are
    corners of one vertex with bit-identical uv (float32, as Blender stores it)."""
    m = len(triangles)
    parent = np.arange(3 * m)

    def find_all(p):
        while True:
            q = p[p]
            if np.array_equal(q, p):
                return p
            p = q

    pairs = [np.stack([3 * np.arange(m), 3 * np.arange(m) + 1], 1),
             np.stack([3 * np.arange(m), 3 * np.arange(m) + 2], 1)]
    uv32 = np.ascontiguousarray(corner_uv, dtype=np.float32).view(np.uint32)
    key = np.stack([triangles.ravel(), uv32[:, 0], uv32[:, 1]], 1)
    order = np.lexsort(key.T[::-1])
    same = np.all(key[order][1:] == key[order][:-1], axis=1)
    pairs.append(np.stack([order[1:][same], order[:-1][same]], 1))
    edges = np.concatenate(pairs)
    # Min-label propagation with pointer jumping: O(E log n) numpy passes.
    while True:
        a, b = parent[edges[:, 0]], parent[edges[:, 1]]
        lo = np.minimum(a, b)
        changed = a != b
        if not changed.any():
            break
        np.minimum.at(parent, a[changed], lo[changed])
        np.minimum.at(parent, b[changed], lo[changed])
        parent = find_all(parent)
    return len(np.unique(parent))


def measure(name, method, seconds, positions, triangles, corner_uv):
    d = paragraph.measure_distortion(positions, triangles, corner_uv)
    return (name, len(triangles), method, 1000 * seconds, d["l2_normalized"],
            d["linf_normalized"], d["flipped"], islands(triangles, corner_uv))


class BlenderMesh:
    """A triangle mesh object in a fresh factory-settings scene."""

    def __init__(self, positions, triangles):
        import bpy

        self.bpy = bpy
        for obj in list(bpy.data.objects):
            bpy.data.objects.remove(obj, do_unlink=True)
        for mesh in list(bpy.data.meshes):
            bpy.data.meshes.remove(mesh)
        mesh = bpy.data.meshes.new("bench")
        n, m = len(positions), len(triangles)
        mesh.vertices.add(n)
        mesh.vertices.foreach_set("co", positions.astype(np.float32).ravel())
        mesh.loops.add(3 * m)
        mesh.loops.foreach_set("vertex_index", triangles.astype(np.int32).ravel())
        mesh.polygons.add(m)
        mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * m, 3, dtype=np.int32))
        mesh.update(calc_edges=True)
        mesh.uv_layers.new(name="UVMap")
        self.obj = bpy.data.objects.new("bench", mesh)
        bpy.context.scene.collection.objects.link(self.obj)
        bpy.context.view_layer.objects.active = self.obj
        self.obj.select_set(True)
        self.mesh = mesh
        self.triangles = triangles

    def mark_seams(self, seam_edges):
        edges = np.empty(2 * len(self.mesh.edges), dtype=np.int64)
        self.mesh.edges.foreach_get("vertices", edges)
        edges = np.sort(edges.reshape(-1, 2), axis=1)
        n = len(self.mesh.vertices)
        keys = edges[:, 0] * n + edges[:, 1]
        order = np.argsort(keys)
        s = np.sort(np.asarray(seam_edges, dtype=np.int64), axis=1)
        found = order[np.searchsorted(keys, s[:, 0] * n + s[:, 1], sorter=order)]
        seams = np.zeros(len(self.mesh.edges), dtype=bool)
        seams[found] = True
        self.mesh.edges.foreach_set("use_seam", seams)

    def run(self, operator, **kwargs):
        """Runs a UV operator on the whole mesh in Edit Mode; returns (seconds, corner uv)."""
        bpy = self.bpy
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.select_all(action="SELECT")
        start = time.perf_counter()
        operator(**kwargs)
        seconds = time.perf_counter() - start
        bpy.ops.object.mode_set(mode="OBJECT")
        uv = np.empty(2 * len(self.mesh.loops), dtype=np.float32)
        self.mesh.uv_layers.active.data.foreach_get("uv", uv)
        # Loops of polygon p are 3p .. 3p + 2, in the order of triangles[p].
        return seconds, uv.reshape(-1, 2).astype(np.float64)


def bench(name, positions, triangles, polygon_ids, args, rows, only_default=False):
    """only_default: the default atlas and smart_project alone."""
    blender = None
    if not args.no_blender:
        import bpy

        blender = BlenderMesh(positions, triangles)
    # The default atlas and smart_project take turns, --repeat times each, and their medians are
    # reported: on a shared machine one run of either can be 30% off, and the speed target
    # compares the two. (Both are deterministic: the uvs of every run are the same.)
    times = {"para-graph": [], "smart_project": []}
    result = smart_uv = None
    for _ in range(args.repeat):
        start = time.perf_counter()
        try:
            result = paragraph.unwrap(positions, triangles, polygon_ids, charts="auto")
        except paragraph.ParagraphError as error:
            print(f"{name}: paragraph.unwrap(charts='auto') failed: {error}", file=sys.stderr)
            result = None
            break
        times["para-graph"].append(time.perf_counter() - start)
        if blender:
            seconds, smart_uv = blender.run(bpy.ops.uv.smart_project, island_margin=0.005)
            times["smart_project"].append(seconds)
    if result is not None:
        rows.append(measure(name, "para-graph", float(np.median(times["para-graph"])), positions, triangles,
                            result.corner_uv_for(triangles)))
    if only_default:
        if blender and not times["smart_project"]:  # the default atlas failed before its first turn
            seconds, smart_uv = blender.run(bpy.ops.uv.smart_project, island_margin=0.005)
            times["smart_project"].append(seconds)
        if blender:
            rows.append(measure(name, "smart_project", float(np.median(times["smart_project"])), positions,
                                triangles, smart_uv))
        return
    start = time.perf_counter()
    try:
        prims = paragraph.unwrap(positions, triangles, polygon_ids, charts="primitives")
        rows.append(measure(name, "para-graph prims", time.perf_counter() - start, positions, triangles,
                            prims.corner_uv_for(triangles)))
    except paragraph.ParagraphError as error:
        print(f"{name}: paragraph.unwrap(charts='primitives') failed: {error}", file=sys.stderr)
        prims = None
    result = result or prims
    if not blender:
        return
    if not times["smart_project"]:  # the default atlas failed before smart_project's first turn
        seconds, smart_uv = blender.run(bpy.ops.uv.smart_project, island_margin=0.005)
        times["smart_project"].append(seconds)
    rows.append(measure(name, "smart_project", float(np.median(times["smart_project"])), positions, triangles,
                        smart_uv))
    if result is None:
        return
    blender.mark_seams(result.seam_edges)
    if len(triangles) <= ABF_LIMIT or args.full:
        s, uv = blender.run(bpy.ops.uv.unwrap, method="ANGLE_BASED", margin=0.005)
        rows.append(measure(name, "ABF on our seams", s, positions, triangles, uv))
    s, uv = blender.run(bpy.ops.uv.unwrap, method="CONFORMAL", margin=0.005)
    rows.append(measure(name, "LSCM on our seams", s, positions, triangles, uv))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--max-faces", type=int, default=600_000)
    parser.add_argument("--full", action="store_true",
                        help=f"also run Blender's ABF above {ABF_LIMIT} faces")
    parser.add_argument("--no-blender", action="store_true", help="only Para-Graph")
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs of the default atlas and of smart_project, taking turns (medians reported)")
    parser.add_argument("--subdivided", action="store_true",
                        help="instead, the meshes subdivided to at least --min-faces faces (those up to "
                             "--max-faces), the default atlas and smart_project only")
    parser.add_argument("--min-faces", type=int, default=SUBDIVIDED_FACES,
                        help=f"with --subdivided, subdivide each mesh to at least this many faces ({SUBDIVIDED_FACES})")
    parser.add_argument("--face-order", choices=("children", "quarters", "blender"), default="children",
                        help="with --subdivided, the order of the subdivided faces: each triangle's children "
                             "together (default), each child in its own quarter of the list, or as Blender's "
                             "Subdivide leaves them (the positions then in float32, as Blender keeps them)")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    if args.min_faces != SUBDIVIDED_FACES and not args.subdivided:
        parser.error("--min-faces applies to --subdivided only")
    if args.face_order != "children" and not args.subdivided:
        parser.error("--face-order applies to --subdivided only")
    if args.face_order == "blender" and args.no_blender:
        parser.error("--face-order blender needs Blender (drop --no-blender)")
    if not args.no_blender:
        import bpy

        bpy.ops.wm.read_factory_settings(use_empty=True)
    rows = []
    for file in (*MESHES, *SUBDIVIDED_ONLY) if args.subdivided else MESHES:
        positions, triangles, ids = paragraph.read_mesh(DATA / file)
        if args.subdivided:
            times = 0
            while len(triangles) < args.min_faces:
                if args.face_order == "blender":
                    positions, triangles = blender_subdivide(positions, triangles)
                else:
                    positions, triangles = subdivide(positions, triangles, args.face_order)
                times += 1
            if len(triangles) <= args.max_faces:
                bench(f"{file} s{times}", positions, triangles, None, args, rows, only_default=True)
        elif len(triangles) <= args.max_faces:
            bench(file, positions, triangles, ids, args, rows)
    for nu, nv in () if args.subdivided else (*TORI, BIG_TORUS):
        if 2 * nu * nv <= args.max_faces:
            positions, triangles = torus(nu, nv)
            bench(f"torus {nu}x{nv}", positions, triangles, None, args, rows)
    if not args.subdivided and 2 * CARDS <= args.max_faces:
        positions, triangles, ids = cards(CARDS)
        bench(f"{CARDS} cards", positions, triangles, ids, args, rows, only_default=True)
    header = ("mesh", "faces", "method", "time ms", "L2 norm", "Linf norm", "flipped", "islands")
    width = max([18] + [len(r[0]) + 1 for r in rows])  # the mesh column
    print(f"{header[0]:<{width}}{header[1]:>8}  {header[2]:<19}{header[3]:>10}{header[4]:>9}"
          f"{header[5]:>11}{header[6]:>9}{header[7]:>9}")
    for r in rows:
        linf = f"{r[5]:.3f}" if math.isfinite(r[5]) else "inf"
        l2 = f"{r[4]:.3f}" if math.isfinite(r[4]) else "inf"
        print(f"{r[0]:<{width}}{r[1]:>8}  {r[2]:<19}{r[3]:>10.1f}{l2:>9}{linf:>11}{r[6]:>9}{r[7]:>9}")
    if args.no_blender:
        return
    # The targets of the parameterization issue, for the default unwrap against smart_project:
    # no flips, normalized L2 <= 1.10, at most a quarter of the islands, no slower.
    print()
    print(f"{'mesh':<{width}}{'L2<=1.10':>10}{'flips=0':>9}{'islands<=1/4':>14}{'time<=smart':>13}")
    by_mesh = {}
    for r in rows:
        by_mesh.setdefault(r[0], {})[r[2]] = r
    for mesh, methods in by_mesh.items():
        ours, smart = methods.get("para-graph"), methods.get("smart_project")
        if not ours or not smart:
            continue
        marks = (ours[4] <= 1.10, ours[6] == 0, 4 * ours[7] <= smart[7], ours[3] <= smart[3])
        print(f"{mesh:<{width}}" + "".join(f"{'yes' if m else 'no':>{w}}" for m, w in zip(marks, (10, 9, 14, 13))))


if __name__ == "__main__":
    main()
