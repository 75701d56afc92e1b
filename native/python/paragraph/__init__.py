"""Para-Graph: graph-based segmentation of triangle meshes into cones, cylinders and bodies.

After Patanè, Spagnuolo and Falcidieno, "Para-Graph: graph-based parameterization of triangle
meshes with arbitrary genus" (Section 2): a mapping function f on the surface induces an
Extended Reeb graph, whose critical areas and arcs give genus-0 primitives with one (cone), two
(cylinder) or three or more (body) boundary loops.

    >>> import paragraph
    >>> positions, triangles, polygon_ids = paragraph.read_mesh("tests/data/torus.off")
    >>> seg = paragraph.segment(positions, triangles, polygon_ids, field="height", axis="z")
    >>> seg.counts, seg.cycles

Arrays: positions float64 (n, 3), triangles int32 (m, 3), polygon_ids int32 (m,). Any
array-like is accepted and converted; a wrong shape raises InvalidInputError naming it.

Errors: every error is a ParagraphError. InvalidInputError (also a ValueError) for a mesh the
algorithms cannot accept, TopologyError and SolverError (RuntimeError) for internal failures,
IOError (an OSError, not the builtin alias) for files. A bad option of segment() raises a plain
ValueError naming the option.
"""

from __future__ import annotations

import numbers
import os
from typing import Optional, Sequence, Tuple, Union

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
    "InvalidInputError",
    "ParagraphError",
    "Segmentation",
    "SolverError",
    "TopologyError",
    "read_mesh",
    "segment",
    "validate_mesh",
]

#: Mapping functions accepted by segment(field=...).
FIELDS = ("height", "distance", "geodesic", "integral-geodesic", "curvature-extrema", "custom")
#: Region boundary modes accepted by segment(boundary=...).
BOUNDARY_MODES = ("edges", "exact")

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
            raise ValueError(f"custom_field has {bad.size} non-finite values, first at vertex "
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
