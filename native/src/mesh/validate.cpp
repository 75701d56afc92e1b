#include "paragraph/mesh/validate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/mesh/triangulate.h"
#include "paragraph/parallel.h"
#include "paragraph/union_find.h"

namespace paragraph {
namespace {

constexpr size_t kShown = 5;

// "<what>: <n> <noun>(s) (first: a, b, c) <detail>", with at most kShown items listed.
[[noreturn]] void reject(const std::string& what, size_t count, std::string noun,
                         const std::vector<std::string>& first, const std::string& detail) {
  std::ostringstream msg;
  if (count != 1) noun = noun == "vertex" ? "vertices" : noun + "s";
  msg << what << ": " << count << ' ' << noun << " (first: ";
  for (size_t i = 0; i < first.size() && i < kShown; ++i) msg << (i ? ", " : "") << first[i];
  msg << ')';
  if (!detail.empty()) msg << ' ' << detail;
  throw InvalidInputError(msg.str());
}

// "(x, y, z)" of vertex v: where a file without shared vertices (STL, whose corners the reader
// welds) lets the user find it.
std::string position_of(const Positions& P, long long v) {
  std::ostringstream out;
  out.precision(9);
  out << '(' << P(v, 0) << ", " << P(v, 1) << ", " << P(v, 2) << ')';
  return out.str();
}

// Collects up to kShown example descriptions while counting every occurrence.
struct Findings {
  size_t count = 0;
  std::vector<std::string> first;
  void add(const std::string& item) {
    if (first.size() < kShown) first.push_back(item);
    ++count;
  }
  void add(long long index) {
    if (count == 0) first_index = index;
    if (first.size() < kShown) first.push_back(std::to_string(index));
    ++count;
  }
  long long first_index = -1;  // the first index added as a number
  bool any() const { return count > 0; }
};

}  // namespace

ValidMesh validate_mesh(const TriMesh& input, const ValidationOptions& options) {
  const int nv = input.num_vertices();
  const int nf = input.num_faces();
  const auto& T = input.triangles;
  const auto& P = input.positions;

  // 1. Sizes.
  if (nf == 0) throw InvalidInputError("empty mesh: 0 faces (" + std::to_string(nv) + " vertices)");
  if (input.polygon_ids.size() != 0 && input.polygon_ids.size() != nf) {
    throw InvalidInputError("polygon_ids has " + std::to_string(input.polygon_ids.size()) +
                            " entries for " + std::to_string(nf) + " faces (expected " +
                            std::to_string(nf) + " or none)");
  }

  // A face is named by its index, and by its polygon where that differs (a Blender mesh's
  // triangles are not its polygons).
  auto face_name = [&](int f) {
    const int p = input.polygon_of(f);
    return p == f ? std::to_string(f) : std::to_string(f) + " (polygon " + std::to_string(p) + ")";
  };

  // 2. Index range.
  {
    Findings bad;
    for (int f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) {
        const int v = T(f, c);
        if (v < 0 || v >= nv)
          bad.add("face " + face_name(f) + " corner " + std::to_string(c) + " = " + std::to_string(v));
      }
    if (bad.any())
      reject("out-of-range vertex index", bad.count, "corner", bad.first,
             "outside [0, " + std::to_string(nv) + ")");
  }

  // 3. Coordinates of referenced vertices.
  std::vector<char> referenced(static_cast<size_t>(nv), 0);
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) referenced[T(f, c)] = 1;
  int unreferenced = 0;
  {
    Findings bad;
    for (int v = 0; v < nv; ++v) {
      if (!referenced[v]) {
        ++unreferenced;
        continue;
      }
      if (!std::isfinite(P(v, 0)) || !std::isfinite(P(v, 1)) || !std::isfinite(P(v, 2))) bad.add(v);
    }
    if (bad.any()) reject("non-finite coordinates (NaN or inf)", bad.count, "vertex", bad.first, "");
  }

