"""Para-Graph: graph-based segmentation of triangle meshes into cones, cylinders and bodies.

After Patanè, Spagnuolo and Falcidieno, "Para-Graph: graph-based parameterization of triangle
meshes with arbitrary genus" (Section 2): a mapping function f on the surface induces an
Extended Reeb graph, whose critical areas and arcs give genus-0 primitives with one (cone), two
(cylinder) or three or more (body) boundary loops.

    >>> import paragraph
    >>> positions, triangles, polygon_ids = paragraph.read_mesh("tests/data/torus.off")
    >>> seg = paragraph.segment(positions, triangles, polygon_ids, field="height", axis="z")
    >>> seg.counts, seg.cycles
    >>> atlas = paragraph.unwrap(positions, triangles, polygon_ids, axis="z")  # Section 3
    >>> atlas.corner_uv.shape, len(atlas.charts), atlas.total["l2_normalized"]

Arrays: positions float64 (n, 3), triangles int32 (m, 3), polygon_ids int32 (m,). Any
array-like is accepted and converted (index arrays must hold integers: floats are refused,
not rounded); a wrong shape or kind raises InvalidInputError naming it.

Errors: every error is a ParagraphError. InvalidInputError (also a ValueError) for a mesh the
algorithms cannot accept, TopologyError and SolverError (RuntimeError) for internal failures,
IOError (an OSError, not the builtin alias) for files. A bad option of segment() raises a plain
ValueError naming the option.
"""

from __future__ import annotations

import numbers
import os
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from ._core import (
    InvalidInputError,
    ParagraphError,
    Segmentation,
    SolverError,
    TopologyError,
)

# paragraph.IOError mirrors the C++ paragraph::IOError. It is not in __all__ so that
# `from paragraph import *` never shadows the builtin IOError.
IOError = _core.IOError  # noqa: A001

__version__ = "0.1.0"

__all__ = [
    "FIELDS",
    "BOUNDARY_MODES",
    "CHART_LAYOUTS",
    "DEFAULT_STRETCH_THRESHOLD",
    "DEFAULT_COARSE_CHART_VERTICES",
    "InvalidInputError",
    "ParagraphError",
    "Segmentation",
    "SolverError",
    "TopologyError",
    "CYLINDER_DOMAINS",
    "DISK_DOMAINS",
    "Unwrap",
    "WEIGHTS",
    "atlas_overlaps",
    "measure_distortion",
    "mend_flat_polygons",
    "read_mesh",
    "segment",
    "unwrap",
    "validate_mesh",
]

#: Mapping functions accepted by segment(field=...).
FIELDS = ("height", "distance", "geodesic", "integral-geodesic", "curvature-extrema", "custom")
#: Region boundary modes accepted by segment(boundary=...).
BOUNDARY_MODES = ("edges", "exact")
#: Barycentric weights accepted by unwrap(weights=...).
WEIGHTS = ("shape-preserving", "uniform", "mean-value")
#: Parameter domains of cones and bodies, unwrap(disk=...).
DISK_DOMAINS = ("circle", "square")
#: Parameter domains of cylinders, unwrap(cylinder=...).
CYLINDER_DOMAINS = ("square", "rectangle", "annulus")
#: How unwrap(charts=...) groups faces into charts.
CHART_LAYOUTS = ("auto", "primitives", "components")
#: The normalized L2 stretch unwrap() aims at by default when it relaxes.
DEFAULT_STRETCH_THRESHOLD = 1.1
#: Relaxed charts from this many vertices on go through a coarse chart, unwrap(coarse_chart_vertices=...).
DEFAULT_COARSE_CHART_VERTICES = 15000

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}

ArrayLike = Union[np.ndarray, Sequence]


