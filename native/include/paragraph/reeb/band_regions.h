#pragma once
// Band regions of a face labeling: connected components of faces with equal labels, their
// boundary loops (traced with pinched vertices split per fan, so every loop is simple on the
// region's own surface), genus, and classification. Shared by the Reeb graph, the primitive
// builder and the primitive splitter, which all reduce to "label faces, then partition".
#include <vector>

#include <Eigen/Core>

#include "paragraph/mesh/mesh.h"
#include "paragraph/mesh/topology.h"
#include "paragraph/reeb/reeb_graph.h"

namespace paragraph::reeb {

struct LoopTrace {
  std::vector<int> halfedges;  // region on the left of each half-edge
  int neighbor = -1;           // region across; -1 mesh boundary; -2 several (a corner)
  int neighbor_loop = -1;      // index of the same loop in the neighbor's list; -1 if none or
                               // if the neighbor traces these edges as a different loop
  double f_jump = 0.0;         // sum over edges of (value across - value here)
};

struct RegionTrace {
  std::vector<int> faces;
  std::vector<LoopTrace> loops;
  int genus = 0;
  int euler = 0;
  // Boundary fans beyond one per boundary vertex: where the region's loops touch themselves or
  // each other at a vertex. Genus and loops are those of the surface split at such vertices,
  // so a pinched region glued back into the mesh is not the disk with holes it looks like.
  int pinched = 0;
};

struct Partition {
  std::vector<int> region_of_face;
  std::vector<RegionTrace> regions;
  // Loops whose neighbor is mixed or whose twin trace differs: (region, loop index).
  std::vector<std::pair<int, int>> dirty_loops;
};

// face_value: one value per face, used to orient loops (lower/upper).
Partition partition_faces(const Topology& topology, const std::vector<int>& label_of_face,
                          const std::vector<double>& face_value);

// Merges regions until no loop is dirty: each dirty loop's region is merged with the neighbor
// on that loop sharing the fewest edges with it, preferring neighbors of the same group
// (group_of_face), so that refining one region never swallows its surroundings. Updates the
// labels and returns the final partition. first_regions, if given, gets the number of regions
// before any merge (the labels' own partition, which is computed anyway).
Partition merge_corners(const Topology& topology, std::vector<int>& label_of_face,
                        const std::vector<int>& group_of_face,
                        const std::vector<double>& face_value, int& next_label,
                        size_t* first_regions = nullptr);

// Lower/upper/boundary side and kind of a traced region.
LoopSide loop_side(const LoopTrace& loop);
RegionKind classify_region(const RegionTrace& region);

// Ordered vertices of a loop (tails of its half-edges).
std::vector<int> loop_vertices(const Topology& topology, const LoopTrace& loop);

}  // namespace paragraph::reeb
