#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <initializer_list>
#include <future>
#include <memory>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "chart_detail.h"
#include "coarsen.h"
#include "flatten.h"
#include "grow_disks.h"
#include "paragraph/errors.h"
#include "paragraph/parallel.h"
#include "paragraph/param/barycentric.h"
#include "paragraph/param/relax.h"

namespace paragraph::param::detail {

double loop_length(const TriMesh& m, const std::vector<int>& loop) {
  double len = 0;
  for (size_t i = 0; i < loop.size(); ++i) len += (point(m, loop[i]) - point(m, loop[(i + 1) % loop.size()])).norm();
  return len;
}

// Cumulative chord-length parameter in [0, 1) of each vertex of a closed loop, from loop[0].
std::vector<double> chord_parameters(const TriMesh& m, const std::vector<int>& loop) {
  std::vector<double> s(loop.size(), 0.0);
  double acc = 0;
  for (size_t i = 1; i < loop.size(); ++i) {
    acc += (point(m, loop[i]) - point(m, loop[i - 1])).norm();
    s[i] = acc;
  }
  const double total = acc + (point(m, loop.front()) - point(m, loop.back())).norm();
  for (double& x : s) x = total > 0 ? x / total : 0;
  return s;
}

Pinned pin_on_circle(const TriMesh& m, const std::vector<int>& loop) {
  Pinned p{std::vector<int>(m.num_vertices(), -1), UVs(0, 2)};
  const std::vector<double> s = chord_parameters(m, loop);
  for (size_t i = 0; i < loop.size(); ++i) {
    const double a = 2 * M_PI * s[i];
    p.pin(loop[i], Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  return p;
}

// The barycentric map with the chart's weights; with stretch reduction, the reweighted map
// when it lowers the L2 stretch of the first real_faces triangles (the others are virtual).
UVs solve(const TriMesh& m, const Topology& t, const Pinned& pinned, const ChartOptions& options,
          int real_faces) {
  const WeightMatrix w = barycentric_weights(m, t, options.weights);
  UVs uv = solve_barycentric(w, pinned.fixed, pinned.uv);
  if (!options.reduce_stretch) return uv;
  UVs reduced = reduce_stretch(m, w, pinned.fixed, pinned.uv, options.reduction).uv;
  // Strongly uneven weights make the system ill-conditioned: keep the reweighted map only if
  // no triangle came out flipped or flat in floating point, and only if it helps.
  const DistortionReport all = measure_distortion(m, reduced, false);
  if (all.flipped > 0 || all.degenerate > 0) return uv;
  std::vector<int> faces(real_faces < 0 ? m.num_faces() : real_faces);
  std::iota(faces.begin(), faces.end(), 0);
  if (measure_distortion(m, reduced, false, faces).l2 < measure_distortion(m, uv, false, faces).l2) uv = std::move(reduced);
  return uv;
}

// Moves the image of vertex c to the centre of the unit disk by the disk automorphism
// z -> (z - a) / (1 - conj(a) z), which keeps the boundary on the circle; kept only if the
// map stays injective.
void center_on(UVs& uv, const Triangles& tris, const std::vector<int>& loop, int c) {
  const std::complex<double> a(uv(c, 0), uv(c, 1));
  if (std::abs(a) >= 0.95 || std::abs(a) < 1e-9) return;
  UVs moved = uv;
  for (Eigen::Index v = 0; v < uv.rows(); ++v) {
    const std::complex<double> z(uv(v, 0), uv(v, 1));
    const std::complex<double> w = (z - a) / (1.0 - std::conj(a) * z);
    moved(v, 0) = w.real();
    moved(v, 1) = w.imag();
  }
  if (check_injective(tris, moved, loop).injective()) uv = std::move(moved);
}

// The multilayered virtual boundary (the paper's reference [26]): rings of virtual vertices
// and triangles outside a boundary chain. The outermost ring is pinned on the convex domain
// and the real boundary moves freely inside it, so a triangle with all three corners on the
// boundary (an ear of a zigzag contour) keeps its shape instead of being flattened onto a
// circle arc or a straight side. The extended map is still a Tutte embedding with a convex
// boundary, so the real triangles stay injective.
constexpr int kVirtualLayers = 2;

struct Extension {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<int, 3>> triangles;
  int real_vertices = 0;

  explicit Extension(const TriMesh& m) : real_vertices(m.num_vertices()) {
    for (int v = 0; v < m.num_vertices(); ++v) points.push_back(point(m, v));
    for (int f = 0; f < m.num_faces(); ++f) triangles.push_back({m.triangles(f, 0), m.triangles(f, 1), m.triangles(f, 2)});
  }

  TriMesh mesh() const {
    TriMesh out;
    out.positions.resize(static_cast<Eigen::Index>(points.size()), 3);
    for (size_t v = 0; v < points.size(); ++v) out.positions.row(v) = points[v].transpose();
    out.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
    for (size_t f = 0; f < triangles.size(); ++f)
      for (int c = 0; c < 3; ++c) out.triangles(f, c) = triangles[f][c];
    return out;
  }

  // Adds `layers` rings outside chain (consecutive boundary vertices in loop order, closed or
  // open), each `growth` times wider than the one before, and returns the chains of every
  // layer, the real chain first.
  std::vector<std::vector<int>> add_layers(const TriMesh& m, const Topology& t, const std::vector<int>& loop,
                                           const std::vector<int>& chain, bool closed,
                                           int layers = kVirtualLayers, double growth = 1.0) {
    std::unordered_map<int, size_t> position;
    for (size_t i = 0; i < loop.size(); ++i) position[loop[i]] = i;
    std::vector<Eigen::Vector3d> offset;
    for (int u : chain) {
      const size_t i = position.at(u);
      const Eigen::Vector3d prev = point(m, loop[(i + loop.size() - 1) % loop.size()]);
      const Eigen::Vector3d next = point(m, loop[(i + 1) % loop.size()]);
      const Eigen::Vector3d x = point(m, u);
      Eigen::Vector3d normal = Eigen::Vector3d::Zero(), inner = Eigen::Vector3d::Zero();
      int count = 0;
      for_each_outgoing(t, u, [&](int h) {
        const int f = he_face(h);
        normal += (point(m, m.triangles(f, 1)) - point(m, m.triangles(f, 0)))
                      .cross(point(m, m.triangles(f, 2)) - point(m, m.triangles(f, 0)));
        inner += point(m, he_head(t, h));
        ++count;
      });
      Eigen::Vector3d out = (next - prev).cross(normal);
      if (out.norm() < 1e-300) out = x - inner / std::max(count, 1);
      if (out.dot(x - inner / std::max(count, 1)) < 0 && count > 2) out = -out;
      const double length = 0.5 * ((x - prev).norm() + (x - next).norm());
      offset.push_back(out.normalized() * length);
    }
    std::vector<std::vector<int>> rings{chain};
    double width = 1.0;
    for (int layer = 0; layer < layers; ++layer, width *= growth) {
      const std::vector<int>& cur = rings.back();
      std::vector<int> next_chain;
      for (size_t i = 0; i < cur.size(); ++i) {
        points.push_back(points[cur[i]] + width * offset[i]);
        next_chain.push_back(static_cast<int>(points.size()) - 1);
      }
      const size_t edges = closed ? cur.size() : cur.size() - 1;
      for (size_t i = 0; i < edges; ++i) {
        const size_t j = (i + 1) % cur.size();
        triangles.push_back({cur[j], cur[i], next_chain[i]});
        triangles.push_back({cur[j], next_chain[i], next_chain[j]});
      }
      rings.push_back(std::move(next_chain));
    }
    return rings;
  }
};

// Chord-length parameters in [0, 1] along an open chain.
std::vector<double> chain_parameters(const std::vector<Eigen::Vector3d>& pts, const std::vector<int>& chain) {
  std::vector<double> s(chain.size(), 0.0);
  for (size_t i = 1; i < chain.size(); ++i) s[i] = s[i - 1] + (pts[chain[i]] - pts[chain[i - 1]]).norm();
  for (double& x : s) x = s.back() > 0 ? x / s.back() : 0;
  return s;
}

// Refinement moves interior vertices only, so the triangles along the boundary keep what the
// coarse relaxation gave them, where the boundary was stiffer than it is at full size (on the
// 590k-face torus: normalized L-infinity stretch 2.17 against 1.73 at full size). A band of
// `rings` rings along the boundary is therefore relaxed at full size (relax.h, boundary barrier
// on), its inner edge held: 1.78 there, for a fraction of a full-size step. `ties` (a cylinder's
// cut copies) stay at the offsets they have.
void relax_boundary_band(const TriMesh& mesh, const Topology& t, UVs& uv, const std::vector<int>& loop,
                         const std::vector<std::pair<int, int>>& ties, const RelaxOptions& options, int rings = 3) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  std::vector<int> ring(nv, rings);  // rings from the boundary, capped
  std::vector<int> frontier = loop, next;
  for (int v : loop) ring[v] = 0;
  for (int r = 1; r < rings && !frontier.empty(); ++r, frontier.swap(next)) {
    next.clear();
    for (int v : frontier)
      for_each_outgoing(t, v, [&](int h) {
        for (int w : {he_head(t, h), t.tail[he_prev(h)]})
          if (ring[w] > r) {
            ring[w] = r;
            next.push_back(w);
          }
      });
  }
  // The band: every triangle with a corner inside it; a vertex inside it has its whole star in
  // the band, the others (its inner edge) stay.
  std::vector<int> local(nv, -1), global;
  std::vector<Eigen::Vector3i> faces;
  for (int f = 0; f < nf; ++f) {
    if (std::min({ring[mesh.triangles(f, 0)], ring[mesh.triangles(f, 1)], ring[mesh.triangles(f, 2)]}) >= rings) continue;
    Eigen::Vector3i face;
    for (int k = 0; k < 3; ++k) {
      int& l = local[mesh.triangles(f, k)];
      if (l < 0) {
        l = static_cast<int>(global.size());
        global.push_back(mesh.triangles(f, k));
      }
      face[k] = l;
    }
    faces.push_back(face);
  }
  TriMesh band;
  band.positions.resize(static_cast<Eigen::Index>(global.size()), 3);
  UVs band_uv(static_cast<Eigen::Index>(global.size()), 2);
  Scaffold held;
  held.fixed.assign(global.size(), 0);
  for (size_t i = 0; i < global.size(); ++i) {
    band.positions.row(i) = mesh.positions.row(global[i]);
    band_uv.row(i) = uv.row(global[i]);
    held.fixed[i] = ring[global[i]] >= rings;
  }
  band.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) band.triangles.row(f) = faces[f].transpose();
  std::vector<int> band_loop;
  for (int v : loop) band_loop.push_back(local[v]);
  // A copy of a copy (a cut that starts on an earlier one) is tied to the first original, and
  // a vertex is a copy once.
  std::unordered_map<int, int> original_of;
  for (const auto& [original, copy] : ties) original_of.emplace(copy, original);
  std::vector<PeriodicPair> periodic;
  for (const auto& [copy, first] : original_of) {
    int root = first;
    for (size_t steps = 0; original_of.count(root) && steps < original_of.size(); ++steps) root = original_of.at(root);
    if (root == copy || original_of.count(root)) continue;  // a cycle: leave that vertex free
    periodic.push_back({local[root], local[copy], (uv.row(copy) - uv.row(root)).transpose()});
  }
  const RelaxResult relaxed = relax_chart(band, band_uv, band_loop, periodic, options, held);
  if (relaxed.kept_initial || relaxed.stopped_by_overlap) return;
  for (size_t i = 0; i < global.size(); ++i) uv.row(global[i]) = relaxed.uv.row(i) / relaxed.scale;
}

// What a coarse chart's map needs to be put back onto the chart it came from.
struct CoarseMapped {
  std::shared_ptr<const CoarseChart> coarse;
  std::vector<char> keep;  // the chart's boundary loop, which the coarsening kept
  Chart small;             // the coarse chart as mapped: its domain and notes
  UVs uv;                  // its map
  SweepPlan plan;
};

// A coarse chart whose relaxation relax_conformal_start stopped early (its stretch was wanted
// first), and what finishing it takes.
struct PendingRelax {
  std::unique_ptr<Relaxation> relaxation;  // null once finished
  bool coarser = false;                    // its start was relaxed first as a coarser chart
  bool overlapped = false;                 // finished by running into an overlap
};

// A chart's domain relaxed from its conformal start (relaxed first as a coarser chart or not).
const char* conformal_domain(const RelaxResult& relaxed, bool coarser) {
  return relaxed.kept_initial && !coarser ? "conformal" : "conformal+relaxed";
}

// Finishes what relax_conformal_start stopped early: the chart's uv and domain then as that
// would have made them in one go. False if the relaxation ran into an overlap, now or before
// (relax_conformal_start would have declined: the caller maps the chart otherwise).
bool relax_later(PendingRelax& later, Chart& chart, UVs& uv) {
  if (!later.relaxation) return !later.overlapped;
  const RelaxResult relaxed = later.relaxation->run(0);
  later.relaxation.reset();
  later.overlapped = relaxed.stopped_by_overlap;
  if (later.overlapped) return false;
  chart.domain = conformal_domain(relaxed, later.coarser);
  if (!relaxed.kept_initial) uv = relaxed.uv;
  return true;
}

int most_stretched_inner(const Chart& chart, const UVs& uv, const std::vector<char>& on_boundary) {
  const Eigen::VectorXd stretch = vertex_stretch(chart.mesh, uv);
  double worst = 0;
  int source = -1;
  for (int v = 0; v < chart.mesh.num_vertices(); ++v)
    if (!on_boundary[v] && std::isfinite(stretch[v]) && stretch[v] > worst) {
      worst = stretch[v];
      source = chart.vertex_source[v];
    }
  return source;
}

// What a deferred chart is judged by: its coarse chart's stretch and most stretched inner vertex.
void judge_coarse_chart(const Chart& small, const UVs& uv, const std::vector<int>& coarse_loop, DeferredDisk& d) {
  d.l2_normalized = measure_distortion(small.mesh, uv, false).l2_normalized;
  d.most_stretched = most_stretched_inner(small, uv, on_loops(small.mesh.num_vertices(), {coarse_loop}));
}

// What the coarse chart's map said, as the chart's notes.
std::vector<std::string> coarse_chart_notes(const Chart& small) {
  std::vector<std::string> notes;
  for (const std::string& note : small.notes) notes.push_back("coarse chart: " + note);
  return notes;
}

// The chart's uv from its coarse chart's map: the collapsed vertices put back, the band along
// the boundary relaxed (kept only if that leaves the map injective), then the judge's say.
// Empty if a stage refused (a note says why).
std::optional<UVs> refine_from_coarse(Chart& chart, const Topology& t, const std::vector<int>& loop,
                                      const CoarseMapped& mapped, const std::vector<std::pair<int, int>>& ties,
                                      const RelaxOptions& relax_options,
                                      const std::function<std::string(const UVs&)>& judge) {
  auto refuse = [&](const std::string& why) {
    chart.notes.push_back("mapped at full size, not through a coarse chart: " + why);
    return std::nullopt;
  };
  try {
    std::optional<UVs> uv = prolong_chart(chart.mesh, mapped.keep, *mapped.coarse, mapped.uv, 2, &mapped.plan);
    if (!uv) return refuse("a collapsed vertex could not be put back without flipping a triangle");
    UVs banded = *uv;
    relax_boundary_band(chart.mesh, t, banded, loop, ties, relax_options);
    InjectivityReport check = check_injective(chart.mesh.triangles, banded, loop);
    if (check.injective()) uv = std::move(banded);
    else check = check_injective(chart.mesh.triangles, *uv, loop);
    if (!check.injective())
      return refuse("the refined map has " + std::to_string(check.flipped) + " flipped and " +
                    std::to_string(check.degenerate) + " degenerate triangles" +
                    (check.boundary_simple ? "" : " and a self-intersecting boundary"));
    if (judge)
      if (const std::string why = judge(*uv); !why.empty()) return refuse(why);
    // Putting the vertices back relaxes them, whether or not the coarse chart was.
    const std::string& domain = mapped.small.domain;
    const bool relaxed = domain.size() >= 8 && domain.compare(domain.size() - 8, 8, "+relaxed") == 0;
    chart.domain = relaxed ? domain : domain + "+relaxed";
    for (std::string& note : coarse_chart_notes(mapped.small)) chart.notes.push_back(std::move(note));
    chart.notes.push_back((relaxed ? "relaxed as a coarse chart of " : "mapped as a coarse chart (not relaxed) of ") +
                          std::to_string(mapped.small.mesh.num_vertices()) + " vertices, then refined");
    return uv;
  } catch (const Error& e) {
    return refuse(e.what());
  }
}

// The relaxed map of a large chart through its coarse chart (coarsen.h): map_coarse(coarse
// chart, its topology, its boundary loop, options, its start or null) maps the coarse chart as
// any other (a Chart with the same domain and its vertices' sources and cut copies), or
// declines (empty); the collapsed vertices are then put back. start: an injective map of the
// chart, which the coarsening keeps valid and whose rows map_coarse gets. judge, if given, may
// still refuse the refined map (it returns why, or nothing). ahead, if given, runs on the other
// core with the coarse chart's mesh while map_coarse maps it. coarse, if given and set, is the
// coarse chart an earlier call without a start made of this chart (the coarsening depends on the
// chart and the options alone), and is set to this call's otherwise. deferred, if given
// (without a judge), gets the coarse chart's map and its stretch instead of the refined map,
// which is then returned with no rows (map_disk). Empty if map_coarse declined, or a stage refused (a note says
// which): the caller then maps the chart otherwise.
// No relaxation at full size follows: on the 590k-face torus as one chart it took the
// normalized L2 stretch from 1.026 to 1.022 in 9 steps (4.5 s), where the coarse chart and
// putting the vertices back cost about 0.7 s together.
template <typename MapCoarse>
std::optional<UVs> map_through_coarse_chart(Chart& chart, const Topology& t, const std::vector<int>& loop,
                                            const ChartOptions& options, const std::vector<std::pair<int, int>>& ties,
                                            const UVs* start, MapCoarse&& map_coarse,
                                            const std::function<std::string(const UVs&)>& judge = {},
                                            const std::function<void(const TriMesh&)>& ahead = {},
                                            std::shared_ptr<const CoarseChart>* made = nullptr,
                                            std::optional<DeferredDisk>* deferred = nullptr,
                                            std::shared_ptr<PendingRelax> pending = nullptr) {
  auto refuse = [&](const std::string& why) {
    chart.notes.push_back("mapped at full size, not through a coarse chart: " + why);
    return std::nullopt;
  };
  // An optional speed-up: whatever goes wrong in it leaves the full-size map to do the work.
  try {
    auto mapped = std::make_shared<CoarseMapped>();
    mapped->keep = on_loops(chart.mesh.num_vertices(), {loop});
    const std::vector<char>& keep = mapped->keep;
    if (!made || !*made || start)
      mapped->coarse = std::make_shared<const CoarseChart>(
          coarsen_chart(chart.mesh, keep, coarsen_options(options, chart.mesh.num_vertices()), start));
    else
      mapped->coarse = *made;
    if (made && !start && !*made) *made = mapped->coarse;
    const CoarseChart& coarse = *mapped->coarse;
    if (2 * coarse.mesh.num_vertices() > chart.mesh.num_vertices())
      return refuse("collapses left " + std::to_string(coarse.mesh.num_vertices()) + " of its " +
                    std::to_string(chart.mesh.num_vertices()) + " vertices (the boundary and the vertices next to it stay)");
    Chart& small = mapped->small;
    small.domain = chart.domain;
    small.mesh = coarse.mesh;
    for (int v : coarse.to_fine) small.vertex_source.push_back(chart.vertex_source[v]);
    for (const auto& [original, copy] : chart.cut_copies)  // on the boundary, so never collapsed
      small.cut_copies.emplace_back(coarse.to_coarse[original], coarse.to_coarse[copy]);
    const std::vector<int> coarse_loop = coarse.coarse_vertices(loop);
    // The coarse chart is mapped at its own size, not through a coarser one yet (it is as large
    // as the threshold on a large chart, and larger where the boundary holds many vertices).
    ChartOptions at_own_size = options;
    at_own_size.coarse_chart_vertices = 0;
    const UVs coarse_start = start ? coarse.coarse_rows(*start) : UVs();
    // The sweeps' plan needs only the chart, `ahead` only the coarse chart's mesh: the other
    // core does both while this one maps.
    std::optional<UVs> coarse_uv;
    run_both(
        [&]() {
          coarse_uv = map_coarse(small, build_topology(small.mesh), coarse_loop, at_own_size,
                                 start ? &coarse_start : nullptr);
        },
        [&]() {
          if (ahead) ahead(coarse.mesh);
          mapped->plan = plan_sweeps(chart.mesh, keep);
        });
    if (!coarse_uv) return std::nullopt;  // map_coarse declined: the caller tries another way
    mapped->uv = std::move(*coarse_uv);
    // A judged map is never deferred: the judge may hold references to its caller's frame.
    if (!deferred || judge) {
      // A relaxation stopped early is finished first; its overlap declines as it would have.
      if (pending && !relax_later(*pending, small, mapped->uv)) return std::nullopt;
      return refine_from_coarse(chart, t, loop, *mapped, ties, options.relax_options, judge);
    }
    DeferredDisk out;
    judge_coarse_chart(small, mapped->uv, coarse_loop, out);
    out.notes = coarse_chart_notes(small);
    out.refine = [mapped, loop, ties, pending, relax_options = options.relax_options](Chart& c, const Topology& ct) {
      if (pending && !relax_later(*pending, mapped->small, mapped->uv)) {
        c.notes.push_back("mapped again: the coarse chart's relaxation ran into an overlap");
        return std::optional<UVs>();
      }
      return refine_from_coarse(c, ct, loop, *mapped, ties, relax_options, {});
    };
    if (pending && pending->relaxation)
      out.judge_at_coarse_size = [mapped, coarse_loop, pending](DeferredDisk& d) {
        // On an overlap the stretch so far stands; refine then declines.
        if (relax_later(*pending, mapped->small, mapped->uv)) judge_coarse_chart(mapped->small, mapped->uv, coarse_loop, d);
      };
    deferred->emplace(std::move(out));
    return UVs(0, 2);
  } catch (const Error& e) {
    return refuse(e.what());
  }
}

bool map_through_coarse(const Chart& chart, const ChartOptions& options) {
  return options.relax && options.relax_options.max_iterations > 0 && has_coarse_chart(chart.mesh, options);
}

// The conformal start's options for a disk chart: its weights, and its slit tips (the boundary's
// two neighbours of a tip are copies of one vertex).
FlattenOptions flatten_options(const Chart& chart, const std::vector<int>& loop, const ChartOptions& options) {
  FlattenOptions flatten;
  flatten.weights = options.weights;
  for (size_t i = 0; i < loop.size(); ++i) {
    const int before = loop[(i + loop.size() - 1) % loop.size()], after = loop[(i + 1) % loop.size()];
    if (before != after && chart.vertex_source[before] == chart.vertex_source[after]) flatten.tips.push_back(loop[i]);
  }
  return flatten;
}

// The note of a start the relaxation left as it was (RelaxOptions::max_start_energy).
std::string beyond_reach_note(double energy, const char* start) {
  std::ostringstream note;
  note << "not relaxed: the " << start << " is crowded beyond what the relaxation undoes (energy " << energy
       << " per unit area, 4 is isometric)";
  return note.str();
}

// Notes a start whose conformal polygon crossed itself (its curvature blended with a circle's).
void note_if_blended(Chart& chart, const FlattenResult& start) {
  if (!start.uv || !start.polygon_crossed) return;
  std::ostringstream note;
  note << "conformal start with " << start.blend
       << " of its boundary curvature, the rest a circle's (the conformal boundary polygon crosses itself)";
  chart.notes.push_back(note.str());
}

// The note of a disk relaxed from the circle because it has no conformal start.
std::string no_conformal_start_note(const std::string& refused) {
  return "no conformal start (" + refused + "): relaxed from the circle";
}

// A crowded start relaxes in small steps, each held back short of the nearest flip: the horse
// subdivided three times, slit open, went from 369 to 4.28 in 140 steps on its coarse chart of
// 15,000 vertices. From kCrowdedStart (per unit area, 4 is isometric) on a chart of at least
// kCoarserVertices, the start is first relaxed on a coarse chart of its own, a sixth of the
// chart's size, coarsened within the start (the boundary's neighbours may go too: this coarse
// chart only gives the start its shape), and the vertices are put back. That horse chart then
// took 31 steps at 4,303 vertices and 57 at full size, from 7.8 (relaxation work, vertices times
// steps, over the whole unwrap: horse 2.15 -> 1.04 million, cow subdivided three times 6.55 ->
// 4.96; stretch 1.0466 either way on the horse, L-infinity 8.10 -> 8.36; the cow 1.081 -> 1.079,
// 2.68 -> 2.55). From 10 the cow needed a third chart. Empty where this does not apply or a
// stage refused; a note says when it did.
std::optional<UVs> relaxed_coarser(Chart& chart, const std::vector<int>& loop, const UVs& start,
                                   const RelaxOptions& relax_options) {
  constexpr double kCrowdedStart = 20;
  constexpr int kCoarserVertices = 6000;
  const TriMesh& mesh = chart.mesh;
  const int nv = mesh.num_vertices();
  if (nv < kCoarserVertices) return std::nullopt;
  const double energy = relax_energy(mesh, start);
  if (!(energy >= kCrowdedStart && energy <= relax_options.max_start_energy)) return std::nullopt;
  const std::vector<char> keep = on_loops(nv, {loop});
  CoarsenOptions coarsen;
  coarsen.target_vertices = nv / 6;
  coarsen.held_multiple = 1;
  const CoarseChart coarse = coarsen_chart(mesh, keep, coarsen, &start);
  if (2 * coarse.mesh.num_vertices() > nv) return std::nullopt;
  const RelaxResult relaxed =
      relax_chart(coarse.mesh, coarse.coarse_rows(start), coarse.coarse_vertices(loop), {}, relax_options);
  if (relaxed.kept_initial) return std::nullopt;
  std::optional<UVs> uv = prolong_chart(mesh, keep, coarse, relaxed.uv, 2);
  if (!uv || !check_injective(mesh.triangles, *uv, loop).injective()) return std::nullopt;
  std::ostringstream note;
  note << "the conformal start (energy " << energy << " per unit area) relaxed first as a coarser chart of "
       << coarse.mesh.num_vertices() << " vertices";
  chart.notes.push_back(note.str());
  return uv;
}

// The chart relaxed from a conformal start (its domain then `conformal`, or `conformal+relaxed`
// if the relaxation moved it), a crowded one relaxed first as a coarser chart; empty if the
// relaxation ran into an overlap. setup: the relaxation's, prepared for the chart's mesh, or
// null. With `later` (the coarse chart of a map that may wait, whose stretch decides whether it
// is wanted at all) the relaxation stops at kLooseTolerance times its tolerance, and goes on in
// relax_later, if the map is wanted after all, exactly as it would have (Relaxation): the
// slow tail is left out of maps that are replaced (the cow subdivided three times, same atlas,
// 3.5 -> 2.9 s, medians of 3), which measure a little higher (its hemispheres 1.1964 and
// 1.3087 -> 1.1981 and 1.3125 as first mapped; clearly_above_loosely allows for that).
std::optional<UVs> relax_conformal_start(Chart& chart, const std::vector<int>& loop, const ChartOptions& options,
                                         const UVs& start, std::shared_ptr<RelaxSetup> setup = nullptr,
                                         PendingRelax* later = nullptr) {
  constexpr double kLooseTolerance = 10;
  const std::optional<UVs> coarser = relaxed_coarser(chart, loop, start, options.relax_options);
  const UVs& from = coarser ? *coarser : start;
  Relaxation relaxation(chart.mesh, from, loop, {}, options.relax_options, {}, false, std::move(setup));
  const RelaxResult relaxed = relaxation.run(later ? kLooseTolerance * options.relax_options.tolerance : 0);
  if (relaxed.stopped_by_overlap) return std::nullopt;
  if (relaxed.out_of_reach) chart.notes.push_back(beyond_reach_note(relaxed.energy_before, "conformal start"));
  chart.domain = conformal_domain(relaxed, coarser.has_value());
  if (later && !relaxation.finished())
    *later = PendingRelax{std::make_unique<Relaxation>(std::move(relaxation)), coarser.has_value(), false};
  return relaxed.kept_initial ? from : relaxed.uv;
}

// The chart alone relaxed from start (its boundary free behind the barrier, relax.h), "+relaxed"
// appended to its domain; or the start itself, noted, if it is beyond reach (a scaffold's real
// triangles would be as crowded). Empty if the relaxation ran into an overlap or could not
// improve the start: the caller then relaxes the chart inside its virtual rings.
std::optional<UVs> relaxed_free(Chart& chart, const UVs& start, const std::vector<int>& loop,
                                const std::vector<PeriodicPair>& ties, const ChartOptions& options, bool free_offset,
                                std::shared_ptr<RelaxSetup> setup = nullptr) {
  RelaxResult free = relax_chart(chart.mesh, start, loop, ties, options.relax_options, {}, free_offset, std::move(setup));
  if (!free.stopped_by_overlap && !free.kept_initial) {
    chart.domain += "+relaxed";
    return std::move(free.uv);
  }
  if (free.out_of_reach) {
    chart.notes.push_back(beyond_reach_note(free.energy_before, "barycentric map"));
    return start;
  }
  return std::nullopt;
}

// The virtual rings as a scaffold (relax.h): the chains given fixed, the virtual triangles (all
// but the first real_faces) weighted lightly.
Scaffold virtual_ring_scaffold(const TriMesh& extended, int real_faces, std::initializer_list<const std::vector<int>*> fixed) {
  Scaffold scaffold;
  scaffold.fixed.assign(extended.num_vertices(), 0);
  for (const std::vector<int>* chain : fixed)
    for (int v : *chain) scaffold.fixed[v] = 1;
  scaffold.face_weight.assign(extended.num_faces(), 1e-3);
  std::fill(scaffold.face_weight.begin(), scaffold.face_weight.begin() + real_faces, 1.0);
  return scaffold;
}

// Disk chart without a conformal start: the virtual ring pinned on the unit circle, or on the
// unit square with corners at its quarter points by chord length; relaxed if asked, with setup
// (prepare_relax of the chart's mesh) if given. center: a chart vertex to move to the disk's
// centre, or -1.
UVs map_disk_on_domain(Chart& chart, const Topology& t, const std::vector<int>& loop, DiskDomain domain,
                       const ChartOptions& options, int center, std::shared_ptr<RelaxSetup> setup) {
  // With relaxation the rings widen outwards, so that the chart sits well inside the circle
  // and has room to take its own shape.
  Extension ext(chart.mesh);
  const std::vector<int> outer = options.relax ? ext.add_layers(chart.mesh, t, loop, loop, true, 4, 2.5).back()
                                               : ext.add_layers(chart.mesh, t, loop, loop, true).back();
  const TriMesh m = ext.mesh();
  const Topology mt = build_topology(m);
  Pinned pinned;
  if (domain == DiskDomain::Circle) {
    pinned = pin_on_circle(m, outer);
  } else {
    pinned = Pinned{std::vector<int>(m.num_vertices(), -1), UVs(0, 2)};
    std::vector<int> closed_outer = outer;
    closed_outer.push_back(outer.front());
    const std::vector<double> s = chain_parameters(ext.points, closed_outer);
    const Eigen::Vector2d corners[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (size_t i = 0; i < outer.size(); ++i) {
      const double u = 4 * s[i];
      const int side = std::min(3, static_cast<int>(u));
      // Each side bows out by a hair, so the domain is strictly convex: on exactly straight
      // sides, long runs of pinned vertices leave the solve ill-conditioned near them.
      const double t = u - side;
      const Eigen::Vector2d along = corners[(side + 1) % 4] - corners[side];
      const Eigen::Vector2d outward(along.y(), -along.x());
      pinned.pin(outer[i], corners[side] + t * along + 0.01 * std::sin(M_PI * t) * outward);
    }
  }
  UVs uv = solve(m, mt, pinned, options, chart.mesh.num_faces());
  if (center >= 0 && domain == DiskDomain::Circle) center_on(uv, m.triangles, outer, center);
  if (options.relax) {
    // The chart alone, its boundary free behind the barrier (relax.h). Should that still end
    // in an overlap (the exact check caught what the barrier did not), the chart is relaxed
    // again inside its virtual rings, the outermost ring fixed (relax.h, Scaffold).
    if (std::optional<UVs> free = relaxed_free(chart, uv.topRows(ext.real_vertices), loop, {}, options, false,
                                               std::move(setup)))
      return *free;
    RelaxResult relaxed =
        relax_chart(m, uv, outer, {}, options.relax_options, virtual_ring_scaffold(m, chart.mesh.num_faces(), {&outer}));
    if (!relaxed.kept_initial) {
      uv = std::move(relaxed.uv);
      chart.domain += "+relaxed";
    }
  }
  return uv.topRows(ext.real_vertices);
}

// A large relaxed disk chart through its coarse chart, from the coarse chart's own conformal
// start. Where that is refused for any reason but a polygon that crosses itself (a fold of its
// barycentric interior above all, likelier among large coarse triangles) the chart's own
// conformal start is computed (into full_start) and, if it is not refused, the chart is
// coarsened within it and the coarse chart relaxed from its rows. Where both are refused, or the
// coarse chart's polygon crossed itself (full_start then stays empty), the coarse chart goes the
// circle's way, kept if its worst triangle is not far off, or always for a trial (map_disk).
// Empty otherwise: map_disk then maps the chart at full size, as it would have. deferred (see
// map_disk) waits on the coarse chart from its own start, or a trial's from the circle; the
// route through the chart's own start does not wait (it is rare).
std::optional<UVs> map_disk_through_coarse_chart(Chart& chart, const Topology& t, const std::vector<int>& loop,
                                                 const FlattenOptions& flatten, const ChartOptions& options,
                                                 std::optional<FlattenResult>& full_start, bool trial,
                                                 std::optional<DeferredDisk>* deferred) {
  bool own_start_refused = false, harmonic_folded = false, polygon_crossed = false;
  std::string coarse_refused;  // why the coarse chart has no conformal start
  // The coarse chart's relaxation is set up (its proxy's ordering above all) on the other core
  // while this one computes the conformal start: on the 590k-face torus about 40 ms less.
  std::promise<std::shared_ptr<RelaxSetup>> setup_made;
  std::future<std::shared_ptr<RelaxSetup>> setup = setup_made.get_future();
  auto prepare = [&](const TriMesh& coarse_mesh) {
    try {
      setup_made.set_value(prepare_relax(coarse_mesh));
    } catch (...) {
      setup_made.set_exception(std::current_exception());
    }
  };
  // A map that may wait (deferred) is wanted for its stretch first: its coarse chart is relaxed
  // loosely, and to the end only when it is refined or its stretch is near the threshold.
  const std::shared_ptr<PendingRelax> pending = deferred ? std::make_shared<PendingRelax>() : nullptr;
  auto own_start = [&](Chart& coarse, const Topology& ct, const std::vector<int>& coarse_loop, const ChartOptions& o,
                       const UVs*) -> std::optional<UVs> {
    const FlattenResult start = flatten_boundary_first(coarse.mesh, ct, coarse_loop, flatten_options(coarse, coarse_loop, o));
    harmonic_folded = start.harmonic_folded;
    polygon_crossed = start.polygon_crossed;
    coarse_refused = start.refused;
    if (!start.uv) {
      own_start_refused = true;
      return std::nullopt;
    }
    note_if_blended(coarse, start);
    return relax_conformal_start(coarse, coarse_loop, o, *start.uv, setup.get(), pending.get());
  };
  // A disk's cut copies move apart freely, as at full size. The circle's way below maps the same
  // coarse chart again.
  std::shared_ptr<const CoarseChart> coarse;
  if (std::optional<UVs> uv =
          map_through_coarse_chart(chart, t, loop, options, {}, nullptr, own_start, {}, prepare, &coarse, deferred, pending))
    return uv;
  if (!own_start_refused) return std::nullopt;
  // Where the coarse chart's conformal polygon crossed itself (and no blend with the circle gave
  // it an injective start: none was simple, or the interior folded in the first that was), so
  // did the chart's wherever it was tried (the same boundary, its curvature from a finer
  // interior: fertility and the horse with holes subdivided twice, where the chart's Poisson
  // solve cost 0.6 s of 3.4; the horse's blended interior folded at full size too): the
  // circle's way follows at once. Should that be refused too, map_disk still tries the chart's
  // own start.
  // Where the coarse chart's harmonic interior folded, the chart's (of the same polygon, and
  // many times larger) is not worth its solve.
  if (!polygon_crossed) {
    FlattenOptions full_size = flatten;
    full_size.harmonic = !harmonic_folded;
    full_start = flatten_boundary_first(chart.mesh, t, loop, full_size);
  }
  if (!full_start || !full_start->uv) {
    // No conformal start to coarsen within: the coarse chart from the circle, kept only if its
    // worst triangle is not far off (it was better than full size on a subdivided torus with
    // holes, L-infinity 2.1 against 7.5, and far worse on a subdivided camel head, 72 against
    // 3.6). Its relaxation takes the setup made for the conformal start's.
    constexpr double kWorstStretch = 10;
    auto circle = [&](Chart& coarse, const Topology& ct, const std::vector<int>& coarse_loop, const ChartOptions& o,
                      const UVs*) -> std::optional<UVs> {
      coarse.notes.push_back(no_conformal_start_note(coarse_refused));
      return map_disk_on_domain(coarse, ct, coarse_loop, DiskDomain::Circle, o, -1, setup.valid() ? setup.get() : nullptr);
    };
    auto not_far_off = [&](const UVs& uv) {
      const double worst = measure_distortion(chart.mesh, uv, false).linf_normalized;
      if (worst <= kWorstStretch) return std::string();
      std::ostringstream why;
      why << (polygon_crossed ? "the coarse chart's boundary polygon crosses itself, blended or not (the chart's own start is tried next)"
                              : "neither the coarse chart nor the chart has a conformal start")
          << ", and the coarse chart from the circle left normalized L-infinity stretch " << worst;
      return why.str();
    };
    // A trial's map is kept whatever its worst triangle, and so may wait; the others are judged.
    if (trial) return map_through_coarse_chart(chart, t, loop, options, {}, nullptr, circle, {}, {}, &coarse, deferred);
    return map_through_coarse_chart(chart, t, loop, options, {}, nullptr, circle, not_far_off, {}, &coarse);
  }
  auto given_start = [&](Chart& coarse, const Topology&, const std::vector<int>& coarse_loop, const ChartOptions& o,
                         const UVs* start) { return relax_conformal_start(coarse, coarse_loop, o, *start); };
  std::optional<UVs> uv = map_through_coarse_chart(chart, t, loop, options, {}, &*full_start->uv, given_start);
  if (uv) {
    chart.notes.push_back("the coarse chart's own conformal start was refused: coarsened within the chart's");
    note_if_blended(chart, *full_start);
  }
  return uv;
}

// Disk chart: relaxed on the circle, from a conformal start where there is one (through a coarse
// chart if large), else map_disk_on_domain. center: a chart vertex to move to the disk's centre,
// or -1. With the relaxation on, a developable disk (its inside vertices flat, if it has any) is
// first laid flat triangle by triangle, isometric, and kept so if that does not overlap: a map
// from a domain crushes thin triangles that the relaxation then cannot bring back (a flat strip
// of 177-degree triangles came out at 2.0, a needle's cone at 3.3, two-triangle pieces of a
// wireframe cube at 1.37).
UVs map_disk(Chart& chart, const Topology& t, const std::vector<int>& loop, DiskDomain domain,
             const ChartOptions& options, int center, bool trial, std::optional<DeferredDisk>* deferred) {
  if (options.relax)
    if (std::optional<UVs> flat = unfold_developable_disk(chart.mesh, t);
        flat && check_injective(chart.mesh.triangles, *flat, loop).injective()) {
      chart.domain = "unfolded";
      return *flat;
    }
  if (options.relax && domain == DiskDomain::Circle) {
    // A conformal start (flatten.h) leaves the relaxation a fraction of the steps the circle
    // does, so it takes the default circle's place (a square asked for is kept). Should it be
    // refused, or the relaxation from it end in an overlap, the circle's way below follows.
    const FlattenOptions flatten = flatten_options(chart, loop, options);
    std::optional<FlattenResult> full_start;  // the chart's own conformal start, computed once
    if (map_through_coarse(chart, options)) {
      if (std::optional<UVs> uv =
              map_disk_through_coarse_chart(chart, t, loop, flatten, options, full_start, trial, deferred))
        return *uv;
    }
    if (!full_start) full_start = flatten_boundary_first(chart.mesh, t, loop, flatten);
    const FlattenResult& start = *full_start;
    if (start.uv) {
      note_if_blended(chart, start);
      if (std::optional<UVs> uv = relax_conformal_start(chart, loop, options, *start.uv)) return *uv;
      chart.notes.push_back("the relaxation from the conformal start ran into an overlap: relaxed from the circle");
    } else {
      chart.notes.push_back(no_conformal_start_note(start.refused));
    }
  }
  return map_disk_on_domain(chart, t, loop, domain, options, center, nullptr);
}

// Cylinder chart on [0, width] x [0, 1]: beta_1 along the bottom, beta_2 along the top (each
// behind its virtual rings), the two copies of the cut on the vertical sides at equal heights.
UVs map_cylinder(Chart& chart, const Topology& t, const std::vector<int>& loop, const std::vector<size_t>& corner_at,
                 double width, const ChartOptions& options) {
  auto segment = [&](size_t from, size_t to) {
    std::vector<int> out;
    for (size_t i = corner_at[from];; i = (i + 1) % loop.size()) {
      out.push_back(loop[i]);
      if (i == corner_at[to]) break;
    }
    return out;
  };
  if (map_through_coarse(chart, options)) {
    // The coarse loop runs as the chart's, so the corners sit at the same places along it.
    auto map_coarse = [&](Chart& coarse, const Topology& ct, const std::vector<int>& coarse_loop,
                          const ChartOptions& coarse_options, const UVs*) -> std::optional<UVs> {
      return map_cylinder(coarse, ct, coarse_loop, corner_at, width, coarse_options);
    };
    // The strip's two sides stay one translation apart.
    if (std::optional<UVs> uv = map_through_coarse_chart(chart, t, loop, options, chart.cut_copies, nullptr, map_coarse))
      return *uv;
  }
  const std::vector<int> bottom = segment(0, 1), right = segment(1, 2), top = segment(2, 3), left = segment(3, 0);
  Extension ext(chart.mesh);
  const auto bottom_layers = ext.add_layers(chart.mesh, t, loop, bottom, false);
  const auto top_layers = ext.add_layers(chart.mesh, t, loop, top, false);
  const TriMesh m = ext.mesh();
  const Topology mt = build_topology(m);
  Pinned pinned{std::vector<int>(m.num_vertices(), -1), UVs(0, 2)};
  const std::vector<double> sb = chain_parameters(ext.points, bottom_layers.back());
  const std::vector<double> st = chain_parameters(ext.points, top_layers.back());
  for (size_t i = 0; i < sb.size(); ++i) pinned.pin(bottom_layers.back()[i], {width * sb[i], 0.0});
  for (size_t i = 0; i < st.size(); ++i) pinned.pin(top_layers.back()[i], {width * (1 - st[i]), 1.0});
  // Heights on the cut: chord length along the real cut between margins that the virtual
  // columns take, the same for both copies (keyed by the vertex they copy).
  const std::vector<double> lambda = chain_parameters(ext.points, right);
  double cut_length = 0, ring = 0;
  for (size_t i = 1; i < right.size(); ++i) cut_length += (ext.points[right[i]] - ext.points[right[i - 1]]).norm();
  for (const auto* layers : {&bottom_layers, &top_layers})
    for (size_t l = 1; l < layers->size(); ++l)
      ring += (ext.points[(*layers)[l].front()] - ext.points[(*layers)[l - 1].front()]).norm() +
              (ext.points[(*layers)[l].back()] - ext.points[(*layers)[l - 1].back()]).norm();
  ring /= 4 * kVirtualLayers;  // mean virtual step
  const double step = ring / (cut_length + 2 * kVirtualLayers * ring);
  std::unordered_map<int, double> height;  // by source vertex
  for (size_t i = 0; i < right.size(); ++i)
    height[chart.vertex_source[right[i]]] = kVirtualLayers * step + (1 - 2 * kVirtualLayers * step) * lambda[i];
  for (int v : right) pinned.pin(v, {width, height.at(chart.vertex_source[v])});
  for (int v : left) pinned.pin(v, {0.0, height.at(chart.vertex_source[v])});
  // The virtual columns under and over the corners.
  for (int l = 1; l < kVirtualLayers; ++l) {
    const double below = (kVirtualLayers - l) * step, above = 1 - below;
    pinned.pin(bottom_layers[l].front(), {0.0, below});
    pinned.pin(bottom_layers[l].back(), {width, below});
    pinned.pin(top_layers[l].front(), {width, above});
    pinned.pin(top_layers[l].back(), {0.0, above});
  }
  UVs uv = solve(m, mt, pinned, options, chart.mesh.num_faces());
  if (options.relax) {
    // The chart alone (as for disks), the cut copies tied by one translation that is itself
    // optimized: the strip picks its own circumference and shear.
    std::vector<PeriodicPair> free_ties;
    for (const auto& [original, copy] : chart.cut_copies) {
      // Either copy may be on the right; one translation ties them right minus left.
      const bool copy_right = uv(copy, 0) > uv(original, 0);
      const int left = copy_right ? original : copy, right = copy_right ? copy : original;
      free_ties.push_back({left, right, (uv.row(right) - uv.row(left)).transpose()});
    }
    if (std::optional<UVs> free = relaxed_free(chart, uv.topRows(ext.real_vertices), loop, free_ties, options, true))
      return *free;
    // Else inside the virtual rings: their outermost chains stay on the bottom and top lines,
    // the two sides (cut copies and virtual columns) stay tied by the translation between
    // them, so the strip keeps closing seamlessly and cannot overlap itself.
    const Scaffold scaffold =
        virtual_ring_scaffold(m, chart.mesh.num_faces(), {&bottom_layers.back(), &top_layers.back()});
    std::vector<PeriodicPair> periodic;
    auto tie = [&](int a, int b) { periodic.push_back({a, b, (uv.row(b) - uv.row(a)).transpose()}); };
    for (const auto& [original, copy] : chart.cut_copies) tie(original, copy);
    for (int l = 1; l < kVirtualLayers; ++l) {
      tie(bottom_layers[l].front(), bottom_layers[l].back());
      tie(top_layers[l].back(), top_layers[l].front());
    }
    const std::vector<int> outline = mesh_boundary_loops(mt).front();
    RelaxResult relaxed = relax_chart(m, uv, outline, periodic, options.relax_options, scaffold);
    if (!relaxed.kept_initial) {
      uv = std::move(relaxed.uv);
      chart.domain += "+relaxed";
    }
  }
  return uv.topRows(ext.real_vertices);
}

UVs map_annulus(const Chart& chart, const Topology& t, const std::vector<std::vector<int>>& loops,
                const ChartOptions& options) {
  // The outer loop's virtual ring on the unit circle, the inner loop and its virtual rings
  // free inside.
  Extension ext(chart.mesh);
  const std::vector<int> outer = ext.add_layers(chart.mesh, t, loops[0], loops[0], true).back();
  ext.add_layers(chart.mesh, t, loops[1], loops[1], true);
  const TriMesh m = ext.mesh();
  return solve(m, build_topology(m), pin_on_circle(m, outer), options, chart.mesh.num_faces())
      .topRows(ext.real_vertices);
}

}  // namespace paragraph::param::detail