def read_mesh(path: Union[str, os.PathLike]) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reads an OBJ, OFF, PLY or STL file.

    N-gons are triangulated; polygon_ids[t] is the file's face index of triangle t, so that
    segment() never separates the triangles of one polygon in 'edges' mode.

    Returns:
        (positions float64 (n, 3), triangles int32 (m, 3), polygon_ids int32 (m,)).
    Raises:
        paragraph.IOError (an OSError) if the file cannot be read.
    """
    path = os.fspath(path)
    if not isinstance(path, str):
        raise ValueError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    return _core.read_mesh(path)


def validate_mesh(positions: ArrayLike, triangles: ArrayLike,
                  polygon_ids: Optional[ArrayLike] = None) -> dict:
    """Checks a mesh the way segment() does, without segmenting it.

    Returns a dict: reoriented_faces, unreferenced_vertices, components, boundary_loops and
    triangles (int32 (m, 3), consistently oriented).
    Raises:
        InvalidInputError naming the defect: empty mesh, wrong shape, out-of-range index,
        NaN/inf coordinate, repeated index in a face, zero-area or repeated face, non-manifold
        edge or vertex, non-orientable component, polygon_ids of the wrong size.
    """
    return _core.validate_mesh(positions, triangles, polygon_ids)


def mend_flat_polygons(positions: ArrayLike, triangles: ArrayLike,
                       polygon_ids: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
    """Triangulates again, by ear clipping, every polygon whose triangles hold one of zero area
    (as segment() would reject) while the polygon itself need not: a quad with three corners in
    a line, which Blender's tessellation may split along that line.

    A polygon keeps its corners and its number of triangles, in the same rows; one with no
    simple outline, or whose ear clipping is flat too, is left as it was.
    Returns (triangles int32 (m, 3), the ids of the polygons changed, ascending).
    """
    return _core.mend_flat_polygons(positions, triangles, polygon_ids)


def _option_error(name: str, value, expected: str) -> ValueError:
    return ValueError(f"{name} must be {expected}, got {value!r}")


def _int_option(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise _option_error(name, value, f"an integer >= {minimum}")
    if value < minimum:
        raise _option_error(name, value, f"an integer >= {minimum}")
    return int(value)


def _vector3(name: str, value) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise _option_error(name, value, "a 3-vector of finite numbers") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise _option_error(name, value, "a 3-vector of finite numbers")
    return v


def _axis(value) -> Optional[np.ndarray]:
    if value is None:
        return None
    if isinstance(value, str):
        key = value.lower()
        if key not in _AXES:
            raise _option_error("axis", value, "None, 'x', 'y', 'z' or a 3-vector")
        return np.array(_AXES[key])
    v = _vector3("axis", value)
    if not np.linalg.norm(v) > 0:
        raise _option_error("axis", value, "a non-zero 3-vector")
    return v


def segment(
    positions: ArrayLike,
    triangles: ArrayLike,
    polygon_ids: Optional[ArrayLike] = None,
    *,
    field: str = "height",
    axis: Union[None, str, ArrayLike] = None,
    center: Optional[ArrayLike] = None,
    sources: Optional[Sequence[int]] = None,
    base_points: int = 24,
    custom_field: Optional[ArrayLike] = None,
    levels: int = 16,
    boundary: str = "edges",
    max_refinement_depth: int = 5,
) -> Segmentation:
    """Segments a triangle mesh into cones, cylinders and bodies (paper, Section 2).

    Args:
        positions: float (n, 3) vertex coordinates.
        triangles: int (m, 3) vertex indices; orientation is made consistent per component.
        polygon_ids: int (m,), the input polygon of each triangle (e.g. a quad's two
            triangles share an id); in 'edges' mode the triangles of one polygon always end up
            in the same primitive. None: every triangle is its own polygon.
        field: the mapping function f, one of FIELDS:
            'height' (f = <x, axis>), 'distance' (|x - center|), 'geodesic' (heat-method
            distance from `sources`), 'integral-geodesic' (sum of geodesic distances from
            `base_points` spread samples), 'curvature-extrema' (geodesic distance from
            automatically found curvature extrema), 'custom' (`custom_field`).
        axis: 'height' only. None (the longest bounding-box axis), 'x', 'y', 'z' or a
            non-zero 3-vector.
        center: 'distance' only. A 3-vector; None = area-weighted barycenter.
        sources: 'geodesic' only. Vertex indices; None = one farthest-point seed per component.
        base_points: 'integral-geodesic' only. Number of base points (>= 1).
        custom_field: 'custom' only (and required there). One finite value per vertex.
        levels: contour levels per component (>= 1), uniform over the component's range of f.
        boundary: 'edges' (region boundaries follow mesh edges; the mesh is unchanged) or
            'exact' (iso-contours inserted, triangles split; see Segmentation.source_face).
        max_refinement_depth: sub-level halvings tried inside a band holding a handle (>= 0).

    Returns:
        A Segmentation (see its properties: primitives, primitive_of_face, loops, components,
        cycles, counts, field, notes, timings, report_json()).

    Raises:
        ValueError: a bad option (the message names it).
        InvalidInputError: the mesh (or sources / custom_field data) cannot be accepted.
        TopologyError, SolverError: an internal guarantee failed.
    """
    if not isinstance(field, str) or field not in FIELDS:
        raise _option_error("field", field, "one of " + ", ".join(repr(f) for f in FIELDS))
    if not isinstance(boundary, str) or boundary not in BOUNDARY_MODES:
        raise _option_error("boundary", boundary, "'edges' or 'exact'")
    levels = _int_option("levels", levels, 1)
    base_points = _int_option("base_points", base_points, 1)
    max_refinement_depth = _int_option("max_refinement_depth", max_refinement_depth, 0)

    def only_for(name: str, value, kind: str) -> None:
        if value is not None and field != kind:
            raise ValueError(f"{name} is only used with field={kind!r}, not field={field!r}")

    only_for("axis", axis, "height")
    only_for("center", center, "distance")
    only_for("sources", sources, "geodesic")
    only_for("custom_field", custom_field, "custom")

    axis_vector = _axis(axis)
    center_vector = None if center is None else _vector3("center", center)
    source_array = None
    if sources is not None:
        try:
            source_array = np.asarray(sources)
        except (TypeError, ValueError):
            raise _option_error("sources", sources, "a sequence of vertex indices") from None
        if source_array.ndim != 1 or source_array.size == 0 or (
                source_array.dtype.kind not in "iu"):
            raise _option_error("sources", sources, "a non-empty sequence of vertex indices")
    values = None
    if field == "custom":
        if custom_field is None:
            raise ValueError("field='custom' needs custom_field: one value per vertex")
        try:
            values = np.asarray(custom_field, dtype=np.float64)
        except (TypeError, ValueError):
            raise _option_error("custom_field", custom_field, "one number per vertex") from None
        if values.ndim != 1:
            raise ValueError(f"custom_field must have shape (n,), got {values.shape}")
        if not np.all(np.isfinite(values)):
            bad = np.flatnonzero(~np.isfinite(values))
            raise InvalidInputError(f"custom_field has {bad.size} non-finite values, first at vertex "
                                    f"{int(bad[0])}")
        try:
            n = len(positions)
        except TypeError:
            n = None  # not a sequence: _core reports the shape of positions
        if n is not None and values.shape[0] != n:
            raise ValueError(f"custom_field must have one value per vertex: shape ({n},), got "
                             f"{values.shape}")

    return _core.segment_mesh(
        positions, triangles, polygon_ids,
        field=field, axis=axis_vector, center=center_vector, sources=source_array,
        base_points=base_points, custom_field=values, levels=levels, boundary=boundary,
        max_refinement_depth=max_refinement_depth)


# ----------------------------------------------------------------------------- parameterization


def _choice(name: str, value, choices: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise _option_error(name, value, "one of " + ", ".join(repr(c) for c in choices))
    return value


def _float_option(name: str, value, minimum: float, maximum: float = float("inf"),
                  closed: bool = False) -> float:
    expected = f"a number in [{minimum}, {maximum}{']' if closed else ')'}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _option_error(name, value, expected)
    value = float(value)
    if not (minimum <= value and (value <= maximum if closed else value < maximum)):
        raise _option_error(name, value, expected)
    return value


@dataclass(frozen=True)
class Unwrap:
    """Result of paragraph.unwrap(): a packed atlas of charts (per primitive or per component).

    Attributes:
        corner_uv: float64 (3F, 2), the uv of corner c of face f in row 3f + c, over the faces
            (and corner order) of segmentation.triangles; every uv lies in [0, 1]^2. In 'edges'
            mode the faces are the input triangles; use corner_uv_for() to get the input's
            corner order.
        seam_edges: int32 (k, 2), vertex pairs (u < v) of segmentation's mesh where the uv map
            is discontinuous: chart boundaries, the cuts that opened cylinders and bodies, and
            slits.
        charts: one dict per chart: primitive, type ('cone'|'cylinder'|'body'), domain
            ('circle'|'square'|'rectangle'|'annulus'), faces (int32, faces of the
            segmentation), l2, linf, l2_normalized, linf_normalized, angle_distortion,
            area_distortion, flipped, degenerate, injective, boundary_simple, area_3d,
            area_uv, cuts (list of int32 vertex paths), notes.
        total: the same distortion measures over the whole packed atlas.
        segmentation: the Segmentation the charts come from (after any adaptive splits).
        notes: which components stayed one chart (auto layout), what adaptive splitting did,
            and why.
        timings: param_ms, pack_ms, total_ms of the parameterization (segmentation timings
            are in segmentation.timings).
    """

    corner_uv: np.ndarray
    seam_edges: np.ndarray
    charts: List[dict]
    total: dict
    segmentation: Segmentation
    notes: List[str]
    timings: dict

    @property
    def chart_faces(self) -> List[np.ndarray]:
        """Faces of each chart (int32 arrays), e.g. for atlas_overlaps()."""
        return [c["faces"] for c in self.charts]

    def corner_uv_for(self, triangles: ArrayLike) -> np.ndarray:
        """corner_uv reordered to the corners of `triangles` (the triangles given to unwrap).

        segment() may reorient faces so that a component is consistently oriented; row 3t + c
        of the result is the uv of vertex triangles[t][c] whatever the orientation chosen.
        Raises ValueError if the triangles are not the segmented ones (e.g. 'exact' mode split
        them) or a triangle's vertices do not match.
        """
        tris = np.asarray(triangles)
        seg_tris = self.segmentation.triangles
        if tris.shape != seg_tris.shape:
            raise ValueError(f"triangles has shape {tris.shape}, the segmentation {seg_tris.shape}"
                             " (boundary='exact' splits triangles: use segmentation.triangles)")
        source = self.segmentation.source_vertex
        mapped = source[seg_tris]  # input vertex of each segmented corner
        # Most triangles keep their corners in order; only the others (reoriented ones, or ones
        # that do not match) are sorted out corner by corner.
        differ = np.flatnonzero((mapped != tris).any(axis=1))
        if not len(differ):
            return self.corner_uv.copy()
        rows = 3 * np.arange(len(tris))[:, None] + np.arange(3)
        match = mapped[differ, None, :] == tris[differ, :, None]  # (k, input corner, segmented corner)
        ok = match.sum(axis=2) == 1
        if not np.all(ok):
            bad = int(differ[np.flatnonzero(~ok.all(axis=1))[0]])
            raise ValueError(f"triangle {bad} {tris[bad].tolist()} is not a segmented triangle "
                             f"({mapped[bad].tolist()})")
        rows[differ] = 3 * differ[:, None] + np.argmax(match, axis=2)
        return self.corner_uv[rows.ravel()]

    def __repr__(self) -> str:
        return (f"<paragraph.Unwrap: {len(self.charts)} charts, {len(self.seam_edges)} seam "
                f"edges, L2 {self.total['l2_normalized']:.4g}, Linf "
                f"{self.total['linf_normalized']:.4g}, {self.total['flipped']} flipped>")


def unwrap(
    positions: ArrayLike,
    triangles: ArrayLike,
    polygon_ids: Optional[ArrayLike] = None,
    *,
    field: str = "height",
    axis: Union[None, str, ArrayLike] = None,
    center: Optional[ArrayLike] = None,
    sources: Optional[Sequence[int]] = None,
    base_points: int = 24,
    custom_field: Optional[ArrayLike] = None,
    levels: int = 16,
    boundary: str = "edges",
    max_refinement_depth: int = 5,
    weights: str = "shape-preserving",
    disk: str = "circle",
    cylinder: str = "square",
    reduce_stretch: bool = False,
    relax: bool = True,
    charts: str = "auto",
    stretch_threshold: Optional[float] = None,
    margin: float = 0.005,
    coarse_chart_vertices: int = DEFAULT_COARSE_CHART_VERTICES,
) -> Unwrap:
    """Segments a mesh and parameterizes it into one packed atlas (Sections 2-3).

    Cones map to a disk, cylinders are cut along a shortest path between their loops and
    unfolded, bodies are cut until one boundary remains; each chart is a barycentric map onto
    a convex domain (injective by Tutte / Floater), then relaxed with a free boundary, scaled
    to its 3D area and packed into [0, 1]^2. With charts='auto' a whole component is one
    chart wherever that keeps the stretch within stretch_threshold.

    Args:
        positions, triangles, polygon_ids, field ... max_refinement_depth: as in segment().
            With polygon_ids a polygon's triangles stay in one chart; a cut of a cylinder or
            body may still run along a polygon's inner diagonal (corner_uv_for and the Blender
            operator check for it).
        weights: barycentric weights, one of WEIGHTS ('shape-preserving' = Floater 1997).
        disk: domain of cones and bodies, one of DISK_DOMAINS.
        cylinder: domain of cylinders, one of CYLINDER_DOMAINS ('annulus' needs no cut).
        reduce_stretch: reweight each chart by its per-vertex stretch (keeps injectivity).
        relax: after the fixed-boundary map, let the boundary move and minimize the symmetric
            Dirichlet energy without ever flipping a triangle or overlapping the boundary
            (far lower stretch); False keeps the paper's circle / square domains.
        charts: one of CHART_LAYOUTS. 'primitives': one chart per primitive. 'components':
            one chart per connected component (paper, Figure 15): handles are cut along their
            contours, the rest like a body; such charts have type 'component'. 'auto': per
            component, its one chart if that chart's normalized L2 stretch is within
            stretch_threshold, else one chart per primitive (notes say which and why);
            with stretch_threshold 0 it is 'primitives'.
        stretch_threshold: the normalized L2 stretch aimed at: cone and body charts above it
            are slit open (cones from their tip), charts still above it are split along an
            iso-contour of f and re-parameterized (paper, Section 3.3), or, where no contour
            splits one to less stretch, replaced by disks of bounded curvature grown on it if
            those stretch less, and charts='auto' keeps components within it whole; 0 = none
            of these, else at least 1. Default
            DEFAULT_STRETCH_THRESHOLD (1.1) when relax is on, 0 with the fixed domains.
        margin: gap between packed charts and to the border, in [0, 0.2] (as the CLI's and the
            add-on's).
        coarse_chart_vertices: relaxed charts of at least this many vertices are mapped as a
            coarse chart of a third as many, at most this many, first (interior vertices
            collapsed), then the collapsed vertices are put back and relaxed locally: far
            faster on large charts at about the same stretch. 0 relaxes every chart at full
            size.

    Returns:
        An Unwrap (corner_uv, seam_edges, charts, total, segmentation, notes, timings).

    Raises:
        ValueError for a bad option; InvalidInputError, TopologyError, SolverError as segment().
    """
    weights = _choice("weights", weights, WEIGHTS)
    disk = _choice("disk", disk, DISK_DOMAINS)
    cylinder = _choice("cylinder", cylinder, CYLINDER_DOMAINS)
    if not isinstance(reduce_stretch, (bool, np.bool_)):
        raise _option_error("reduce_stretch", reduce_stretch, "True or False")
    if not isinstance(relax, (bool, np.bool_)):
        raise _option_error("relax", relax, "True or False")
    charts = _choice("charts", charts, CHART_LAYOUTS)
    if stretch_threshold is None:
        stretch_threshold = DEFAULT_STRETCH_THRESHOLD if relax else 0.0
    stretch_threshold = _float_option("stretch_threshold", stretch_threshold, 0.0)
    if 0 < stretch_threshold < 1:
        raise ValueError(f"stretch_threshold: normalized stretch is at least 1, so {stretch_threshold} "
                         "would split every chart; use 0 (off) or a value >= 1")
    margin = _float_option("margin", margin, 0.0, 0.2, closed=True)
    coarse_chart_vertices = _int_option("coarse_chart_vertices", coarse_chart_vertices, 0)
    seg = segment(positions, triangles, polygon_ids, field=field, axis=axis, center=center,
                  sources=sources, base_points=base_points, custom_field=custom_field,
                  levels=levels, boundary=boundary, max_refinement_depth=max_refinement_depth)
    result = _core.build_atlas(seg, weights=weights, disk=disk, cylinder=cylinder,
                               reduce_stretch=bool(reduce_stretch), relax=bool(relax),
                               charts=charts,
                               stretch_threshold=stretch_threshold, margin=margin,
                               coarse_chart_vertices=coarse_chart_vertices)
    return Unwrap(corner_uv=result["corner_uv"], seam_edges=result["seam_edges"],
                  charts=result["charts"], total=result["total"], segmentation=seg,
                  notes=result["notes"], timings=result["timings"])


def measure_distortion(positions: ArrayLike, triangles: ArrayLike, uv: ArrayLike,
                       corner_uvs: bool = True, faces: Optional[ArrayLike] = None) -> dict:
    """Distortion of any parameterization of a triangle mesh (paper, Table 2; Sander et al.).

    The mesh is taken as given (not validated, not reoriented): a triangle whose uv is
    clockwise counts as flipped.

    Args:
        positions: float (n, 3); triangles: int (m, 3).
        uv: float (3m, 2), row 3f + c for corner c of face f (corner_uvs=True), or (n, 2) per
            vertex (corner_uvs=False).
        faces: the faces to measure (None: all).

    Returns:
        dict: l2, linf (raw stretch), l2_normalized, linf_normalized (1 = isometric up to
        scale), angle_distortion (1 = conformal), area_distortion (1 = equiareal), area_3d,
        area_uv, flipped, degenerate (exact orientation tests).
    """
    return _core.measure_distortion(positions, triangles, uv, bool(corner_uvs), faces)


def atlas_overlaps(corner_uv: ArrayLike, chart_faces: Sequence[ArrayLike],
                   return_pairs: bool = False):
    """True if two triangles of the given faces overlap with positive area in uv.

    Shared edges and vertices do not count; triangles within one chart are compared too.
    corner_uv: float (3F, 2) as in Unwrap.corner_uv; chart_faces: face indices per chart.
    With return_pairs, returns (overlaps, int32 (k, 2) pairs of chart indices, i <= j).
    """
    overlaps, pairs = _core.atlas_overlaps(corner_uv, list(chart_faces))
    return (overlaps, pairs) if return_pairs else overlaps
