#include "paragraph/param/charts.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <sstream>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "chart_detail.h"
#include "grow_disks.h"
#include "paragraph/errors.h"
#include "paragraph/parallel.h"
#include "paragraph/union_find.h"

namespace paragraph::param {

using namespace detail;

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The injectivity of a chart whose distortion was just measured on its uv: that measure tested
// every triangle's orientation with the same exact predicate, so where it found none flipped or
// flat only the boundary is left to test (on the 590k-face torus one pass over its triangles
// less). Otherwise the full test lists the bad triangles.
InjectivityReport measured_injectivity(const Chart& chart, const std::vector<int>& boundary) {
  if (chart.distortion.flipped + chart.distortion.degenerate > 0)
    return check_injective(chart.mesh.triangles, chart.uv, boundary);
  return check_injective(Triangles(0, 3), chart.uv, boundary);
}

// A primitive's chart; in exact mode the cuts inserted into the mesh come in exact_cuts.
Chart parameterize_cut_primitive(const Segmentation& seg, const Topology& topology, int prim,
                                 const ChartOptions& options, const std::vector<std::vector<int>>& exact_cuts);

// Each component's faces, primitives and the contour loops its primitives share, in index
// order, found in one pass over the mesh for all components (a pass per component was
// quadratic: 30,000 separate cards took 8.8 s to chart).
struct ComponentParts {
  std::vector<std::vector<int>> faces, prims;
  std::vector<std::vector<const BoundaryLoop*>> loops;
};
ComponentParts component_parts(const Segmentation& seg, int components);

// parameterize_component, except that with `estimated` a chart that its coarse chart measures
// above ChartOptions::slit_above, and that no slit follows, is left there (Auto charts such a
// component per primitive): its uv has no rows, distortion.l2_normalized is the coarse chart's
// and *estimated is set.
Chart chart_of_component(const Segmentation& seg, const Topology& topology, int component, const ComponentParts& parts,
                         const ChartOptions& options, bool* estimated);

// Chart vertices that share a mesh vertex, each paired with the first of them: the cut copies
// of a chart extracted with cut edges.
std::vector<std::pair<int, int>> copies_of(const Chart& chart) {
  std::unordered_map<int, int> first;
  std::vector<std::pair<int, int>> pairs;
  for (int v = 0; v < static_cast<int>(chart.vertex_source.size()); ++v) {
    const auto [it, fresh] = first.emplace(chart.vertex_source[v], v);
    if (!fresh) pairs.emplace_back(it->second, v);
  }
  return pairs;
}

// Cuts a chart extracted from `faces` along cut_edges open along non-separating cycles
// (tree-cotree) until it has genus 0 or no cycle is left, re-extracting it each time; the
// cycles join cut_edges and chart.cuts, and a note says what was cut. A cycle through the
// boundary that leaves the chart in pieces, or no lower genus, is taken back and the next
// candidate tried (a few per handle). what: "primitive" or "component", for the note.
void cut_handles(const Segmentation& seg, const Topology& topology, const std::vector<int>& faces,
                 std::unordered_set<long long>& cut_edges, Chart& chart, const char* what) {
  constexpr int kAttemptsPerHandle = 8;
  auto genus = [](const Topology& t) { return genus_of(t, static_cast<int>(mesh_boundary_loops(t).size())); };
  Topology t = build_topology(chart.mesh);
  const int handles = genus(t);
  int cut = 0, left = handles;
  for (int attempt = 0; left > 0 && cut < handles && attempt < kAttemptsPerHandle;) {
    const std::vector<int> cycle = handle_cycle(chart.mesh, t, attempt);
    if (cycle.size() < 3) break;
    std::vector<int> path;
    for (int v : cycle) path.push_back(chart.vertex_source[v]);
    path.push_back(path.front());
    std::vector<long long> added;
    for (size_t i = 1; i < path.size(); ++i)
      if (cut_edges.insert(edge_key(path[i - 1], path[i])).second) added.push_back(edge_key(path[i - 1], path[i]));
    Chart opened;
    opened.primitive = chart.primitive;
    opened.type = chart.type;
    opened.component = chart.component;
    Topology opened_t = extract_faces(seg, topology, faces, cut_edges, opened);
    const int opened_genus = genus(opened_t);
    if (face_components(opened_t).count != 1 || opened_genus >= left) {
      for (const long long key : added) cut_edges.erase(key);
      ++attempt;
      continue;
    }
    opened.notes = std::move(chart.notes);
    opened.cuts = std::move(chart.cuts);
    opened.cuts.push_back(std::move(path));
    chart = std::move(opened);
    t = std::move(opened_t);
    left = opened_genus;
    ++cut;
    attempt = 0;
  }
  if (handles > 0)
    chart.notes.push_back(std::string("the ") + what + " had genus " + std::to_string(handles) + ": cut open along " +
                          std::to_string(cut) + " handle cycle(s)" + (left == 0 ? "" : ", not enough"));
}

// The chart's distortion and injectivity, measured on its uv. inner: the loops besides the
// outer one `boundary` (an annulus's). Unflipped triangles inside a simple outer loop make a
// disk injective, not a chart with holes: a free inner loop (the annulus's, collapsing on a
// thin tube) can cross itself or lap over the ring round it, so such a chart is also tested
// for inner loops that are not simple and for overlapping itself.
void measure(Chart& chart, const std::vector<int>& boundary, const std::vector<std::vector<int>>& inner = {}) {
  chart.distortion = measure_distortion(chart.mesh, chart.uv, false);
  chart.injectivity = measured_injectivity(chart, boundary);
  if (inner.empty() || !chart.injectivity.injective()) return;
  bool simple = true;
  for (const std::vector<int>& loop : inner) simple = simple && check_injective(Triangles(0, 3), chart.uv, loop).boundary_simple;
  UVs corner(3 * chart.mesh.num_faces(), 2);
  std::vector<int> all(chart.mesh.num_faces());
  for (int f = 0; f < chart.mesh.num_faces(); ++f) {
    all[f] = f;
    for (int k = 0; k < 3; ++k) corner.row(3 * f + k) = chart.uv.row(chart.mesh.triangles(f, k));
  }
  if (!simple || atlas_overlaps(corner, {all})) chart.injectivity.boundary_simple = false;
}

// A disk chart mapped no further than its coarse chart (its uv has no rows yet), and what
// finishing it takes.
struct DeferredChart {
  DeferredDisk disk;
  Topology topology;
  std::vector<int> loop;
  int center = -1;     // map_disk's, should the chart be mapped again
  bool trial = false;  // likewise
};

// Finishes a deferred chart: refined from its coarse chart, or mapped again without waiting
// if that is refused; then measured. Nothing to do for a chart that is not deferred.
void finish(Chart& chart, std::optional<DeferredChart>& deferred, const ChartOptions& options) {
  if (!deferred) return;
  DeferredChart d = std::move(*deferred);
  deferred.reset();
  std::optional<UVs> uv = d.disk.refine(chart, d.topology);
  chart.uv = uv ? std::move(*uv) : map_disk(chart, d.topology, d.loop, options.disk, options, d.center, d.trial);
  measure(chart, d.loop);
}

// Maps a disk chart, deferred (as far as its coarse chart) if `may_wait` and the chart is large
// enough to go through one and is then measured clearly above ChartOptions::slit_above there:
// its slits will replace it. Otherwise finished and measured.
std::optional<DeferredChart> map_disk_or_defer(Chart& chart, Topology t, const std::vector<int>& loop,
                                               const ChartOptions& options, int center, bool trial, bool may_wait) {
  std::optional<DeferredDisk> disk;
  chart.uv = map_disk(chart, t, loop, options.disk, options, center, trial, may_wait ? &disk : nullptr);
  std::optional<DeferredChart> deferred;
  if (disk) deferred = DeferredChart{std::move(*disk), std::move(t), loop, center, trial};
  // Measured on a coarse chart relaxed loosely and not clearly above there: measured again
  // relaxed to the end (which refining it would do first anyway).
  if (deferred && deferred->disk.judge_at_coarse_size &&
      !clearly_above_loosely(deferred->disk.l2_normalized, options.slit_above)) {
    const auto judge = std::exchange(deferred->disk.judge_at_coarse_size, nullptr);
    judge(deferred->disk);
  }
  if (!deferred) measure(chart, loop);
  else if (!clearly_above(deferred->disk.l2_normalized, options.slit_above)) finish(chart, deferred, options);  // measures it
  return deferred;
}

// Slits a disk chart made of `faces` (cut open along `edges`) from first_target (if >= 0),
// then from its most stretched vertices, at most max_slits times, while it is above
// ChartOptions::slit_above. A slit is kept only if the chart stays injective and it takes at
// least 5% off the stretch above isometry; the chart's notes say what each slit did. The chart
// may come deferred, and the charts of the slits are: their stretch on their coarse charts
// decides, and only the chart kept is refined (measured again at full size, it may still be
// above the threshold, and the slits go on from there). The chart's notes from map_notes on are
// what its map said: in the slit chart they read "before this slit: ...".
void slit_open(const Segmentation& seg, const Topology& topology, const std::vector<int>& faces,
               std::unordered_set<long long> edges, int first_target, int max_slits, const ChartOptions& options,
               Chart& chart, std::optional<DeferredChart> deferred, size_t map_notes);

}  // namespace

