#include "component.h"

#include <algorithm>
#include <functional>
#include <optional>
#include <queue>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <utility>

namespace paragraph::segment_detail {
namespace {

using reeb::LoopTrace;
using reeb::Partition;
using reeb::RegionKind;
using reeb::RegionTrace;

void sort_unique(std::vector<int>& v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
}

// A set of faces or vertices emptied in constant time, for checks repeated per candidate cycle:
// hash sets made afresh for each of the tens of thousands a wireframe's handles go through took
// most of its segmentation.
class MarkSet {
 public:
  explicit MarkSet(int size) : mark_(static_cast<size_t>(size), 0) {}
  void clear() {
    if (++current_ == 0) {  // wrapped: old marks could read as current
      std::fill(mark_.begin(), mark_.end(), 0u);
      current_ = 1;
    }
  }
  bool insert(int i) {
    if (mark_[i] == current_) return false;
    mark_[i] = current_;
    return true;
  }
  bool contains(int i) const { return mark_[i] == current_; }

 private:
  std::vector<unsigned> mark_;
  unsigned current_ = 1;
};

// The faces of every polygon, so that a strip's polygons are read without a pass over its region.
// Polygons are numbered 0.. here whatever ids the caller gave them (any ints).
struct PolygonFaces {
  std::vector<int> polygon;      // face -> its polygon's number
  std::vector<int> first, faces;  // polygon p's faces: faces[first[p] .. first[p + 1])
};

PolygonFaces polygon_faces(const std::vector<int>& polygon_of_face) {
  PolygonFaces index;
  if (polygon_of_face.empty()) return index;
  std::vector<int> ids = polygon_of_face;
  sort_unique(ids);
  index.polygon.reserve(polygon_of_face.size());
  for (int id : polygon_of_face)
    index.polygon.push_back(static_cast<int>(std::lower_bound(ids.begin(), ids.end(), id) - ids.begin()));
  index.first.assign(ids.size() + 1, 0);
  for (int p : index.polygon) ++index.first[p + 1];
  for (size_t p = 0; p < ids.size(); ++p) index.first[p + 1] += index.first[p];
  index.faces.resize(polygon_of_face.size());
  std::vector<int> next(index.first.begin(), index.first.end() - 1);
  for (int f = 0; f < static_cast<int>(index.polygon.size()); ++f) index.faces[next[index.polygon[f]]++] = f;
  return index;
}

int contour_loop_count(const RegionTrace& region) {
  int n = 0;
  for (const auto& loop : region.loops) n += loop.neighbor >= 0;
  return n;
}

// One fan of a region at a vertex where its loops touch: the faces from a boundary half-edge
// leaving that vertex, round it through the region, to the next region boundary; and a face of
// another region across one of its two bounding edges (-1 if both are on the mesh boundary).
struct Fan {
  int vertex = -1;
  std::vector<int> faces;
  int across = -1;
};

// Every fan of region r at every vertex where its loops touch, vertex by vertex in loop order
// and smallest fan first at each. Empty if the region is not pinched.
std::vector<Fan> pinched_fans(const Topology& t, const Partition& part, int r) {
  const RegionTrace& region = part.regions[r];
  std::unordered_map<int, std::vector<int>> leaving;  // vertex -> boundary half-edges leaving it
  std::vector<int> pinches;
  for (const auto& loop : region.loops)
    for (int h : loop.halfedges) {
      auto& hs = leaving[t.tail[h]];
      hs.push_back(h);
      if (hs.size() == 2) pinches.push_back(t.tail[h]);
    }
  std::vector<Fan> fans;
  for (int v : pinches) {
    const size_t first = fans.size();
    for (int h0 : leaving[v]) {
      Fan fan;
      fan.vertex = v;
      if (t.twin[h0] >= 0) fan.across = he_face(t.twin[h0]);
      for (int h = h0;;) {
        fan.faces.push_back(he_face(h));
        const int o = t.twin[he_next(he_next(h))];  // the next face round the vertex
        if (o < 0 || part.region_of_face[he_face(o)] != r) {
          if (fan.across < 0 && o >= 0) fan.across = he_face(o);
          break;
        }
        h = o;
      }
      fans.push_back(std::move(fan));
    }
    std::stable_sort(fans.begin() + first, fans.end(),
                     [](const Fan& x, const Fan& y) { return x.faces.size() < y.faces.size(); });
  }
  return fans;
}

// Per-vertex and per-half-edge scratch for handle_cycle, made once per component: a wireframe's
// region is searched hundreds of times, once for each of its handles.
struct CycleScratch {
  explicit CycleScratch(const Topology& t)
      : hops(t.num_vertices), parent_he(t.num_vertices), depth(t.num_vertices), cost(t.num_vertices),
        cap_of(3 * t.num_faces), reached(t.num_vertices), done(t.num_vertices), has_hops(t.num_vertices),
        boundary(3 * t.num_faces), tree_edge(3 * t.num_faces), dual_edge(3 * t.num_faces), dual_seen(t.num_faces),
        strip_boundary(t.num_vertices), strip_checked(t.num_vertices), in_strip(t.num_faces),
        strip_reached(t.num_faces) {}
  std::vector<int> hops, parent_he, depth;
  std::vector<long long> cost;
  std::vector<int> cap_of;  // boundary half-edge -> loop index, where `boundary` holds it
  std::vector<int> reached_vertices;
  MarkSet reached, done, has_hops, boundary, tree_edge, dual_edge, dual_seen;  // dual_seen: faces
  // For the caller's test of a cycle's strip: the region's boundary vertices, the strip's
  // vertices checked so far, its faces, and the rest of the region reached from outside it.
  MarkSet strip_boundary, strip_checked, in_strip, strip_reached;
};

// A non-separating cycle of the region, as an ordered vertex cycle, empty if none: tree-cotree
// with every boundary loop capped by a virtual face. The primal tree is a shortest-path tree
// in which edges touching the region's boundary are expensive, so the cycle keeps off the
// boundary whenever the handle allows it. On polygons (polygon_of_face not empty) it keeps off
// their diagonals too: those are dearer still in the primal tree, and a face brings the rest of
// its polygon into the dual tree, so no diagonal is left to close the cycle. The strip beside
// such a cycle is whole polygons, which the region's polygons must stay.
std::vector<int> handle_cycle(const Topology& t, const Partition& part, int r, int attempt,
                              const std::vector<int>& polygon_of_face, CycleScratch& s,
                              const std::function<bool(const std::vector<int>&)>& clear) {
  auto diagonal = [&](int h) {
    return !polygon_of_face.empty() && t.twin[h] >= 0 &&
           polygon_of_face[he_face(h)] == polygon_of_face[he_face(t.twin[h])];
  };
  const RegionTrace& region = part.regions[r];
  s.boundary.clear();
  std::vector<int> boundary_vertex;
  s.has_hops.clear();
  for (int li = 0; li < static_cast<int>(region.loops.size()); ++li)
    for (int h : region.loops[li].halfedges) {
      s.boundary.insert(h);
      s.cap_of[h] = li;
      if (s.has_hops.insert(t.tail[h])) boundary_vertex.push_back(t.tail[h]);
    }
  auto in_region = [&](int f) { return part.region_of_face[f] == r; };
  auto edge_in_region = [&](int h) {
    return in_region(he_face(h)) || (t.twin[h] >= 0 && in_region(he_face(t.twin[h])));
  };
  // Hops from the region's boundary, so that the cycle and the strip beside it stay clear of it.
  {
    std::queue<int> q;
    for (int v : boundary_vertex) {
      s.hops[v] = 0;
      q.push(v);
    }
    while (!q.empty()) {
      const int u = q.front();
      q.pop();
      int h = t.vertex_halfedge[u];
      const int start = h;
      do {
        const int v = he_head(t, h);
        if (edge_in_region(h) && s.has_hops.insert(v)) {
          s.hops[v] = s.hops[u] + 1;
          q.push(v);
        }
        h = he_rotate_cw(t, h);
      } while (h >= 0 && h != start);
    }
  }
  auto closeness = [&](int v) {
    const int d = s.has_hops.contains(v) ? s.hops[v] : 1000;
    return d >= 3 ? 0 : 3 - d;
  };
  // The tree grows from the vertex farthest from the boundary (the first such), so that its
  // paths, and the cycles they close, run through the middle of the region.
  int root = t.tail[3 * region.faces.front()], root_hops = -1;
  for (int f : region.faces)
    for (int c = 0; c < 3; ++c) {
      const int v = t.tail[3 * f + c];
      if (s.has_hops.contains(v) && s.hops[v] > root_hops) {
        root = v;
        root_hops = s.hops[v];
      }
    }
  // cost, parent_he and depth hold for the vertices in `reached`.
  s.reached.clear();
  s.done.clear();
  s.reached_vertices.clear();
  using Item = std::pair<long long, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  s.reached.insert(root);
  s.reached_vertices.push_back(root);
  s.cost[root] = 0;
  s.parent_he[root] = -1;
  s.depth[root] = 0;
  heap.push({0, root});
  while (!heap.empty()) {
    const auto [c_u, u] = heap.top();
    heap.pop();
    if (!s.done.insert(u)) continue;
    int h = t.vertex_halfedge[u];
    const int start = h;
    do {
      if (edge_in_region(h)) {
        const int v = he_head(t, h);
        const long long w = 1 + 1000LL * (closeness(u) + closeness(v)) + 1000000LL * diagonal(h);
        if (!s.done.contains(v) && (!s.reached.contains(v) || c_u + w < s.cost[v])) {
          if (s.reached.insert(v)) s.reached_vertices.push_back(v);
          s.cost[v] = c_u + w;
          s.parent_he[v] = h;
          s.depth[v] = s.depth[u] + 1;
          heap.push({c_u + w, v});
        }
      }
      h = he_rotate_cw(t, h);
    } while (h >= 0 && h != start);
  }
  s.tree_edge.clear();
  for (int v : s.reached_vertices)
    if (const int h = s.parent_he[v]; h >= 0) {
      s.tree_edge.insert(h);
      if (t.twin[h] >= 0) s.tree_edge.insert(t.twin[h]);
    }
  // Dual tree over faces and caps, across edges not in the primal tree.
  const int cap_base = t.num_faces;
  s.dual_seen.clear();
  s.dual_edge.clear();
  std::vector<char> cap_seen(region.loops.size(), 0);
  auto seen = [&](int node) {  // marks node seen; false if it was already
    if (node < cap_base) return !s.dual_seen.insert(node);
    return static_cast<bool>(std::exchange(cap_seen[node - cap_base], 1));
  };
  auto was_seen = [&](int node) { return node < cap_base ? s.dual_seen.contains(node) : cap_seen[node - cap_base] != 0; };
  auto add_dual_edge = [&](int h) {
    s.dual_edge.insert(h);
    if (t.twin[h] >= 0) s.dual_edge.insert(t.twin[h]);
  };
  std::queue<int> dq;
  // A node reached brings along, before the search goes on, the rest of its polygon and the cap
  // of every loop it lies on, and a cap every face along its loop not reached yet. So the loops'
  // edges go to the dual tree wherever they can, and the generators are left interior edges:
  // a loop edge left over closes a cycle along the boundary, whose strip is never clear (a
  // genus-1 region of a polygonal double torus with 3 holes had both of its generators there).
  auto reach = [&](int first) {
    std::vector<int> stack{first};
    seen(first);
    auto take = [&](int h, int other) {
      if (s.tree_edge.contains(h) || seen(other)) return;
      add_dual_edge(h);
      stack.push_back(other);
    };
    while (!stack.empty()) {
      const int node = stack.back();
      stack.pop_back();
      dq.push(node);
      if (node >= cap_base) {
        for (int h : region.loops[node - cap_base].halfedges) take(h, he_face(h));
        continue;
      }
      for (int c = 0; c < 3; ++c) {
        const int h = 3 * node + c;
        if (s.boundary.contains(h)) take(h, cap_base + s.cap_of[h]);
        else if (diagonal(h) && in_region(he_face(t.twin[h]))) take(h, he_face(t.twin[h]));
      }
    }
  };
  reach(region.faces.front());
  while (!dq.empty()) {
    const int node = dq.front();
    dq.pop();
    std::vector<int> hs;
    if (node < cap_base) hs = {3 * node, 3 * node + 1, 3 * node + 2};
    else hs = region.loops[node - cap_base].halfedges;
    for (int h : hs) {
      if (s.tree_edge.contains(h)) continue;
      int other;
      if (node >= cap_base) other = he_face(h);
      else if (s.boundary.contains(h)) other = cap_base + s.cap_of[h];
      else other = he_face(t.twin[h]);
      if (was_seen(other)) continue;
      add_dual_edge(h);
      reach(other);
    }
  }
  // Each leftover edge closes a generator. Rank them by closeness to the boundary, then length;
  // a later attempt on the same region takes the next one, since a cut that touched the
  // boundary is merged back.
  std::vector<std::pair<long long, int>> ranked;
  for (int f : region.faces)
    for (int c = 0; c < 3; ++c) {
      const int h = 3 * f + c;
      if (s.tree_edge.contains(h) || s.dual_edge.contains(h) || s.boundary.contains(h)) continue;
      if (t.twin[h] >= 0 && t.twin[h] < h) continue;  // each edge once
      if (!s.reached.contains(t.tail[h]) || !s.reached.contains(he_head(t, h))) continue;
      ranked.push_back({s.cost[t.tail[h]] + s.cost[he_head(t, h)], h});
    }
  if (ranked.empty()) return {};
  std::sort(ranked.begin(), ranked.end());
  auto cycle_of = [&](int h) {
    int u = t.tail[h], v = he_head(t, h);
    std::vector<int> up, vp;
    while (u != v) {
      if (s.depth[u] >= s.depth[v]) {
        up.push_back(u);
        u = t.tail[s.parent_he[u]];
      } else {
        vp.push_back(v);
        v = t.tail[s.parent_he[v]];
      }
    }
    // tail(h) -> ... -> lca -> ... -> head(h); the edge back to tail(h) closes it.
    std::vector<int> cycle(up.begin(), up.end());
    cycle.push_back(u);
    cycle.insert(cycle.end(), vp.rbegin(), vp.rend());
    return cycle;
  };
  // From this attempt's generator on, the first whose cycle is clear; else this attempt's.
  for (size_t k = 0; k < ranked.size(); ++k) {
    std::vector<int> cycle = cycle_of(ranked[(static_cast<size_t>(attempt) + k) % ranked.size()].second);
    if (clear(cycle)) return cycle;
  }
  return cycle_of(ranked[static_cast<size_t>(attempt) % ranked.size()].second);
}

// The strip's faces, and with polygons (an index of them not empty) every face of region r in a
// polygon the strip touches: a strip is whole polygons, as the region's polygons must stay.
// Sorted, each face once.
std::vector<int> whole_polygons(const std::vector<int>& strip, const Partition& part, int r,
                                const PolygonFaces& polygons) {
  std::vector<int> faces = strip;
  if (!polygons.polygon.empty() && !strip.empty()) {
    std::vector<int> touched;
    for (int f : strip) touched.push_back(polygons.polygon[f]);
    sort_unique(touched);
    for (int p : touched)
      for (int i = polygons.first[p]; i < polygons.first[p + 1]; ++i)
        if (part.region_of_face[polygons.faces[i]] == r) faces.push_back(polygons.faces[i]);
  }
  sort_unique(faces);
  return faces;
}

// Faces on the left of a closed vertex path: at each vertex, the fan between the outgoing and
// the incoming path edge on the left side. Together a strip one face wide along the cycle;
// sorted, each face once.
std::vector<int> left_strip(const Topology& t, const std::vector<int>& cycle) {
  auto find_halfedge = [&](int u, int v) {
    int h = t.vertex_halfedge[u];
    const int start = h;
    do {
      if (he_head(t, h) == v) return h;
      h = he_rotate_cw(t, h);
    } while (h >= 0 && h != start);
    return -1;
  };
  std::vector<int> faces;
  const size_t n = cycle.size();
  for (size_t i = 0; i < n; ++i) {
    const int a = cycle[(i + n - 1) % n], b = cycle[i], c = cycle[(i + 1) % n];
    const int out = find_halfedge(b, c), back = find_halfedge(b, a);
    if (out < 0 || back < 0) return {};
    int h = out;
    for (int guard = 0; h >= 0 && h != back && guard < 1000; ++guard) {
      faces.push_back(he_face(h));
      h = he_rotate_ccw(t, h);
    }
    if (h != back) return {};
  }
  sort_unique(faces);
  return faces;
}

}  // namespace

std::vector<double> polygon_values(const TriMesh& mesh, const Eigen::VectorXd& f,
                                   const std::vector<int>& polygon_of_face) {
  const int nf = mesh.num_faces();
  std::vector<double> value(nf);
  for (int i = 0; i < nf; ++i)
    value[i] = (f[mesh.triangles(i, 0)] + f[mesh.triangles(i, 1)] + f[mesh.triangles(i, 2)]) / 3.0;
  if (polygon_of_face.empty()) return value;
  std::unordered_map<int, std::pair<double, int>> sum;
  sum.reserve(nf);
  bool any_polygon = false;
  for (int i = 0; i < nf; ++i) {
    auto& s = sum[polygon_of_face[i]];
    any_polygon |= s.second > 0;
    s.first += value[i];
    s.second += 1;
  }
  if (!any_polygon) return value;
  for (int i = 0; i < nf; ++i) {
    const auto& s = sum[polygon_of_face[i]];
    value[i] = s.first / s.second;
  }
  return value;
}

ComponentResult segment_component(const TriMesh& mesh, const Topology& t,
                                  const std::vector<double>& value,
                                  const std::vector<int>& polygon_of_face,
                                  const std::vector<double>& levels, int max_depth, int genus) {
  ComponentResult out;
  const int nf = mesh.num_faces();
  std::vector<int> group(nf, 0), depth(nf, 0);
  auto band_labels = [&](const std::vector<double>& lv) {
    std::vector<int> out(nf);
    for (int i = 0; i < nf; ++i)
      out[i] = static_cast<int>(std::upper_bound(lv.begin(), lv.end(), value[i]) - lv.begin());
    return out;
  };
  std::vector<int> label = band_labels(levels);
  int next_label = static_cast<int>(levels.size()) + 1;
  int next_group = 1;
  size_t initial_regions = 0;
  Partition part = reeb::merge_corners(t, label, group, value, next_label, &initial_regions);
  out.levels = levels;
  // Bands thinner than the faces break into islands whose corners merge in cascade, down to
  // a graph that says little. Then fewer levels (every 2nd, 4th, ... of the requested ones)
  // give a finer segmentation: keep the one with the most regions.
  if (levels.size() > 1 && part.regions.size() * 4 < initial_regions) {
    for (size_t stride = 2; stride <= levels.size(); stride *= 2) {
      std::vector<double> coarse;
      for (size_t i = stride / 2; i < levels.size(); i += stride) coarse.push_back(levels[i]);
      std::vector<int> coarse_label = band_labels(coarse);
      int coarse_next = static_cast<int>(coarse.size()) + 1;
      Partition coarse_part = reeb::merge_corners(t, coarse_label, group, value, coarse_next);
      if (coarse_part.regions.size() > part.regions.size()) {
        part = std::move(coarse_part);
        label = std::move(coarse_label);
        next_label = coarse_next;
        out.levels = coarse;
      }
    }
    if (out.levels.size() != levels.size()) {
      std::ostringstream note;
      note << "used " << out.levels.size() << " of the " << levels.size()
           << " contour levels: bands thinner than the faces fell apart into islands";
      out.notes.push_back(note.str());
    }
  }

  // Bands that hold a handle (or a closed component no contour crosses) are refined with
  // sub-levels; a handle thinner than that is cut by layers around one of its cycles.
  // Every clear cut takes one handle off and is never merged back, so a region may need as many
  // cuts as the component has handles, plus some for cycles that are not clear. (A fixed budget
  // of 26 left 35 of the 133 handles of CGAL's cheese in one primitive.)
  const int max_cuts = 2 * (max_depth + 8) + std::max(genus, 0);
  const PolygonFaces polygons = polygon_faces(polygon_of_face);
  // Scratch for judging a handle's candidate cycles (one region at a time).
  std::optional<CycleScratch> scratch;  // made at the first handle cut (tens of MB on a large mesh)
  std::vector<char> moved(label.size(), 0);  // faces moved across a pinch vertex
  // What a partition leaves the primitives short of being spheres with holes: handles, closed
  // regions, vertices where loops touch. A cut that is not clear is merged back, and a region
  // whose budget runs out stops where it is, so the last round is not always the best (CGAL's
  // 3torus of 19 vertices ended as one closed genus-3 region after rounds that had left one
  // handle): the best partition seen is kept.
  auto defects = [](const Partition& p) {
    long long d = 0;
    for (const RegionTrace& region : p.regions) d += std::max(region.genus, 0) + (region.loops.empty() ? 1 : 0) + region.pinched;
    return d;
  };
  long long best_defects = defects(part);
  bool at_best = true;  // the current partition is the best seen; best_label is saved from it
  std::vector<int> best_label, best_group;
  size_t best_notes = 0;  // the notes up to it (later ones describe work a restore undoes)
  // Rounds that left no fewer defects than the best seen, in a row. Past kPatience of them the
  // search stops: on every mesh of tests/data and CGAL's the longest such run before a gain was
  // 23 rounds (the cheese), 84-92 on wireframes; a wireframe of 15,360 faces went on for 658
  // rounds after its last gain (4 s of its segmentation's 8.7) until its budget ran out.
  constexpr int kPatience = 128;
  int idle_rounds = 0;
  for (int round = 0; round < 4 * (max_depth + max_cuts) && idle_rounds < kPatience; ++round) {
    if (at_best) {
      best_label = label;
      best_group = group;
      best_notes = out.notes.size();
    }
    bool changed = false;
    std::unordered_set<int> repaired;  // pinch vertices repaired in this round
    // Regions whose faces this round relabeled: the partition no longer describes them.
    std::vector<char> touched(part.regions.size(), 0);
    for (int r = 0; r < static_cast<int>(part.regions.size()); ++r) {
      if (touched[r]) continue;
      const RegionTrace& region = part.regions[r];
      const bool closed = region.loops.empty();
      const int d = depth[region.faces.front()];
      if (region.genus <= 0 && !closed) {
        // A band whose loops touch at a vertex (an edge-path contour through a saddle's
        // neighbourhood on a coarse mesh) is no disk with holes once glued back. A fan of it
        // there (the smallest that can go) moves to the region across it, which leaves that
        // vertex one fan on either side. A face moves once between refinements; when no fan
        // can move, the band gets sub-levels.
        if (region.pinched == 0) continue;
        bool done = false;
        for (const Fan& candidate : pinched_fans(t, part, r)) {
          // One move per vertex and round (the region across is pinched there too, and moving
          // its fan back would only swap the two), into a region this round left alone.
          if (candidate.across < 0 || repaired.count(candidate.vertex)) continue;
          const int target = part.region_of_face[candidate.across];
          if (touched[target]) continue;
          // Whole polygons only, as for a handle's strip.
          const std::vector<int> fan = whole_polygons(candidate.faces, part, r, polygons);
          if (std::any_of(fan.begin(), fan.end(), [&](int f) { return moved[f] != 0; })) continue;
          for (int f : fan) {
            label[f] = label[candidate.across];
            group[f] = group[candidate.across];
            depth[f] = depth[candidate.across];
            moved[f] = 1;
          }
          repaired.insert(candidate.vertex);
          touched[r] = touched[target] = 1;
          std::ostringstream note;
          note << "moved " << fan.size() << " face(s) across a vertex where the loops of a band region of "
               << region.faces.size() << " faces touch";
          out.notes.push_back(note.str());
          changed = done = true;
          break;
        }
        if (done) continue;
        if (d >= max_depth) continue;  // no sub-levels left: only a handle is ever cut
      }
      if (d >= max_depth + max_cuts) continue;
      const int g = next_group++;
      std::ostringstream note;
      if (d < max_depth) {
        double lo = value[region.faces.front()], hi = lo;
        for (int f : region.faces) {
          lo = std::min(lo, value[f]);
          hi = std::max(hi, value[f]);
        }
        const int bands = 2 << d;
        for (int f : region.faces) {
          const int b = hi > lo ? std::min(bands - 1, static_cast<int>((value[f] - lo) / (hi - lo) * bands)) : 0;
          label[f] = next_label + b;
          moved[f] = 0;  // sub-levels put moved faces back in their bands: they may move again
        }
        next_label += bands;
        note << "refined a band region of " << region.faces.size() << " faces (genus " << region.genus
             << ", " << region.loops.size() << " loops) with " << bands << " sub-levels";
      } else {
        // Cut the handle open along one of its cycles: a strip of faces on one side of it
        // becomes its own region (a cylinder around the cut).
        // The strip must keep clear of the region's boundary (no vertex on it). A strip that
        // touches the boundary leaves a loop beside more than one region, and merge_corners
        // then joins it to a neighbour: at best this cut is undone, and when the neighbour is
        // the strip of an earlier cut (whose loops this cut redraws), that cut unravels too, in
        // cascade (CGAL's helmet went genus 3 -> 2 -> 1 and back to 3 again and again, and
        // kept two handles in a primitive).
        if (!scratch) scratch.emplace(t);
        MarkSet &boundary_vertices = scratch->strip_boundary, &checked = scratch->strip_checked,
                &in_strip = scratch->in_strip, &reached = scratch->strip_reached;
        boundary_vertices.clear();
        for (const auto& loop : region.loops)
          for (int h : loop.halfedges) boundary_vertices.insert(t.tail[h]);
        // Nor may it pinch: around each of its vertices its faces must be one fan (or all of
        // the star), else a loop of it is two loops on the other side, which merge_corners
        // takes for a dirty loop as well (a strip whose far side touches itself at a vertex,
        // on CGAL's turbine).
        auto clear = [&](const std::vector<int>& cycle) {
          // Every vertex of the cycle is a corner of its strip: a cycle through the boundary is
          // refused before its strip is made (most candidates on a wireframe's thin struts).
          if (std::any_of(cycle.begin(), cycle.end(), [&](int v) { return boundary_vertices.contains(v); })) return false;
          const std::vector<int> faces = whole_polygons(left_strip(t, cycle), part, r, polygons);
          if (faces.empty()) return false;
          in_strip.clear();
          for (int f : faces) in_strip.insert(f);
          checked.clear();
          for (int f : faces)
            for (int c = 0; c < 3; ++c) {
              const int v = t.tail[3 * f + c];
              if (boundary_vertices.contains(v)) return false;
              if (!checked.insert(v)) continue;
              // An interior vertex (off the region's boundary): its star is one closed fan.
              int changes = 0;
              const int start = t.vertex_halfedge[v];
              int h = start;
              do {
                const int next = he_rotate_cw(t, h);
                if (next < 0) return false;
                changes += in_strip.contains(he_face(h)) != in_strip.contains(he_face(next));
                h = next;
              } while (h != start);
              if (changes > 2) return false;
            }
          // Nor may it cut the rest of the region apart (a strip whose far side comes back near
          // itself can enclose a few faces: an island merge_corners would merge, on OpenSCAD's
          // tardis).
          const auto seed = std::find_if(region.faces.begin(), region.faces.end(), [&](int f) { return !in_strip.contains(f); });
          if (seed == region.faces.end()) return false;
          reached.clear();
          reached.insert(*seed);
          size_t reached_count = 1;
          flood_faces(t, *seed, [&](int g) {
            const bool enter = part.region_of_face[g] == r && !in_strip.contains(g) && reached.insert(g);
            reached_count += enter;
            return enter;
          });
          return reached_count + faces.size() == region.faces.size();
        };
        const std::vector<int> cycle = closed && region.genus == 0 ? std::vector<int>{} : handle_cycle(t, part, r, d - max_depth, polygon_of_face, *scratch, clear);
        std::vector<int> strip = cycle.empty() ? std::vector<int>{} : left_strip(t, cycle);
        if (strip.empty()) {
          // No handle cycle (a closed sphere too small to refine): split off one face's star.
          const int f0 = region.faces[(static_cast<size_t>(d) * 7919u) % region.faces.size()];
          strip = {f0};
        }
        const int rest_label = next_label++, strip_label = next_label++;
        for (int f : region.faces) label[f] = rest_label;
        // Whole polygons only: the rest of a polygon the strip touches joins the strip.
        for (int f : whole_polygons(strip, part, r, polygons))
          if (part.region_of_face[f] == r) label[f] = strip_label;
        note << "cut a handle thinner than a band (region of " << region.faces.size()
             << " faces, genus " << region.genus << ") along a cycle of " << cycle.size() << " vertices";
        // Its neighbours wait for the next round: a neighbour cut or refined in this round too
        // would be judged clear against loops this cut is redrawing (a double torus with 3
        // holes along (0.958, -0.200, 0.024) had both of its genus-1 halves cut at once, round
        // after round, and both cuts merged back).
        for (const auto& loop : region.loops)
          for (int h : loop.halfedges)
            if (t.twin[h] >= 0) touched[part.region_of_face[he_face(t.twin[h])]] = 1;
      }
      for (int f : region.faces) {
        group[f] = g;
        depth[f] = d + 1;
      }
      touched[r] = 1;
      out.notes.push_back(note.str());
      changed = true;
    }
    if (!changed) break;
    part = reeb::merge_corners(t, label, group, value, next_label);
    const long long now = defects(part);
    at_best = now <= best_defects;
    idle_rounds = now < best_defects ? 0 : idle_rounds + 1;
    best_defects = std::min(best_defects, now);
  }
  if (const long long last = defects(part); last > best_defects) {
    label = std::move(best_label);
    group = std::move(best_group);
    part = reeb::merge_corners(t, label, group, value, next_label);
    out.notes.resize(best_notes);
    std::ostringstream note;
    note << "kept an earlier partition: " << defects(part)
         << " handle(s), closed region(s) or pinch(es) left in its regions against " << last << " at the end";
    out.notes.push_back(note.str());
  }

  // Extended Reeb graph: critical regions are nodes, chains of regular regions are arcs.
  const int nr = static_cast<int>(part.regions.size());
  auto& reeb = out.reeb;
  reeb.regions.resize(nr);
  std::vector<RegionKind> kind(nr);
  std::vector<int> node_of_region(nr, -1);
  for (int r = 0; r < nr; ++r) {
    const RegionTrace& src = part.regions[r];
    kind[r] = reeb::classify_region(src);
    auto& region = reeb.regions[r];
    region.faces = src.faces;
    region.genus = src.genus;
    region.kind = kind[r];
    region.f_min = region.f_max = value[src.faces.front()];
    for (int f : src.faces) {
      region.f_min = std::min(region.f_min, value[f]);
      region.f_max = std::max(region.f_max, value[f]);
    }
    for (const auto& loop : src.loops)
      region.loops.push_back({reeb::loop_vertices(t, loop), reeb::loop_side(loop), loop.neighbor});
    if (kind[r] != RegionKind::Regular) {
      node_of_region[r] = static_cast<int>(reeb.nodes.size());
      reeb.nodes.push_back({r, kind[r]});
    }
  }
  std::vector<std::vector<char>> loop_used(nr);
  for (int r = 0; r < nr; ++r) loop_used[r].assign(part.regions[r].loops.size(), 0);
  std::vector<char> in_chain(nr, 0);
  auto walk_from = [&](int r, int li) {
    reeb::ReebArc arc;
    arc.node_a = node_of_region[r];
    loop_used[r][li] = 1;
    int cur = part.regions[r].loops[li].neighbor;
    int cur_loop = part.regions[r].loops[li].neighbor_loop;
    loop_used[cur][cur_loop] = 1;
    while (node_of_region[cur] < 0) {
      arc.regions.push_back(cur);
      in_chain[cur] = 1;
      const auto& loops = part.regions[cur].loops;
      const int other = cur_loop == 0 ? 1 : 0;
      loop_used[cur][other] = 1;
      const int next = loops[other].neighbor, next_loop = loops[other].neighbor_loop;
      loop_used[next][next_loop] = 1;
      cur = next;
      cur_loop = next_loop;
    }
    arc.node_b = node_of_region[cur];
    reeb.arcs.push_back(std::move(arc));
  };
  for (size_t n = 0; n < reeb.nodes.size(); ++n) {
    const int r = reeb.nodes[n].region;
    for (int li = 0; li < static_cast<int>(part.regions[r].loops.size()); ++li)
      if (!loop_used[r][li] && part.regions[r].loops[li].neighbor >= 0) walk_from(r, li);
  }
  // A ring of regular regions with no critical area: one of them stands in as a node.
  for (int r = 0; r < nr; ++r) {
    if (in_chain[r] || node_of_region[r] >= 0) continue;
    node_of_region[r] = static_cast<int>(reeb.nodes.size());
    reeb.nodes.push_back({r, kind[r]});
    walk_from(r, 0);
  }
  reeb.cycles = static_cast<int>(reeb.arcs.size()) - static_cast<int>(reeb.nodes.size()) + 1;

  // Primitives (paper, Section 2.2).
  std::vector<int> prim_of_region(nr, -1);
  int count = 0;
  auto terminal = [&](int r) { return contour_loop_count(part.regions[r]) == 1; };
  auto mesh_loops = [&](int r) {
    int m = 0;
    for (const auto& loop : part.regions[r].loops) m += loop.neighbor == -1;
    return m;
  };
  for (const auto& arc : reeb.arcs) {
    const int a = reeb.nodes[arc.node_a].region, b = reeb.nodes[arc.node_b].region;
    const bool ta = terminal(a) && a != b, tb = terminal(b) && a != b;
    if (ta && tb) {
      if (mesh_loops(a) + mesh_loops(b) > 0) {
        const int p = count++;
        prim_of_region[a] = prim_of_region[b] = p;
        for (int r : arc.regions) prim_of_region[r] = p;
      } else {
        // Both ends are terminal (a sphere under height): split the arc so that both become
        // cones instead of one closed primitive.
        const int p = count++, q = count++;
        const size_t mid = arc.regions.size() / 2;
        prim_of_region[a] = p;
        prim_of_region[b] = q;
        for (size_t i = 0; i < arc.regions.size(); ++i) prim_of_region[arc.regions[i]] = i < mid ? p : q;
      }
    } else if (ta || tb) {
      const int p = count++;
      prim_of_region[ta ? a : b] = p;
      for (int r : arc.regions) prim_of_region[r] = p;
    } else if (!arc.regions.empty()) {
      const int p = count++;
      for (int r : arc.regions) prim_of_region[r] = p;
    }
  }
  for (int r = 0; r < nr; ++r)
    if (prim_of_region[r] < 0) prim_of_region[r] = count++;
  out.primitive_count = count;
  out.primitive_of_face.assign(nf, -1);
  for (int r = 0; r < nr; ++r)
    for (int f : part.regions[r].faces) out.primitive_of_face[f] = prim_of_region[r];
  return out;
}

}  // namespace paragraph::segment_detail
