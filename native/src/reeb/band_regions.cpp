#include "paragraph/reeb/band_regions.h"

#include <algorithm>
#include <map>

#include "paragraph/union_find.h"

namespace paragraph::reeb {

Partition partition_faces(const Topology& t, const std::vector<int>& label,
                          const std::vector<double>& face_value) {
  Partition p;
  const int nf = t.num_faces;
  // Regions are the sets of faces joined across edges to faces of their label, numbered in the
  // order of their lowest face: joined in index order, not by a traversal from each seed, which
  // jumps about memory (twice as slow on the 590k-face torus).
  UnionFind joined(nf);
  for (int h = 0; h < 3 * nf; ++h) {
    const int o = t.twin[h];
    if (o > h && label[he_face(o)] == label[he_face(h)]) joined.unite(he_face(h), he_face(o));
  }
  p.regions.resize(joined.number_sets(p.region_of_face));
  std::vector<int> region_size(p.regions.size(), 0);
  for (int f = 0; f < nf; ++f) ++region_size[p.region_of_face[f]];
  // Each region's faces in increasing order, as one pass over the faces lists them.
  for (size_t r = 0; r < p.regions.size(); ++r) p.regions[r].faces.reserve(region_size[r]);
  for (int f = 0; f < nf; ++f) p.regions[p.region_of_face[f]].faces.push_back(f);

  const auto& rof = p.region_of_face;
  auto is_region_boundary = [&](int h) {
    const int o = t.twin[h];
    return o < 0 || rof[he_face(o)] != rof[he_face(h)];
  };

  // Trace loops. loop_of_halfedge records which loop of its region each boundary half-edge is
  // in, to pair each loop with its twin on the other side.
  std::vector<int> loop_of_halfedge(3 * nf, -1);
  for (int r = 0; r < static_cast<int>(p.regions.size()); ++r) {
    auto& region = p.regions[r];
    for (int f : region.faces) {
      for (int c = 0; c < 3; ++c) {
        const int h0 = 3 * f + c;
        if (loop_of_halfedge[h0] >= 0 || !is_region_boundary(h0)) continue;
        LoopTrace loop;
        const int id = static_cast<int>(region.loops.size());
        int h = h0;
        do {
          loop_of_halfedge[h] = id;
          loop.halfedges.push_back(h);
          // Turn around the head through this region's faces until the next boundary edge:
          // staying inside one fan splits pinched vertices.
          int n = he_next(h);
          while (!is_region_boundary(n)) n = he_next(t.twin[n]);
          h = n;
        } while (h != h0);
        region.loops.push_back(std::move(loop));
      }
    }
  }

  // Neighbors, twins, orientation jump, genus.
  std::vector<int> vertex_mark(t.num_vertices, -1), boundary_mark(t.num_vertices, -1);
  for (int r = 0; r < static_cast<int>(p.regions.size()); ++r) {
    auto& region = p.regions[r];
    int boundary_halfedges = 0;
    for (int li = 0; li < static_cast<int>(region.loops.size()); ++li) {
      auto& loop = region.loops[li];
      int neighbor = -3;
      int neighbor_loop = -3;
      bool twin_consistent = true;
      for (int h : loop.halfedges) {
        const int o = t.twin[h];
        const int nb = o < 0 ? -1 : rof[he_face(o)];
        if (neighbor == -3) neighbor = nb;
        else if (neighbor != nb) neighbor = -2;
        if (o >= 0) {
          loop.f_jump += face_value[he_face(o)] - face_value[he_face(h)];
          const int ol = loop_of_halfedge[o];
          if (neighbor_loop == -3) neighbor_loop = ol;
          else if (neighbor_loop != ol) twin_consistent = false;
        }
      }
      loop.neighbor = neighbor;
      if (neighbor >= 0 && twin_consistent &&
          p.regions[neighbor].loops.size() > static_cast<size_t>(neighbor_loop) &&
          p.regions[neighbor].loops[neighbor_loop].halfedges.size() == loop.halfedges.size()) {
        loop.neighbor_loop = neighbor_loop;
      } else {
        loop.neighbor_loop = -1;
      }
      if (neighbor == -2 || (neighbor >= 0 && loop.neighbor_loop < 0)) p.dirty_loops.emplace_back(r, li);
      boundary_halfedges += static_cast<int>(loop.halfedges.size());
    }
    int vertices = 0, boundary_vertices = 0;
    for (int f : region.faces)
      for (int c = 0; c < 3; ++c) {
        const int v = t.tail[3 * f + c];
        if (vertex_mark[v] != r) {
          vertex_mark[v] = r;
          ++vertices;
        }
      }
    for (const auto& loop : region.loops)
      for (int h : loop.halfedges) {
        const int v = t.tail[h];
        if (boundary_mark[v] != r) {
          boundary_mark[v] = r;
          ++boundary_vertices;
        }
      }
    const int nf_r = static_cast<int>(region.faces.size());
    // Vertices of the fan-split surface: interior vertices once, boundary ones once per fan
    // (each fan starts exactly one boundary half-edge).
    const int split_vertices = (vertices - boundary_vertices) + boundary_halfedges;
    const int edges = (3 * nf_r + boundary_halfedges) / 2;
    region.euler = split_vertices - edges + nf_r;
    region.genus = (2 - region.euler - static_cast<int>(region.loops.size())) / 2;
    region.pinched = boundary_halfedges - boundary_vertices;
  }
  return p;
}

Partition merge_corners(const Topology& t, std::vector<int>& label,
                        const std::vector<int>& group, const std::vector<double>& face_value,
                        int& next_label, size_t* first_regions) {
  for (bool first = true;; first = false) {
    Partition p = partition_faces(t, label, face_value);
    if (first && first_regions) *first_regions = p.regions.size();
    if (p.dirty_loops.empty()) return p;
    const int nr = static_cast<int>(p.regions.size());
    UnionFind uf(nr);
    for (auto [r, li] : p.dirty_loops) {
      const auto& loop = p.regions[r].loops[li];
      const int my_group = group[p.regions[r].faces.front()];
      std::map<int, int> shared;  // neighbor region -> edges on this loop
      for (int h : loop.halfedges) {
        const int o = t.twin[h];
        if (o >= 0) ++shared[p.region_of_face[he_face(o)]];
      }
      int best = -1, best_count = 0;
      bool best_same_group = false;
      for (auto [nb, count] : shared) {
        const bool same = group[p.regions[nb].faces.front()] == my_group;
        if (best < 0 || (same && !best_same_group) ||
            (same == best_same_group && count < best_count)) {
          best = nb;
          best_count = count;
          best_same_group = same;
        }
      }
      if (best >= 0) uf.unite(r, best);
    }
    std::vector<int> label_of_root(nr, -1);
    for (int r = 0; r < nr; ++r) {
      const int root = uf.find(r);
      if (root == r) continue;
      if (label_of_root[root] < 0) label_of_root[root] = next_label++;
    }
    for (int r = 0; r < nr; ++r) {
      const int root = uf.find(r);
      if (label_of_root[root] < 0) continue;
      for (int f : p.regions[r].faces) label[f] = label_of_root[root];
    }
  }
}

LoopSide loop_side(const LoopTrace& loop) {
  if (loop.neighbor == -1) return LoopSide::MeshBoundary;
  return loop.f_jump < 0 ? LoopSide::Lower : LoopSide::Upper;
}

RegionKind classify_region(const RegionTrace& region) {
  int contours = 0, lower = 0, upper = 0, mesh = 0;
  for (const auto& loop : region.loops) {
    switch (loop_side(loop)) {
      case LoopSide::MeshBoundary: ++mesh; break;
      case LoopSide::Lower: ++lower; ++contours; break;
      case LoopSide::Upper: ++upper; ++contours; break;
    }
  }
  if (contours == 0) return RegionKind::Whole;
  if (region.genus > 0 || contours >= 3) return RegionKind::Saddle;
  if (mesh > 0) return RegionKind::Boundary;
  if (contours == 1) return upper == 1 ? RegionKind::Minimum : RegionKind::Maximum;
  if (lower == 1 && upper == 1) return RegionKind::Regular;
  return lower == 2 ? RegionKind::DegenerateMaximum : RegionKind::DegenerateMinimum;
}

std::vector<int> loop_vertices(const Topology& t, const LoopTrace& loop) {
  std::vector<int> out;
  out.reserve(loop.halfedges.size());
  for (int h : loop.halfedges) out.push_back(t.tail[h]);
  return out;
}

}  // namespace paragraph::reeb