const char* to_string(DiskDomain domain) { return domain == DiskDomain::Circle ? "circle" : "square"; }

const char* to_string(ChartLayout layout) {
  switch (layout) {
    case ChartLayout::Primitives: return "primitives";
    case ChartLayout::Components: return "components";
    case ChartLayout::Auto: return "auto";
  }
  return "unknown";
}

const char* to_string(CylinderDomain domain) {
  switch (domain) {
    case CylinderDomain::Square: return "square";
    case CylinderDomain::Rectangle: return "rectangle";
    case CylinderDomain::Annulus: return "annulus";
  }
  return "unknown";
}

Chart parameterize_primitive(const Segmentation& seg, const Topology& topology, int prim,
                             const ChartOptions& options) {
  return parameterize_cut_primitive(seg, topology, prim, options, {});
}

namespace {

Chart parameterize_cut_primitive(const Segmentation& seg, const Topology& topology, int prim,
                                 const ChartOptions& options, const std::vector<std::vector<int>>& exact_cuts) {
  if (prim < 0 || prim >= static_cast<int>(seg.primitives.size()))
    throw InvalidInputError("parameterize_primitive: no primitive " + std::to_string(prim));
  Chart chart;
  chart.primitive = prim;
  chart.type = seg.primitives[prim].type;
  chart.component = seg.primitives[prim].component;
  Topology t = extract_faces(seg, topology, seg.primitives[prim].faces, {}, chart);
  std::vector<std::vector<int>> loops = loops_by_length(chart.mesh, t);
  int k = static_cast<int>(loops.size());
  int genus = genus_of(t, k);
  // Cut open along handle cycles, a chart is neither the paper's cone nor its cylinder: it goes
  // the body's way (cut to a disk between its loops).
  bool handles_cut = false;
  if (genus > 0 && exact_cuts.empty()) {
    handles_cut = true;
    // segment_mesh only leaves a handle in a primitive when every attempt to split it failed
    // (check_segmentation reports it): the chart cuts it open instead.
    std::unordered_set<long long> handle_edges;
    cut_handles(seg, topology, seg.primitives[prim].faces, handle_edges, chart, "primitive");
    chart.cut_copies = copies_of(chart);
    t = build_topology(chart.mesh);
    loops = loops_by_length(chart.mesh, t);
    k = static_cast<int>(loops.size());
    genus = genus_of(t, k);
  }
  if (k == 0 || genus != 0) {
    std::ostringstream msg;
    msg << "primitive " << prim << " is not a disk with holes (genus " << genus << ", " << k
        << " boundary loops): it cannot be parameterized";
    throw TopologyError(msg.str());
  }
  const double circumference = k == 2 ? 0.5 * (loop_length(chart.mesh, loops[0]) + loop_length(chart.mesh, loops[1])) : 0.0;
  if (!exact_cuts.empty()) {
    // Cut open along the inserted cuts (exact mode): every cut vertex falls apart into one
    // chart vertex per side, the first taken as the original, the others as its copies.
    chart.vertex_source.clear();
    extract_faces(seg, topology, seg.primitives[prim].faces, path_edges(exact_cuts), chart);
    std::unordered_map<int, std::vector<int>> copies;
    for (const auto& path : exact_cuts)
      for (int v : path) copies.emplace(v, std::vector<int>{});
    for (int v = 0; v < chart.mesh.num_vertices(); ++v) {
      auto it = copies.find(chart.vertex_source[v]);
      if (it != copies.end()) it->second.push_back(v);
    }
    for (const auto& path : exact_cuts)
      for (int v : path) {
        std::vector<int>& mine = copies.at(v);
        for (size_t i = 1; i < mine.size(); ++i) chart.cut_copies.emplace_back(mine[0], mine[i]);
        mine.resize(std::min<size_t>(mine.size(), 1));  // a vertex on two cuts pairs once
      }
    chart.cuts = exact_cuts;
    chart.notes.push_back(std::to_string(exact_cuts.size()) + " cut(s) inserted into the mesh (exact mode)");
    t = build_topology(chart.mesh);
  }
  // Slits: a cone's from its tip, then its most stretched vertices; a body's (already cut to a
  // disk along chart.cuts) from its most stretched vertices. Their disk map may wait for them.
  const bool cone = k == 1 && !handles_cut, body = k >= 3 || handles_cut;
  const bool slits = (cone || body) && options.slit_above > 0;
  std::optional<DeferredChart> deferred;
  size_t map_notes = 0;  // where the disk map's notes begin
  std::vector<int> boundary;
  if (k == 1 && !handles_cut) {
    boundary = loops[0];
    chart.domain = to_string(options.disk);
    int center = -1;
    if (options.center_critical_point) {
      // The extremum of f inside the cone (its tip) goes to the centre.
      const int tip = cone_tip(seg, seg.primitives[prim]);
      for (int v = 0; v < chart.mesh.num_vertices() && center < 0; ++v)
        if (chart.vertex_source[v] == tip) center = v;
    }
    map_notes = chart.notes.size();
    deferred = map_disk_or_defer(chart, std::move(t), boundary, options, center, false, slits);
  } else if (k == 2 && options.cylinder == CylinderDomain::Annulus && !handles_cut) {
    chart.domain = "annulus";
    boundary = loops[0];
    chart.uv = map_annulus(chart, t, loops, options);
    if (options.relax) chart.notes.push_back("not relaxed: the annulus is the paper's fixed domain, kept for comparison");
    measure(chart, boundary, {loops.begin() + 1, loops.end()});
  } else if (k == 2 && !handles_cut) {
    t = cut_to_disk(chart, std::move(t), options);
    boundary = mesh_boundary_loops(t).front();
    const std::vector<int>& cut = chart.cuts.front();
    const int p_src = cut.front(), q_src = cut.back();
    double cut_length = 0;
    for (size_t i = 1; i < cut.size(); ++i)
      cut_length += (point(seg.mesh, cut[i]) - point(seg.mesh, cut[i - 1])).norm();
    std::vector<size_t> corners;
    for (size_t i = 0; i < boundary.size(); ++i) {
      const int src = chart.vertex_source[boundary[i]];
      if (src == p_src || src == q_src) corners.push_back(i);
    }
    if (corners.size() != 4) throw TopologyError("cylinder cut: expected 4 corners, found " + std::to_string(corners.size()));
    // Start at the copy of p whose next corner is the other copy of p: that side is beta_1.
    size_t first = 0;
    for (size_t i = 0; i < 4; ++i) {
      const int a = chart.vertex_source[boundary[corners[i]]], b = chart.vertex_source[boundary[corners[(i + 1) % 4]]];
      if (a == p_src && b == p_src) first = i;
    }
    std::vector<size_t> corner_at;
    for (size_t i = 0; i < 4; ++i) corner_at.push_back(corners[(first + i) % 4]);
    // Relaxed, a cylinder starts from the rectangle whatever the domain: its free boundary ends
    // where it will, and a long tube squeezed into the square starts far from it (a subdivided
    // fertility, 576k faces: cylinders left at L2 1.26 to 1.58 after 300 steps, split six times).
    const bool rectangle = options.cylinder == CylinderDomain::Rectangle || options.relax;
    const double width = rectangle && cut_length > 0 ? circumference / cut_length : 1.0;
    chart.domain = to_string(rectangle ? CylinderDomain::Rectangle : options.cylinder);
    const size_t notes_before_map = chart.notes.size();
    chart.uv = map_cylinder(chart, t, boundary, corner_at, width, options);
    measure(chart, boundary);
    // A cylinder with protrusions (CGAL's cactus under height along z: its arms) crowds the
    // rectangle's barycentric map beyond what relaxation undoes (L2 39,102). Cut open it is a
    // disk: mapped as a body is (conformal start, slits), it can relax.
    constexpr double kFarAbove = 2;  // times the threshold
    if (options.relax && options.slit_above > 0 && !(chart.distortion.l2_normalized <= kFarAbove * options.slit_above)) {
      Chart disk = chart;
      disk.notes.resize(notes_before_map);
      disk.domain = to_string(options.disk);
      std::ostringstream note;
      note << "mapped as a body: the rectangle's map stayed at normalized L2 stretch " << chart.distortion.l2_normalized;
      if (chart.notes.size() > notes_before_map) note << " (" << chart.notes.back() << ")";
      disk.notes.push_back(note.str());
      const size_t disk_notes = disk.notes.size();
      std::optional<DeferredChart> disk_deferred = map_disk_or_defer(disk, t, boundary, options, -1, false, true);
      const Primitive& p = seg.primitives[prim];
      slit_open(seg, topology, p.faces, path_edges(disk.cuts), -1, 4, options, disk, std::move(disk_deferred),
                disk_notes);
      if (disk.injectivity.injective() && disk.distortion.l2_normalized < chart.distortion.l2_normalized)
        chart = std::move(disk);
    }
  } else {
    t = cut_to_disk(chart, std::move(t), options);
    boundary = mesh_boundary_loops(t).front();
    chart.domain = to_string(options.disk);
    map_notes = chart.notes.size();
    deferred = map_disk_or_defer(chart, std::move(t), boundary, options, -1, false, slits);
  }
  if (slits && (deferred || chart.distortion.l2_normalized > options.slit_above)) {
    const Primitive& p = seg.primitives[prim];
    // A cone holds the protrusions f has no extremum on (a cow's legs and head under height
    // along its length: pymeshlab's sample cow, 5,804 faces), each needing a slit of its own:
    // with four slits in all (its tip's and three) it stayed at 1.110 and was grown into 141
    // disks; a fifth took it to 1.030. A body's slits stop at four: on CGAL's cheese eight gave
    // 1,012 charts instead of 867, its bodies slit further and still grown into disks.
    constexpr int kConeSlits = 8, kBodySlits = 4;
    if (cone)
      slit_open(seg, topology, p.faces, {}, cone_tip(seg, p), kConeSlits, options, chart, std::move(deferred), map_notes);
    else
      slit_open(seg, topology, p.faces, path_edges(chart.cuts), -1, kBodySlits, options, chart, std::move(deferred),
                map_notes);
  }
  return chart;
}

void slit_open(const Segmentation& seg, const Topology& topology, const std::vector<int>& faces,
               std::unordered_set<long long> edges, int first_target, int max_slits, const ChartOptions& options,
               Chart& chart, std::optional<DeferredChart> deferred, size_t map_notes) {
  const std::vector<std::vector<int>> earlier_cuts = chart.cuts;
  std::vector<std::vector<int>> paths;
  std::unordered_set<int> tried;
  auto l2_of_chart = [&]() { return deferred ? deferred->disk.l2_normalized : chart.distortion.l2_normalized; };
  auto shown = [](double l2, bool coarse) {
    std::ostringstream out;
    out << l2 << (coarse ? " (on its coarse chart)" : "");
    return out.str();
  };
  // A deferred chart is clearly above the threshold (map_disk_or_defer finishes the others).
  for (int slit = 0; slit < max_slits && (deferred || chart.distortion.l2_normalized > options.slit_above); ++slit) {
    const bool from_tip = slit == 0 && first_target >= 0;
    int target = first_target;
    if (!from_tip && deferred) {
      target = deferred->disk.most_stretched;
    } else if (!from_tip) {
      target = most_stretched_inner(
          chart, chart.uv, on_loops(chart.mesh.num_vertices(), mesh_boundary_loops(build_topology(chart.mesh))));
    }
    if (!tried.insert(target).second) break;  // a target that did not help once will not now
    std::unordered_set<long long> trial_edges = edges;
    const std::vector<int> path = slit_cut(seg, topology, faces, target, trial_edges);
    if (path.size() < 2) continue;  // nothing to cut from there; the next target may do
    Chart cut;
    cut.primitive = chart.primitive;
    cut.type = chart.type;
    cut.component = chart.component;
    Topology t = extract_faces(seg, topology, faces, trial_edges, cut);
    const std::vector<std::vector<int>> loops = mesh_boundary_loops(t);
    if (loops.size() != 1) break;
    cut.domain = to_string(options.disk);
    std::optional<DeferredChart> cut_deferred = map_disk_or_defer(cut, std::move(t), loops.front(), options, -1, true, true);
    const double before = l2_of_chart(), after = cut_deferred ? cut_deferred->disk.l2_normalized : cut.distortion.l2_normalized;
    // A coarse chart's map is injective; the chart's is checked when finished (or mapped again).
    const bool injective = cut_deferred || cut.injectivity.injective();
    std::ostringstream note;
    const char* from = from_tip ? "its tip" : "its most stretched vertex";
    // A seam has a cost too: a slit must take at least 5% off the stretch above isometry.
    if (!injective || !(after - 1 < 0.95 * (before - 1))) {
      note << "a cut from " << from << " would not lower its normalized L2 stretch " << shown(before, deferred.has_value())
           << " enough (it gives " << shown(after, cut_deferred.has_value()) << (injective ? "" : ", not injective") << ")";
      chart.notes.insert(chart.notes.begin() + static_cast<std::ptrdiff_t>(map_notes++), note.str());
      continue;
    }
    note << "cut from " << from << " to its boundary (" << path.size() - 1 << " edges): normalized L2 stretch "
         << shown(before, deferred.has_value()) << " -> " << shown(after, cut_deferred.has_value());
    edges = std::move(trial_edges);
    paths.push_back(path);
    // The chart's history, what its map said (its coarse chart, if it was not finished), the
    // slit, then what mapping the slit's chart said (a deferred one says it when finished).
    if (deferred) chart.notes.insert(chart.notes.end(), deferred->disk.notes.begin(), deferred->disk.notes.end());
    std::vector<std::string> own_notes = std::move(cut.notes);
    cut.notes.assign(chart.notes.begin(), chart.notes.begin() + static_cast<std::ptrdiff_t>(map_notes));
    for (size_t i = map_notes; i < chart.notes.size(); ++i) cut.notes.push_back("before this slit: " + chart.notes[i]);
    cut.notes.push_back(note.str());
    map_notes = cut.notes.size();
    cut.notes.insert(cut.notes.end(), own_notes.begin(), own_notes.end());
    cut.cuts = earlier_cuts;
    cut.cuts.insert(cut.cuts.end(), paths.begin(), paths.end());
    cut.cut_copies = copies_of(cut);
    chart = std::move(cut);
    deferred = std::move(cut_deferred);
  }
  finish(chart, deferred, options);
}

}  // namespace

