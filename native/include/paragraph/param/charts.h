#pragma once
// Chart parameterization of primitives (paper, Section 3.1) and the atlas of a segmentation.
// Cones map to a disk; cylinders are cut along the pre-image of the shortest segment between
// their two boundary images and unfolded to a square (Section 3.1.1); bodies are cut
// iteratively until one boundary remains, then mapped as a disk (Section 3.1.2).
#include <string>
#include <utility>
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/param/barycentric.h"
#include "paragraph/param/metrics.h"
#include "paragraph/param/pack.h"
#include "paragraph/param/relax.h"
#include "paragraph/segment/segmentation.h"

namespace paragraph::param {

enum class DiskDomain { Circle, Square };
enum class CylinderDomain {
  Square,     // unit square: the two loops on opposite sides, the cut copies on the others
  Rectangle,  // width / height = mean circumference / length: lower stretch on long tubes
  Annulus,    // the paper's Omega': outer loop on the unit circle, inner loop free, no cut
};
const char* to_string(DiskDomain domain);
const char* to_string(CylinderDomain domain);

struct ChartOptions {
  WeightKind weights = WeightKind::ShapePreserving;
  DiskDomain disk = DiskDomain::Circle;
  CylinderDomain cylinder = CylinderDomain::Square;  // relaxed: Square starts from the Rectangle
  bool center_critical_point = true;  // cones: the extremum of f goes to the disk's centre
  bool reduce_stretch = false;        // iterative reweighting after the map (keeps injectivity)
  StretchReductionOptions reduction;
  // Free-boundary relaxation after the fixed-boundary map (relax.h): far lower stretch, still
  // injective; a cylinder's cut copies stay tied by a translation. The domain is then no
  // longer the circle or square (the chart's domain gets the suffix "+relaxed").
  bool relax = false;
  RelaxOptions relax_options;
  // Relaxed charts of at least this many vertices (0: none; disks on the conformal start and
  // cylinders) are mapped as a coarse chart of a third as many first, but of at most this
  // many, by collapsing interior vertices, and the collapsed vertices are then put back and
  // relaxed locally; the cut maps of cylinders and bodies that large are computed on a coarse
  // chart too, relaxed or not. Far faster on large charts, at about the same stretch. (From
  // 15,000 on rather than from 45,000: a chart of 20,000 to 45,000 vertices relaxed at full
  // size took seconds on the subdivided horse, 34 s in all against 15 s now, same stretch.)
  int coarse_chart_vertices = 15000;
  // Cone and body charts and one-chart components with normalized L2 stretch above this (0:
  // never) are slit open. A cone first from its tip (the extremum of f) to its boundary, then,
  // while it helps, from the vertex the chart stretches most (at most 4 slits); a body, on top
  // of its loop cuts, from its most stretched vertices (at most 4); a component from its
  // most stretched vertices (at most 2; above 100,000 faces, where each slit maps a large
  // component again, only when its stretch is above twice this). Each slit is kept only if
  // the chart stays injective and the slit takes 5% off its stretch above isometry. A long
  // cone squeezed into a disk crowds its tip exponentially; slit open, it unrolls like a paper
  // cone. build_atlas sets it to its stretch threshold.
  double slit_above = 0.0;
};

struct Chart {
  int primitive = -1;                  // -1: a whole component (Components or Auto layout)
  int component = -1;
  PrimitiveType type = PrimitiveType::Cone;
  std::string domain;                  // "circle", "square", "rectangle", "annulus"
  TriMesh mesh;                        // the primitive's own mesh, cut open (disk unless annulus)
  std::vector<int> vertex_source;      // chart vertex -> Segmentation::mesh vertex
  std::vector<int> face_source;        // chart face -> Segmentation::mesh face (same corner order)
  UVs uv;                              // per chart vertex, in the chart's own domain
  std::vector<std::vector<int>> cuts;  // each cut as a path of Segmentation::mesh vertices
  std::vector<std::pair<int, int>> cut_copies;  // chart vertices that are copies of one vertex
  DistortionReport distortion;
  InjectivityReport injectivity;
  std::vector<std::string> notes;
};

// "cone", "cylinder", "body", or "component" for a single-chart map of a whole component.
const char* chart_kind(const Chart& chart);

// Parameterizes one primitive. A primitive with handles (segment_mesh leaves one only when every
// split failed, and check_segmentation reports it) is first cut open along non-separating
// cycles (also when it has no loop at all). Throws TopologyError if it is a closed sphere or
// its handles cannot be cut.
Chart parameterize_primitive(const Segmentation& segmentation, const Topology& topology, int primitive,
                             const ChartOptions& options = {});

// Single-chart map of a whole component (paper, Figure 15): the handles the Reeb graph exposes
// are cut open along their contours (the shared loops off a spanning tree of the shape graph),
// which leaves a genus-0 surface; it is then cut like a body until one boundary remains and
// mapped as a disk.
Chart parameterize_component(const Segmentation& segmentation, const Topology& topology, int component,
                             const ChartOptions& options = {});

enum class ChartLayout {
  Primitives,  // one chart per primitive (Section 3)
  Components,  // one chart per connected component (Figure 15)
  Auto,        // per component: one chart if its stretch is within stretch_threshold, else
               // one chart per primitive (with adaptive splits); fewer islands where they pay
};
const char* to_string(ChartLayout layout);

struct AtlasOptions {
  ChartOptions chart;
  PackOptions pack;
  ChartLayout layout = ChartLayout::Primitives;
  // The stretch the atlas aims at. Adaptive segmentation (Section 3.3): primitive charts
  // whose normalized L2 stretch exceeds it are split along an iso-contour of f and
  // re-parameterized, at most max_splits times in all. In Auto layout a component stays one
  // chart when that chart's stretch is within it, and a cone above it is first slit open from its
  // tip and a component chart from its most stretched vertices before either is judged
  // (ChartOptions::slit_above). 0 turns all of it off (Auto is then Primitives).
  double stretch_threshold = 0.0;
  int max_splits = 16;
};

struct Atlas {
  std::vector<Chart> charts;
  std::vector<ChartPlacement> placements;  // chart uv -> atlas uv in [0,1]^2
  UVs corner_uv;                           // 3F by 2 over Segmentation::mesh faces (3f + c)
  std::vector<std::pair<int, int>> seam_edges;  // Segmentation::mesh vertex pairs, u < v
  DistortionReport total;                  // over the packed atlas
  std::vector<std::string> notes;          // components kept whole, adaptive splits, and why
  double param_ms = 0, pack_ms = 0;
};

// Parameterizes every primitive and packs the charts. With a stretch threshold it may split
// primitives of `segmentation` (hence non-const).
Atlas build_atlas(Segmentation& segmentation, const AtlasOptions& options = {});

}  // namespace paragraph::param