  // 4. Faces repeating a vertex.
  {
    Findings bad;
    for (int f = 0; f < nf; ++f)
      if (T(f, 0) == T(f, 1) || T(f, 1) == T(f, 2) || T(f, 2) == T(f, 0)) bad.add(face_name(f));
    if (bad.any()) reject("face repeating a vertex", bad.count, "face", bad.first, "");
  }

  // 5. Zero-area faces and 6. undirected edges, independent of each other: one on each core,
  // reported in this order.
  Findings degenerate;
  auto find_degenerate = [&]() {
    for (int f = 0; f < nf; ++f)
      if (is_flat_triangle(P, T(f, 0), T(f, 1), T(f, 2), options.degenerate_tolerance)) degenerate.add(face_name(f));
  };

  // Half-edge h = 3f + c runs from t[h] to t[next(h)]. Bucket half-edges by tail (counting
  // sort, heads stored beside them so scans stay contiguous), then count the half-edges on each
  // undirected edge: mate[h] is the other one when there are exactly two.
  const int nh = 3 * nf;
  const int* t = T.data();  // row-major: corner c of face f is t[3f + c]
  auto head_of = [&](int h) { return t[h - h % 3 + (h % 3 + 1) % 3]; };
  std::vector<int> mate(static_cast<size_t>(nh), -1);
  std::vector<std::pair<int, int>> bad_edges;
  std::vector<int> start(static_cast<size_t>(nv) + 1, 0);
  std::vector<std::pair<int, int>> by_tail(static_cast<size_t>(nh));  // (head, half-edge)
  auto bucket_edges = [&]() {
    for (int h = 0; h < nh; ++h) ++start[static_cast<size_t>(t[h]) + 1];
    for (int v = 0; v < nv; ++v) start[v + 1] += start[v];
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int h = 0; h < nh; ++h) by_tail[fill[t[h]]++] = {head_of(h), h};
  };
  run_both(find_degenerate, bucket_edges);
  // Each half-edge finds its mate on its own: the half-edges in halves, one on each core.
  std::vector<std::pair<int, int>> bad_in_half[2];
  for_each_in_halves(0, nh, [&](int h, int half) {
    const int u = t[h], v = head_of(h);
    int count = 0, other = -1;
    for (int k = start[u]; k < start[u + 1]; ++k)
      if (by_tail[k].first == v && by_tail[k].second != h) ++count, other = by_tail[k].second;
    for (int k = start[v]; k < start[v + 1]; ++k)
      if (by_tail[k].first == u) ++count, other = by_tail[k].second;
    if (count == 1) mate[h] = other;
    else if (count > 1) bad_in_half[half].emplace_back(std::min(u, v), std::max(u, v));
  });
  for (const auto& bad : bad_in_half) bad_edges.insert(bad_edges.end(), bad.begin(), bad.end());
  if (degenerate.any())
    reject("degenerate face", degenerate.count, "face", degenerate.first,
           "with zero area (collinear or coincident corners)");
  if (!bad_edges.empty()) {
    // A repeated face is the more basic defect; look for one before blaming the edges.
    std::vector<std::array<int, 3>> sorted(static_cast<size_t>(nf));
    std::vector<int> order(static_cast<size_t>(nf));
    for (int f = 0; f < nf; ++f) {
      sorted[f] = {t[3 * f], t[3 * f + 1], t[3 * f + 2]};
      std::sort(sorted[f].begin(), sorted[f].end());
      order[f] = f;
    }
    std::sort(order.begin(), order.end(), [&](int x, int y) {
      return sorted[x] < sorted[y] || (sorted[x] == sorted[y] && x < y);
    });
    std::vector<int> repeated;
    for (int i = 1; i < nf; ++i)
      if (sorted[order[i]] == sorted[order[i - 1]]) repeated.push_back(order[i]);
    if (!repeated.empty()) {
      std::sort(repeated.begin(), repeated.end());
      Findings bad;
      for (int f : repeated) bad.add(face_name(f));
      reject("repeated face", bad.count, "face", bad.first, "with the same vertices as an earlier face");
    }
    std::sort(bad_edges.begin(), bad_edges.end());
    bad_edges.erase(std::unique(bad_edges.begin(), bad_edges.end()), bad_edges.end());
    Findings bad;
    for (const auto& [a, c] : bad_edges) bad.add("(" + std::to_string(a) + ", " + std::to_string(c) + ")");
    reject("non-manifold edge", bad.count, "edge", bad.first,
           "shared by more than two faces; the first from " + position_of(P, bad_edges.front().first) + " to " +
               position_of(P, bad_edges.front().second));
  }

  // 7. Repeated faces on manifold edges: two faces with the same vertex set then share all three
  // edges with each other.
  {
    Findings bad;
    for (int f = 0; f < nf; ++f) {
      const int a = mate[3 * f], b = mate[3 * f + 1], c = mate[3 * f + 2];
      if (a >= 0 && b >= 0 && c >= 0 && a / 3 == b / 3 && b / 3 == c / 3 && a / 3 < f) bad.add(face_name(f));
    }
    if (bad.any()) reject("repeated face", bad.count, "face", bad.first, "with the same vertices as an earlier face");
  }

  // 8. Non-manifold vertices and 9. orientation read the pairing only: one on each core,
  // reported in this order.
  // 8: a vertex is pinched where the fan walked from one of its corners (corner k = 3f + c sits
  // at vertex T(f, c)) misses some of them. Each corner has two edges at its vertex; the walk
  // leaves a corner by the edge it did not come in by, to the mate's corner at the vertex, in
  // one direction until it closes or ends at a border, then in the other. No orientation is
  // assumed: that is checked next. (A search over all corners at once, marking them seen, took
  // twice as long on the 590k-face torus.)
  Findings pinched;
  auto find_pinched = [&]() {
    // The corner of the face of half-edge o that sits at vertex v (v is o's tail or head).
    auto corner_at = [&](int o, int v) { return t[o] == v ? o : o - o % 3 + (o % 3 + 1) % 3; };
    // The corners reached from corner k0 leaving by its edge `first` (one of its two at v).
    auto walk = [&](int k0, int first, int v, int limit) {
      int reached = 0, k = k0, leave = first;
      while (reached < limit) {
        const int o = mate[leave];
        if (o < 0) return std::make_pair(reached, false);
        k = corner_at(o, v);
        if (k == k0) return std::make_pair(reached, true);
        ++reached;
        const int f = k / 3, c = k % 3, out = 3 * f + c, in = 3 * f + (c + 2) % 3;
        leave = o == out ? in : out;
      }
      return std::make_pair(reached, true);
    };
    for (int v = 0; v < nv; ++v) {
      const int corners = start[v + 1] - start[v];
      if (corners == 0) continue;
      const int k0 = by_tail[start[v]].second;  // half-edge out of v: v's corner of its face
      const int f = k0 / 3, c = k0 % 3;
      const auto [ahead, closed] = walk(k0, 3 * f + c, v, corners);
      const int fan = 1 + ahead + (closed ? 0 : walk(k0, 3 * f + (c + 2) % 3, v, corners).first);
      if (fan < corners) pinched.add(v);
    }
  };

  // 9: propagate a flip bit over each component; two faces across an edge agree when they
  // traverse it in opposite directions.
  // Components are numbered in the order of their lowest face, as face_components does.
  std::vector<signed char> flip(static_cast<size_t>(nf), -1);
  std::vector<int> component_of_face(static_cast<size_t>(nf), -1);
  int reoriented = 0;
  int components = 0;
  Findings non_orientable;
  auto orient = [&]() {
    // Most meshes come consistently oriented: then nothing flips, and the components are the
    // sets of faces joined across edges, found in index order (a traversal from each seed jumps
    // about memory: on the 590k-face torus 75 -> 15 ms).
    bool consistent = true;
    for (int h = 0; h < nh && consistent; ++h) consistent = mate[h] < 0 || t[mate[h]] != t[h];
    if (consistent) {
      UnionFind joined(nf);
      for (int h = 0; h < nh; ++h)
        if (mate[h] > h) joined.unite(h / 3, mate[h] / 3);
      std::fill(flip.begin(), flip.end(), 0);
      components = joined.number_sets(component_of_face);
      return;
    }
    std::vector<int> stack, members;
    for (int seed = 0; seed < nf; ++seed) {
      if (flip[seed] >= 0) continue;
      flip[seed] = 0;
      component_of_face[seed] = components;
      ++components;
      stack.assign(1, seed);
      members.clear();
      bool orientable = true;
      while (!stack.empty()) {
        const int f = stack.back();
        stack.pop_back();
        members.push_back(f);
        for (int c = 0; c < 3; ++c) {
          const int h = 3 * f + c, o = mate[h];
          if (o < 0) continue;
          const int g = o / 3;
          const signed char want = static_cast<signed char>(flip[f] ^ (t[o] == t[h] ? 1 : 0));
          if (flip[g] < 0) {
            flip[g] = want;
            component_of_face[g] = components - 1;
            stack.push_back(g);
          } else if (flip[g] != want) {
            orientable = false;
          }
        }
      }
      if (!orientable) {
        non_orientable.add(seed);
        continue;
      }
      // Keep the majority orientation (ties keep the seed's).
      size_t flipped = 0;
      for (int f : members) flipped += flip[f];
      if (2 * flipped > members.size())
        for (int f : members) flip[f] = static_cast<signed char>(1 - flip[f]);
    }
  };
  run_both(find_pinched, orient);
  if (pinched.any())
    reject("non-manifold vertex", pinched.count, "vertex", pinched.first,
           "where separate fans of faces meet; the first at " + position_of(P, pinched.first_index));
  if (non_orientable.any())
    reject("non-orientable component", non_orientable.count, "component", non_orientable.first,
           "(listed by their lowest face index)");

  ValidMesh out;
  out.mesh = input;
  for (int f = 0; f < nf; ++f)
    if (flip[f]) {
      std::swap(out.mesh.triangles(f, 1), out.mesh.triangles(f, 2));
      ++reoriented;
    }
  // The Topology of the reoriented mesh, from the edge pairing found above; the same result as
  // build_topology(out.mesh) without matching the half-edges a second time. Flipping face f turns
  // its half-edges (a>b, b>c, c>a) into (a>c, c>b, b>a): old corner c maps to new corner 2 - c.
  Topology& topo = out.topology;
  topo.num_vertices = nv;
  topo.num_faces = nf;
  const int* nt = out.mesh.triangles.data();
  topo.tail.assign(nt, nt + nh);
  topo.twin.assign(static_cast<size_t>(nh), -1);
  auto renumber = [&](int h) { return flip[h / 3] ? h - h % 3 + (2 - h % 3) : h; };
  for_each_in_halves(0, nh, [&](int h, int) {  // renumber(h) stays in h's face: halves apart
    if (mate[h] >= 0) topo.twin[renumber(h)] = renumber(mate[h]);
  });
  topo.vertex_halfedge.assign(static_cast<size_t>(nv), -1);
  for (int h = 0; h < nh; ++h) {  // the same choice as build_topology
    const int v = topo.tail[h];
    if (topo.vertex_halfedge[v] < 0 || topo.twin[he_prev(h)] < 0) topo.vertex_halfedge[v] = h;
  }
  out.components.component_of_face = std::move(component_of_face);
  out.components.count = components;
  out.report.reoriented_faces = reoriented;
  out.report.unreferenced_vertices = unreferenced;
  out.report.components = components;
  out.report.boundary_loops = static_cast<int>(mesh_boundary_loops(out.topology).size());
  return out;
}

}  // namespace paragraph