const char* chart_kind(const Chart& chart) { return chart.primitive < 0 ? "component" : to_string(chart.type); }

Chart parameterize_component(const Segmentation& seg, const Topology& topology, int component,
                             const ChartOptions& options) {
  int components = 0;
  for (const Primitive& p : seg.primitives) components = std::max(components, p.component + 1);
  return chart_of_component(seg, topology, component, component_parts(seg, components), options, nullptr);
}

namespace {

ComponentParts component_parts(const Segmentation& seg, int components) {
  ComponentParts parts;
  parts.faces.resize(components);
  parts.prims.resize(components);
  parts.loops.resize(components);
  for (int f = 0; f < seg.mesh.num_faces(); ++f) parts.faces[seg.primitives[seg.primitive_of_face[f]].component].push_back(f);
  for (const Primitive& p : seg.primitives) parts.prims[p.component].push_back(p.id);
  for (const BoundaryLoop& loop : seg.loops) parts.loops[seg.primitives[loop.primitive_a].component].push_back(&loop);
  return parts;
}

Chart chart_of_component(const Segmentation& seg, const Topology& topology, int component, const ComponentParts& parts,
                         const ChartOptions& options, bool* estimated) {
  Chart chart;
  chart.component = component;
  chart.type = PrimitiveType::Body;
  if (component < 0 || component >= static_cast<int>(parts.faces.size()) || parts.faces[component].empty())
    throw InvalidInputError("parameterize_component: no component " + std::to_string(component));
  const std::vector<int>& faces = parts.faces[component];
  // A spanning tree of the component's shape graph keeps primitives glued; every shared loop
  // off the tree closes a cycle of the graph, a handle, and is cut open.
  UnionFind joined(static_cast<int>(seg.primitives.size()));  // primitives glued so far
  std::vector<const BoundaryLoop*> cut_loops, tree_loops;
  int mesh_loops = 0;
  for (const BoundaryLoop* loop_of : parts.loops[component]) {
    const BoundaryLoop& loop = *loop_of;
    if (loop.primitive_b < 0) {
      ++mesh_loops;
      continue;
    }
    if (joined.unite(loop.primitive_a, loop.primitive_b)) tree_loops.push_back(&loop);
    else cut_loops.push_back(&loop);
  }
  std::unordered_set<long long> cut_edges;
  for (const BoundaryLoop* loop : cut_loops) {
    const auto& v = loop->vertices;
    for (size_t i = 0; i < v.size(); ++i) cut_edges.insert(edge_key(v[i], v[(i + 1) % v.size()]));
  }
  const int tip_cuts = add_tip_cuts(seg, topology, faces, parts.prims[component], cut_edges);
  // A closed genus-0 component without tips to join needs a boundary: a slit along half of
  // its longest contour (a whole contour would cut it in two; a short one would map the sphere
  // through a pinhole).
  const bool slit = cut_loops.empty() && mesh_loops == 0 && tip_cuts == 0 && !tree_loops.empty();
  if (slit) {
    const auto longest = std::max_element(tree_loops.begin(), tree_loops.end(), [](const auto* a, const auto* b) {
      return a->vertices.size() < b->vertices.size();
    });
    const auto& v = (*longest)->vertices;
    for (size_t i = 0; i < std::max<size_t>(2, v.size() / 2) && i + 1 < v.size(); ++i)
      cut_edges.insert(edge_key(v[i], v[i + 1]));
  }
  Topology t = extract_faces(seg, topology, faces, cut_edges, chart);
  int k = static_cast<int>(mesh_boundary_loops(t).size());
  int genus = genus_of(t, k);
  if (genus > 0) {
    // A handle the contours did not cut (one left inside a primitive, or a Reeb cycle whose
    // contours the spanning tree kept): cut open along a cycle, as for a primitive.
    cut_handles(seg, topology, faces, cut_edges, chart, "component");
    t = build_topology(chart.mesh);
    k = static_cast<int>(mesh_boundary_loops(t).size());
    genus = genus_of(t, k);
  }
  if (k == 0 || genus != 0) {
    std::ostringstream msg;
    msg << "component " << component << " does not open into a disk with holes (genus " << genus << ", " << k
        << " loops after cutting " << cut_loops.size() << " contours)";
    throw TopologyError(msg.str());
  }
  if (k > 1) {
    // A component's loops (beyond the paper: its own cuts are for primitives) are joined by one
    // tree of shortest paths: lower stretch than one map per loop on every shared mesh
    // (fertility as one chart 1.061 -> 1.034, the eight 1.037 -> 1.019; with two loops, bob
    // 1.036 -> 1.028, the kitten 1.047 -> 1.043), and on a subdivided fertility (576k faces)
    // one map per loop cost 7 coarsenings of the whole.
    t = cut_to_disk(chart, std::move(t), options, true);
  }
  const std::vector<int> boundary = mesh_boundary_loops(t).front();
  chart.domain = to_string(options.disk);
  std::ostringstream note;
  note << "one chart for component " << component << ": cut " << cut_loops.size() << " contour(s), "
       << tip_cuts << " path(s) to cone tips" << (slit ? ", a slit along half a contour" : "") << " and "
       << chart.cuts.size() << " path(s) between loops";
  chart.notes.push_back(note.str());
  const size_t map_notes = chart.notes.size();
  std::optional<DeferredChart> deferred =
      map_disk_or_defer(chart, std::move(t), boundary, options, -1, false, options.slit_above > 0);
  // A slit maps the whole component again: two at most. Beyond kManySlitFaces, where the
  // per-primitive charts Auto falls back to cost less than two more maps, only a stretch far
  // above the threshold is worth it: crowding at a protrusion, which a slit undoes (the horse
  // subdivided three times, 307k faces, went from 173,788 to 1.05 with one slit: one chart in
  // 7 s instead of 11 charts in 15 s). A moderate excess spread over the chart is not (the
  // cow subdivided three times, 375k faces at 1.22, was still above 1.1 after two slits, and
  // they cost 6 s before the fallback).
  constexpr int kManySlitFaces = 100000;
  constexpr double kFarAbove = 2;  // times the threshold
  const double l2 = deferred ? deferred->disk.l2_normalized : chart.distortion.l2_normalized;
  if (options.slit_above > 0 && l2 > options.slit_above &&
      (static_cast<int>(faces.size()) <= kManySlitFaces || l2 > kFarAbove * options.slit_above)) {
    std::unordered_set<long long> edges = cut_edges;
    for (long long key : path_edges(chart.cuts)) edges.insert(key);
    slit_open(seg, topology, faces, std::move(edges), -1, 2, options, chart, std::move(deferred), map_notes);
  } else if (deferred && estimated) {
    chart.distortion.l2_normalized = l2;
    *estimated = true;
  } else {
    finish(chart, deferred, options);
  }
  return chart;
}

// count charts made by make(i), computed on both cores. A chart that fails throws, naming what
// failed, unless `errors` is given: it then gets the message (and the chart stays empty).
template <typename Make>
std::vector<Chart> chart_all(size_t count, Make make, std::vector<std::string>* errors = nullptr) {
  std::vector<Chart> charts(count);
  std::vector<std::string> failed(count);
  std::atomic<size_t> next{0};
  auto work = [&]() {
    for (size_t i; (i = next++) < count;) {
      try {
        charts[i] = make(i);
      } catch (const std::exception& e) {
        failed[i] = e.what();
      }
    }
  };
  std::thread helper(work);
  work();
  helper.join();
  if (errors) {
    *errors = std::move(failed);
  } else {
    for (size_t i = 0; i < count; ++i)
      if (!failed[i].empty()) throw TopologyError(failed[i]);
  }
  return charts;
}

// Charts of prims. In exact mode the cuts of cylinders and bodies are first inserted into
// seg.mesh, one primitive after the other (each insertion changes the mesh), and the charts are
// then made in parallel on the refined mesh.
std::vector<Chart> chart_primitives(Segmentation& seg, const std::vector<int>& prims, const ChartOptions& options,
                                    std::vector<std::string>& notes) {
  if (prims.empty()) return {};
  std::unordered_map<int, std::vector<std::vector<int>>> exact;
  if (seg.boundary == BoundaryMode::Exact)
    for (int prim : prims) {
      const Primitive& p = seg.primitives[prim];
      const bool cut = p.type == PrimitiveType::Body ||
                       (p.type == PrimitiveType::Cylinder && options.cylinder != CylinderDomain::Annulus);
      if (!cut || p.genus != 0) continue;
      try {
        exact[prim] = insert_exact_cuts(seg, prim, options, notes);
      } catch (const std::exception& e) {
        notes.push_back("exact cut of primitive " + std::to_string(prim) + " failed (" + e.what() +
                        "); cut along edges instead");
      }
    }
  const Topology& topology = seg.topology;
  const std::vector<std::vector<int>> none;
  return chart_all(prims.size(), [&](size_t i) {
    try {
      auto it = exact.find(prims[i]);
      return parameterize_cut_primitive(seg, topology, prims[i], options, it == exact.end() ? none : it->second);
    } catch (const std::exception& e) {
      throw TopologyError("chart of primitive " + std::to_string(prims[i]) + ": " + e.what());
    }
  });
}

// Where to split a chart along f, best first: the area-weighted mean of f over its triangles
// above the threshold (or over all, if none is; paper, Section 3.3), then the area-weighted quantiles of f at 1/2,
// 1/3, 2/3, 1/4 and 3/4, for when a contour there does not split the primitive cleanly.
std::vector<double> split_values(const Segmentation& seg, const Chart& chart, double threshold) {
  const double norm = chart.distortion.area_3d > 0 ? std::sqrt(chart.distortion.area_uv / chart.distortion.area_3d) : 1.0;
  double sum = 0, weight = 0, all_sum = 0, all_weight = 0;
  std::vector<std::pair<double, double>> value_area;  // (f at the triangle, its area)
  for (int f = 0; f < chart.mesh.num_faces(); ++f) {
    const int a = chart.mesh.triangles(f, 0), b = chart.mesh.triangles(f, 1), c = chart.mesh.triangles(f, 2);
    const TriangleStretch st = triangle_stretch(point(chart.mesh, a), point(chart.mesh, b), point(chart.mesh, c),
                                                chart.uv.row(a).transpose(), chart.uv.row(b).transpose(),
                                                chart.uv.row(c).transpose());
    const double area = triangle_area(chart.mesh, f);
    const double fv = (seg.field[chart.vertex_source[a]] + seg.field[chart.vertex_source[b]] + seg.field[chart.vertex_source[c]]) / 3;
    all_sum += area * fv;
    all_weight += area;
    value_area.emplace_back(fv, area);
    if (st.l2 * norm > threshold) {
      sum += area * fv;
      weight += area;
    }
  }
  std::vector<double> values{weight > 0 ? sum / weight : all_sum / std::max(all_weight, 1e-300)};
  std::sort(value_area.begin(), value_area.end());
  for (double q : {0.5, 1.0 / 3, 2.0 / 3, 0.25, 0.75}) {
    double below = 0;
    for (const auto& [fv, area] : value_area) {
      below += area;
      if (below >= q * all_weight) {
        if (std::find(values.begin(), values.end(), fv) == values.end()) values.push_back(fv);
        break;
      }
    }
  }
  return values;
}

// The distortion of the atlas's corner uv. A whole mesh in one chart is that chart under one
// similarity, which leaves every normalized measure, the 3D area and the angles as they were
// and divides the raw stretch by the scale: only the orientations need testing again, since
// rounding may collapse a triangle once placed. Anything else is measured anew.
DistortionReport atlas_distortion(const TriMesh& mesh, const Atlas& atlas) {
  if (atlas.charts.size() != 1 || atlas.charts[0].mesh.num_faces() != mesh.num_faces())
    return measure_distortion(mesh, atlas.corner_uv, true);
  const Chart& chart = atlas.charts[0];
  int collapsed[2] = {0, 0};
  for_each_in_halves(0, mesh.num_faces(), [&](int f, int half) {
    const Eigen::Vector2d a = atlas.corner_uv.row(3 * f).transpose(), b = atlas.corner_uv.row(3 * f + 1).transpose(),
                          c = atlas.corner_uv.row(3 * f + 2).transpose();
    collapsed[half] += orient2d(a, b, c) <= 0;
  });
  if (collapsed[0] + collapsed[1] > 0 || chart.distortion.flipped + chart.distortion.degenerate > 0)
    return measure_distortion(mesh, atlas.corner_uv, true);
  const double scale = atlas.placements[0].scale;
  DistortionReport total = chart.distortion;
  total.l2 /= scale;
  total.linf /= scale;
  total.area_uv *= scale * scale;
  return total;
}

// What a chart is, for notes: its primitive, or its component.
std::string chart_name(const Chart& c) {
  return c.primitive >= 0 ? "primitive " + std::to_string(c.primitive) : "component " + std::to_string(c.component);
}

// One piece of grow_disks as a chart of the primitive (or component) `of` came from, mapped as a disk.
Chart disk_chart(const Segmentation& seg, const Topology& topology, const Chart& of, const std::vector<int>& faces,
                 const ChartOptions& options) {
  Chart chart;
  chart.primitive = of.primitive;
  chart.component = of.component;
  chart.type = of.type;
  chart.domain = to_string(options.disk);
  Topology t = extract_faces(seg, topology, faces, {}, chart);
  const std::vector<std::vector<int>> loops = mesh_boundary_loops(t);
  if (loops.size() != 1 || genus_of(t, 1) != 0)
    throw TopologyError("a grown piece of " + std::to_string(faces.size()) + " faces is not a disk");
  chart.notes.push_back("a disk grown from " + chart_name(of) + " (" +
                        std::to_string(faces.size()) + " faces)");
  map_disk_or_defer(chart, std::move(t), loops.front(), options, -1, false, false);
  return chart;
}

// The area-weighted root mean square of the charts' normalized L2 stretch, as the atlas
// measures it over their union.
double combined_l2(const std::vector<Chart>& charts) {
  double area = 0, weighted = 0;
  for (const Chart& c : charts) {
    area += c.distortion.area_3d;
    weighted += c.distortion.area_3d * c.distortion.l2_normalized * c.distortion.l2_normalized;
  }
  return area > 0 ? std::sqrt(weighted / area) : std::numeric_limits<double>::infinity();
}

// Whether charts (a split's pieces, or grown disks) at combined stretch l2 replace `chart`:
// all injective, and below its stretch, or whatever their stretch if it is not injective.
bool replaces(const std::vector<Chart>& charts, double l2, const Chart& chart) {
  return !charts.empty() &&
         std::all_of(charts.begin(), charts.end(), [](const Chart& c) { return c.injectivity.injective(); }) &&
         (l2 < chart.distortion.l2_normalized || !chart.injectivity.injective());
}

// The disks grow_disks makes of `faces`, a grown disk's, with `growth`: grown on a mesh of
// those faces alone, so that grow_disks's per-vertex and per-face arrays are the disk's size,
// not the whole mesh's, however many disks are grown again. In the order of their ids, and
// without a vertex where the faces pinch (they are a disk), they grow into the same pieces as
// in the whole mesh.
std::vector<std::vector<int>> disks_of_disk(const Segmentation& seg, const Topology& topology,
                                            const std::vector<int>& faces, const DiskGrowthOptions& growth) {
  std::vector<int> sorted = faces;
  std::sort(sorted.begin(), sorted.end());
  Chart part;
  const Topology part_topology = extract_faces(seg, topology, sorted, {}, part);
  std::vector<int> local(sorted.size());
  std::iota(local.begin(), local.end(), 0);
  std::vector<std::vector<int>> disks = grow_disks(part.mesh, part_topology, local, growth);
  for (auto& disk : disks)
    for (int& f : disk) f = sorted[f];
  return disks;
}

// `disks` as charts of the primitive (or component) `of` names, mapped on both cores; empty
// unless there are two or more and every one could be charted.
std::vector<Chart> charted_disks(const Segmentation& seg, const Topology& topology, const Chart& of,
                                 const std::vector<std::vector<int>>& disks, const ChartOptions& options) {
  if (disks.size() < 2) return {};
  std::vector<std::string> errors;
  std::vector<Chart> grown =
      chart_all(disks.size(), [&](size_t i) { return disk_chart(seg, topology, of, disks[i], options); }, &errors);
  if (!std::all_of(errors.begin(), errors.end(), [](const std::string& e) { return e.empty(); })) return {};
  return grown;
}

// `disks` (grown with the budget max_curvature) as charts of the primitive `of` names, on both
// cores; empty unless there are two or more and every one maps injectively. A disk that still
// stretches above ChartOptions::slit_above is grown again with half the budget, or failing
// that (relaxed charts) into pieces of at most half its area (regrowths more times at most),
// and replaced by the first whose pieces stretch less. Halving the budget cannot split a
// developable strip that winds round a strut and overlaps itself flat: it has no curvature
// inside to count (a capped cylinder's wireframe, triangulated: three such disks at 1.27-1.37
// kept the atlas at 1.13). On the fixed circle every smaller disk stretches less, so the
// pieces would only multiply (the cheese's charts 1,863 -> 6,236 with --fixed-boundary).
std::vector<Chart> disk_charts(const Segmentation& seg, const Topology& topology, const Chart& of,
                               const std::vector<std::vector<int>>& disks, const ChartOptions& options,
                               double max_curvature, int regrowths) {
  std::vector<Chart> grown = charted_disks(seg, topology, of, disks, options);
  if (!std::all_of(grown.begin(), grown.end(), [](const Chart& g) { return g.injectivity.injective(); })) return {};
  if (options.slit_above <= 0 || regrowths == 0) return grown;
  std::vector<Chart> out;
  for (Chart& c : grown) {
    if (c.distortion.l2_normalized > options.slit_above) {
      auto regrown = [&](const DiskGrowthOptions& growth) {
        std::vector<Chart> finer = disk_charts(seg, topology, of, disks_of_disk(seg, topology, c.face_source, growth),
                                               options, growth.max_curvature, regrowths - 1);
        if (!replaces(finer, combined_l2(finer), c)) finer.clear();
        return finer;
      };
      std::vector<Chart> finer = regrown({max_curvature / 2, 0});
      if (finer.empty() && options.relax) finer = regrown({max_curvature, c.distortion.area_3d / 2});
      if (!finer.empty()) {
        for (Chart& f : finer) out.push_back(std::move(f));
        continue;
      }
    }
    out.push_back(std::move(c));
  }
  return out;
}

// The disks grow_disks makes of `faces` (a chart's, or a primitive's) as charts, as disk_charts
// makes them (grown again three times at most).
std::vector<Chart> grown_disk_charts(const Segmentation& seg, const Topology& topology, const Chart& of,
                                     const std::vector<int>& faces, const ChartOptions& options) {
  const double budget = DiskGrowthOptions{}.max_curvature;
  return disk_charts(seg, topology, of, grow_disks(seg.mesh, topology, faces, DiskGrowthOptions{budget}), options,
                     budget, 3);
}

// The charts of last resort for injectivity: the faces of `of`, a chart that is not injective
// (a fixed domain's barycentric map crowded below double precision: a cone whose rim vertices
// each join the same two apexes on its boundary squeezes them together geometrically, 0.27 a
// step under uniform weights), grown into disks of at most half its 3D area, each mapped as
// any disk; a piece still not injective is grown again at half its own area, `depth` times at
// most. Smaller pieces hold shorter chains, so their maps keep their triangles apart. Empty if
// a piece cannot be charted, or stays not injective at the last depth.
std::vector<Chart> injective_disk_charts(const Segmentation& seg, const Topology& topology, const Chart& of,
                                         const std::vector<std::vector<int>>& disks, const ChartOptions& options,
                                         int depth) {
  std::vector<Chart> grown = charted_disks(seg, topology, of, disks, options);
  std::vector<Chart> out;
  for (size_t i = 0; i < grown.size(); ++i) {
    if (grown[i].injectivity.injective()) {
      out.push_back(std::move(grown[i]));
      continue;
    }
    if (depth == 0) return {};
    const DiskGrowthOptions halved{DiskGrowthOptions{}.max_curvature, grown[i].distortion.area_3d / 2};
    std::vector<Chart> finer = injective_disk_charts(
        seg, topology, of, disks_of_disk(seg, topology, grown[i].face_source, halved), options, depth - 1);
    if (finer.empty()) return {};
    for (Chart& f : finer) out.push_back(std::move(f));
  }
  return out;
}

}  // namespace

Atlas build_atlas(Segmentation& seg, const AtlasOptions& options) {
  ChartOptions chart_options = options.chart;
  if (options.stretch_threshold > 0) chart_options.slit_above = options.stretch_threshold;
  Atlas atlas;
  auto t0 = Clock::now();
  // A segmentation made by hand (not by segment_mesh) may come without its topology.
  if (seg.topology.num_faces != seg.mesh.num_faces() || seg.topology.num_vertices != seg.mesh.num_vertices())
    seg.topology = build_topology(seg.mesh);
  const Topology& topology = seg.topology;
  const int components = static_cast<int>(seg.components.size());
  const bool try_whole = options.layout == ChartLayout::Components ||
                         (options.layout == ChartLayout::Auto && options.stretch_threshold > 0);
  std::vector<char> whole(components, 0);  // components mapped as one chart
  // Where the segmentation left many handles in a primitive (a wireframe's struts, a few faces
  // around each), a chart cut open along all of them stretches far above any threshold, and
  // mapping it, and the component's one chart, took nearly all of the unwrap (a 3,840-face
  // wireframe: 25 s, its primitive of genus 241 mapped three times at 33-37): with a stretch
  // threshold, such a primitive goes straight to the charts of last resort, grown disks (below),
  // and its component is not tried as one chart. No mesh of tests/data but the wireframes
  // keeps more than 3 handles in a primitive.
  constexpr int kManyHandles = 16;
  const bool grow_many_handles = options.stretch_threshold > 0 && options.layout != ChartLayout::Components;
  std::vector<int> handles_left(components, 0);
  for (const auto& p : seg.primitives) handles_left[p.component] += std::max(p.genus, 0);
  auto too_many_handles = [&](int handles) { return grow_many_handles && handles > kManyHandles; };
  if (try_whole) {
    std::vector<std::string> errors;
    const bool strict = options.layout == ChartLayout::Components;
    // Auto may stop where a component's coarse chart is already above the threshold.
    const auto estimated = std::make_unique<bool[]>(static_cast<size_t>(components));
    const ComponentParts parts = component_parts(seg, components);
    std::vector<Chart> charts = chart_all(components, [&](size_t c) {
      if (too_many_handles(handles_left[c])) return Chart();
      return chart_of_component(seg, topology, static_cast<int>(c), parts, chart_options,
                                strict ? nullptr : &estimated[c]);
    }, strict ? nullptr : &errors);
    for (int c = 0; c < components; ++c) {
      Chart& chart = charts[c];
      std::ostringstream note;
      if (strict) {
        whole[c] = 1;
      } else if (too_many_handles(handles_left[c])) {
        note << "component " << c << " charted per primitive: its primitives kept " << handles_left[c]
             << " handles, too many for one chart cut open along them (more than " << kManyHandles << ")";
      } else if (!errors[c].empty()) {
        note << "component " << c << " charted per primitive: no single chart (" << errors[c] << ")";
      } else if (!chart.injectivity.injective() || chart.distortion.l2_normalized > options.stretch_threshold) {
        note << "component " << c << " charted per primitive: one chart would have normalized L2 stretch "
             << chart.distortion.l2_normalized << (estimated[c] ? " (on its coarse chart)" : "")
             << (chart.injectivity.injective() ? "" : " and not be injective") << " (threshold "
             << options.stretch_threshold << ")";
      } else {
        whole[c] = 1;
        note << "component " << c << " kept as one chart: normalized L2 stretch " << chart.distortion.l2_normalized
             << " <= " << options.stretch_threshold;
      }
      if (!note.str().empty()) atlas.notes.push_back(note.str());
      if (whole[c]) atlas.charts.push_back(std::move(chart));
    }
  }
  std::vector<int> prims;
  std::unordered_set<int> refused;  // primitives the splits below leave alone
  for (const auto& p : seg.primitives) {
    if (whole[p.component]) continue;
    if (too_many_handles(p.genus)) {
      Chart of;
      of.primitive = p.id;
      of.component = p.component;
      of.type = p.type;
      std::vector<Chart> grown = grown_disk_charts(seg, topology, of, p.faces, chart_options);
      if (!grown.empty()) {
        std::ostringstream note;
        note << "primitive " << p.id << " kept " << p.genus << " handles (more than " << kManyHandles
             << "): grown into " << grown.size() << " disk charts of bounded curvature, normalized L2 stretch "
             << combined_l2(grown);
        atlas.notes.push_back(note.str());
        for (Chart& c : grown) atlas.charts.push_back(std::move(c));
        refused.insert(p.id);
        continue;
      }
    }
    prims.push_back(p.id);
  }
  for (Chart& c : chart_primitives(seg, prims, chart_options, atlas.notes)) atlas.charts.push_back(std::move(c));

  if (options.stretch_threshold > 0 && options.layout != ChartLayout::Components) {
    // The charts of last resort, for a chart that no contour of f splits to less stretch:
    // disks of bounded curvature (grow_disks.h), which replace it if together they stretch
    // less. On a wireframe of 960 faces whose struts left 52 handles in one primitive
    // (tests/data/ico_wireframe.off) that chart went from 2.30 to 69 disks at 1.15 and the
    // atlas from 2.15 to 1.14; CGAL's cheese from 2.11 to 1.06 (173 -> 757 charts). The note
    // says which, and is added to the atlas's.
    auto grow_instead = [&](size_t index, std::ostringstream& note) {
      const Chart& c = atlas.charts[index];
      std::vector<Chart> grown = grown_disk_charts(seg, topology, c, c.face_source, chart_options);
      const double grown_l2 = grown.empty() ? std::numeric_limits<double>::infinity() : combined_l2(grown);
      if (replaces(grown, grown_l2, c)) {
        note << "; grown into " << grown.size() << " disk charts of bounded curvature instead, normalized L2 stretch "
             << grown_l2;
        atlas.charts[index] = std::move(grown[0]);
        for (size_t i = 1; i < grown.size(); ++i) atlas.charts.push_back(std::move(grown[i]));
      } else if (!grown.empty()) {
        note << "; as " << grown.size() << " grown disk charts it would give " << grown_l2;
      }
      atlas.notes.push_back(note.str());
    };
    // Charts (by index) that the pass after the splits grew, or tried to.
    std::unordered_set<int> grown_after;
    // The most stretched chart above the threshold that is still to be split or grown, or -1.
    auto worst_above_threshold = [&]() {
      int worst = -1;
      for (size_t i = 0; i < atlas.charts.size(); ++i) {
        const Chart& c = atlas.charts[i];
        if (c.primitive >= 0 && c.distortion.l2_normalized > options.stretch_threshold && !refused.count(c.primitive) &&
            !grown_after.count(static_cast<int>(i)) &&
            (worst < 0 || c.distortion.l2_normalized > atlas.charts[worst].distortion.l2_normalized))
          worst = static_cast<int>(i);
      }
      return worst;
    };
    for (int splits = 0; splits < options.max_splits;) {
      const int worst = worst_above_threshold();
      if (worst < 0) break;
      const Chart& c = atlas.charts[worst];
      const std::vector<double> values = split_values(seg, c, options.stretch_threshold);
      // Kept to take a split back that does not lower the stretch (CGAL's couplingdown along
      // z: a body at 2.42 split into three, one of them at 7.43).
      Segmentation before = seg;
      std::vector<int> pieces;
      double value = values.front();
      // The first contour that splits the primitive cleanly; but where the primitive kept a
      // handle (its pieces may keep it too), the one whose pieces keep the fewest: on CGAL's
      // cheese along z the first left the handle in a piece of 7,012 faces at L2 1.91, and the
      // atlas at 1.49 instead of 1.08.
      const int handles = seg.primitives[c.primitive].genus;
      int least = std::numeric_limits<int>::max();
      std::optional<Segmentation> best;  // the split that keeps the fewest handles, if it kept one
      for (double candidate : values) {
        try {
          if (handles == 0) {
            pieces = split_primitive(seg, c.primitive, candidate);
            value = candidate;
            break;
          }
          Segmentation trial = before;
          std::vector<int> split = split_primitive(trial, c.primitive, candidate);
          int kept = 0;
          for (int p : split) kept += trial.primitives[p].genus;
          if (kept < least) {
            least = kept;
            pieces = std::move(split);
            value = candidate;
            best = std::move(trial);
          }
          if (least == 0) break;
        } catch (const InvalidInputError&) {
          // That contour does not split the primitive cleanly: the next candidate.
        }
      }
      if (best) seg = std::move(*best);
      if (pieces.empty()) {
        refused.insert(c.primitive);
        std::ostringstream note;
        note << "chart of primitive " << c.primitive << " has normalized L2 stretch "
             << c.distortion.l2_normalized << " but no contour of f splits it cleanly (" << values.size() << " tried)";
        grow_instead(worst, note);
        continue;
      }
      std::vector<std::string> piece_notes;
      std::vector<Chart> fresh;
      try {
        fresh = chart_primitives(seg, pieces, chart_options, piece_notes);
      } catch (const Error& e) {
        // A piece the charts cannot cut open (no cut path between two of its loops, say): the
        // chart it would replace stays. (A piece of CGAL's cheese along z failed the whole
        // unwrap so, until cut_to_disk waited for walled-off loops.)
        std::ostringstream note;
        note << "a split of primitive " << c.primitive << " along f = " << value << " into " << pieces.size()
             << " primitives could not be charted (" << e.what() << "): taken back";
        refused.insert(c.primitive);
        seg = std::move(before);
        grow_instead(worst, note);
        continue;
      }
      const double pieces_l2 = combined_l2(fresh);
      std::ostringstream note;
      const bool lower = replaces(fresh, pieces_l2, c);
      note << (lower ? "split primitive " : "a split of primitive ") << c.primitive << " (" << to_string(c.type)
           << ", normalized L2 stretch " << c.distortion.l2_normalized << " > " << options.stretch_threshold
           << ") along f = " << value << " into " << pieces.size() << " primitives";
      if (!lower) {
        note << " would give " << pieces_l2 << ": taken back";
        refused.insert(c.primitive);
        seg = std::move(before);
        grow_instead(worst, note);
        continue;
      }
      ++splits;
      atlas.notes.push_back(note.str());
      atlas.notes.insert(atlas.notes.end(), piece_notes.begin(), piece_notes.end());
      atlas.charts[worst] = std::move(fresh[0]);
      for (size_t i = 1; i < fresh.size(); ++i) atlas.charts.push_back(std::move(fresh[i]));
      // Ids of other primitives do not move in split_primitive, but their types may change
      // (a neighbour's loops are redrawn): refresh the type of every chart from the segmentation.
      for (auto& chart : atlas.charts)
        if (chart.primitive >= 0) chart.type = seg.primitives[chart.primitive].type;
    }
    // With the splits spent and the atlas still above the threshold, its charts above it get
    // the charts of last resort as well, worst first, until the atlas is within it (a sphere
    // under radial noise of a tenth of its radius, 20,480 faces: its 16 splits left the atlas
    // at 1.135). An atlas within it keeps its few charts above it, and max_splits 0 turns
    // this off with the splits.
    while (options.max_splits > 0 && combined_l2(atlas.charts) > options.stretch_threshold) {
      const int worst = worst_above_threshold();
      if (worst < 0) break;
      std::ostringstream note;
      note << "chart of primitive " << atlas.charts[worst].primitive << " has normalized L2 stretch "
           << atlas.charts[worst].distortion.l2_normalized << " with the " << options.max_splits
           << " splits spent and the atlas above the threshold";
      const size_t before = atlas.charts.size();
      grow_instead(worst, note);
      // Grown or not, the chart at `worst` and the pieces appended after it were grown with the
      // same budget: growing them again would give back one piece each.
      grown_after.insert(worst);
      for (size_t i = before; i < atlas.charts.size(); ++i) grown_after.insert(static_cast<int>(i));
    }
  }
  // Injectivity over any layout or threshold (their passes above replace charts by injective
  // ones only): a chart that is not injective in its own domain is replaced by disks grown on
  // it that are. The fixed domains come out so (a relaxed map
  // that would not be injective falls back to one that is): on a double cone of 500 triangles
  // with --fixed-boundary its two cones had 30 and 36 flipped triangles, the paper's annulus
  // on thin tubes 41-49.
  // Replaces chart i by disks grown on it that map injectively, with a note of why (`what`)
  // and with what; false, leaving the chart as it is, where there are none.
  auto grow_injective = [&](size_t i, const std::string& what) {
    const Chart& c = atlas.charts[i];
    constexpr int kInjectiveDepth = 6;  // pieces down to 1/128 of the chart's area
    const DiskGrowthOptions halved{DiskGrowthOptions{}.max_curvature, c.distortion.area_3d / 2};
    std::vector<Chart> pieces = injective_disk_charts(
        seg, topology, c, grow_disks(seg.mesh, topology, c.face_source, halved), chart_options, kInjectiveDepth);
    if (pieces.empty()) return false;
    std::ostringstream note;
    note << "chart of " << chart_name(c) << " (" << c.domain << ") " << what << ": grown into " << pieces.size()
         << " disk charts that map injectively, normalized L2 stretch " << combined_l2(pieces);
    atlas.notes.push_back(note.str());
    atlas.charts[i] = std::move(pieces[0]);
    for (size_t k = 1; k < pieces.size(); ++k) atlas.charts.push_back(std::move(pieces[k]));
    return true;
  };
  for (size_t i = 0, charts = atlas.charts.size(); i < charts; ++i) {
    const InjectivityReport& r = atlas.charts[i].injectivity;
    if (r.injective()) continue;
    std::ostringstream what;
    what << "is not injective (" << r.flipped << " flipped and " << r.degenerate << " degenerate triangles"
         << (r.boundary_simple ? "" : ", its boundary crossing itself") << ")";
    if (!grow_injective(i, what.str()))
      atlas.notes.push_back("chart of " + chart_name(atlas.charts[i]) + " (" + atlas.charts[i].domain + ") " + what.str() +
                            ": it could not be grown into disks that all map injectively");
  }
  atlas.param_ms = ms_since(t0);

  t0 = Clock::now();
  // Packing scales each chart by its 3D area: a chart injective in its own domain may still
  // lose triangles to rounding once scaled and moved into the atlas (a domain far thinner than
  // the atlas's resolution, such as the paper's annulus on a thin tube). Such a chart is grown
  // into disks as above and the atlas packed again, twice at most (the time counts as packing);
  // what still collapses is reported below.
  constexpr int kRepacks = 2;
  std::vector<int> collapsed;  // per chart, its triangles flipped or of zero area once packed
  // A margin m leaves room for n charts only if n slots of at least m x m fit in the square
  // with a margin round it: m <= 1 / (sqrt(n) + 1). Beyond that (45,000 separate triangles at
  // the default 0.005) the atlas is packed with half that bound, halved again while the
  // packing finds no room, and a note says so: an unwrap of that many charts should not end
  // in an error about its margin.
  PackOptions pack = options.pack;
  auto pack_with_room = [&](const std::vector<UVs>& uvs, const std::vector<double>& areas,
                            const std::vector<double>& uv_areas) {
    const double room = 1 / (std::sqrt(static_cast<double>(uvs.size())) + 1);
    if (pack.margin > room) pack.margin = room / 2;
    for (;;) {
      try {
        return pack_charts(uvs, areas, pack, uv_areas);
      } catch (const InvalidInputError&) {
        if (pack.margin == 0) throw;  // not the margin's fault
        pack.margin = pack.margin > 1e-9 ? pack.margin / 2 : 0;
      }
    }
  };
  struct Packing {
    std::vector<Chart> charts;
    std::vector<ChartPlacement> placements;
    UVs corner_uv;
    DistortionReport total;
    std::vector<int> collapsed;
    size_t notes = 0;
    std::pair<bool, int> rank;  // overlapping, lost triangles
    int round = 0;
  };
  std::optional<Packing> best;  // the best packing so far, once one has lost triangles
  int last_round = 0;
  const bool fixed_domains = std::any_of(atlas.charts.begin(), atlas.charts.end(), [](const Chart& c) {
    return c.domain == "circle" || c.domain == "square" || c.domain == "rectangle" || c.domain == "annulus";
  });
  for (int repack = 0;; ++repack) {
    std::vector<UVs> chart_uvs;
    std::vector<double> areas, uv_areas;
    for (const Chart& c : atlas.charts) {
      chart_uvs.push_back(c.uv);
      areas.push_back(c.distortion.area_3d);
      uv_areas.push_back(c.distortion.area_uv);
    }
    atlas.placements = pack_with_room(chart_uvs, areas, uv_areas);
    atlas.corner_uv = UVs::Zero(3 * seg.mesh.num_faces(), 2);
    // Each chart's faces in halves on both cores: every face's corners are written once.
    for (size_t i = 0; i < atlas.charts.size(); ++i) {
      const Chart& c = atlas.charts[i];
      for_each_in_halves(0, c.mesh.num_faces(), [&](int lf, int) {
        for (int k = 0; k < 3; ++k)
          atlas.corner_uv.row(3 * c.face_source[lf] + k) =
              atlas.placements[i].apply(c.uv.row(c.mesh.triangles(lf, k)).transpose()).transpose();
      });
    }
    atlas.total = atlas_distortion(seg.mesh, atlas);
    collapsed.assign(atlas.charts.size(), 0);
    const int lost = atlas.total.flipped + atlas.total.degenerate;
    // Relaxed charts keep their triangles apart in the atlas as in their domain (the barrier
    // holds their boundaries apart by far more than rounding); the fixed domains' crowded
    // charts are tested for overlaps once packed, whatever they lost.
    if (repack == 0 && lost == 0 && !fixed_domains) break;  // the usual way out
    for (size_t i = 0; lost > 0 && i < atlas.charts.size(); ++i)
      for (int f : atlas.charts[i].face_source)
        collapsed[i] += orient2d(atlas.corner_uv.row(3 * f).transpose(), atlas.corner_uv.row(3 * f + 1).transpose(),
                                 atlas.corner_uv.row(3 * f + 2).transpose()) <= 0;
    // A repacked atlas scales every chart anew, and one crowded far below the atlas's
    // resolution but left as it was may then overlap itself (the paper's annulus on a thin
    // torus at L2 1e14: 2 lost triangles in another chart before, itself overlapping after).
    // Such charts are grown into disks too, and of the packings the best stays: atlases rank
    // by whether they overlap, then by their lost triangles.
    std::vector<std::vector<int>> chart_faces;
    for (const Chart& c : atlas.charts) chart_faces.push_back(c.face_source);
    std::vector<std::pair<int, int>> overlapping;
    const std::pair<bool, int> rank{atlas_overlaps(atlas.corner_uv, chart_faces, &overlapping), lost};
    std::vector<char> overlaps(atlas.charts.size(), 0);
    for (const auto& [a, b] : overlapping) overlaps[a] = overlaps[b] = 1;
    last_round = repack;
    const bool better = !best || rank < best->rank;
    if (better && (rank == std::pair<bool, int>{false, 0} || repack == kRepacks)) {
      best.reset();  // this packing stays
      break;
    }
    if (repack == kRepacks) break;  // the best before is put back below
    if (better)
      best = Packing{atlas.charts, atlas.placements, atlas.corner_uv, atlas.total, collapsed, atlas.notes.size(), rank,
                     repack};
    bool replaced = false;
    for (size_t i = 0, charts = atlas.charts.size(); i < charts; ++i)
      if ((collapsed[i] > 0 || overlaps[i]) && atlas.charts[i].injectivity.injective())
        replaced |= grow_injective(i, collapsed[i] > 0 ? "lost " + std::to_string(collapsed[i]) + " triangles to rounding once packed"
                                                       : std::string("overlapped once packed"));
    if (!replaced) break;
  }
  if (best && best->round != last_round) {  // a later packing did worse
    atlas.charts = std::move(best->charts);
    atlas.placements = std::move(best->placements);
    atlas.corner_uv = std::move(best->corner_uv);
    atlas.total = best->total;
    collapsed = std::move(best->collapsed);
    atlas.notes.resize(best->notes);
    atlas.notes.push_back(std::string("charts grown into disks after losing triangles once packed made the atlas ") +
                          "worse (overlapping, or more triangles lost): the packing before them kept");
  }
  // (seg.topology, hence `topology`, follows exact cuts that refined the mesh since the start.)
  std::vector<std::pair<int, int>> seams[2];
  for_each_in_halves(0, 3 * seg.mesh.num_faces(), [&](int h, int half) {
    const int o = topology.twin[h];
    if (o < h) return;  // boundary (o < 0) or seen from the other side
    // Corner h is the tail of h in its face; he_next(o) is the same vertex in the other face.
    if (atlas.corner_uv.row(h) != atlas.corner_uv.row(he_next(o)) ||
        atlas.corner_uv.row(he_next(h)) != atlas.corner_uv.row(o)) {
      const int u = topology.tail[h], v = he_head(topology, h);
      seams[half].emplace_back(std::min(u, v), std::max(u, v));
    }
  });
  for (const auto& half : seams) atlas.seam_edges.insert(atlas.seam_edges.end(), half.begin(), half.end());
  std::sort(atlas.seam_edges.begin(), atlas.seam_edges.end());
  if (pack.margin != options.pack.margin) {
    std::ostringstream note;
    note << "a margin of " << options.pack.margin << " leaves no room for " << atlas.charts.size()
         << " charts: packed with a margin of " << pack.margin;
    atlas.notes.push_back(note.str());
  }
  // What still collapses once packed (its charts could not be grown into disks that do not).
  for (size_t i = 0; i < atlas.charts.size(); ++i) {
    if (collapsed[i] == 0) continue;
    Chart& c = atlas.charts[i];
    std::ostringstream note;
    note << "chart " << i << ": " << collapsed[i] << " of its triangles are flipped or of zero area once packed into the atlas"
         << (c.injectivity.injective() ? " (injective in its own domain, too thin for the atlas's precision)" : "");
    c.notes.push_back(note.str());
    atlas.notes.push_back(note.str());
  }
  atlas.pack_ms = ms_since(t0);
  return atlas;
}

}  // namespace paragraph::param
