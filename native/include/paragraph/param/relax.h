#pragma once
// Free-boundary relaxation of an injective chart: minimizes the symmetric Dirichlet energy
// sum_t A_t (|J_t|^2 + |J_t^-1|^2) (minimum at isometry) from the barycentric map, by
// quasi-Newton steps on SLIM's quadratic proxy (refactorized only every few steps), with a line
// search that never lets a triangle reach zero area. The chart stays globally injective: a
// chart without a scaffold has a barrier on its boundary (no vertex may come near an edge, and
// no step may carry one across), a chart with one is kept inside it. An exact check of the
// boundary every few steps backs both up: on an overlap the last overlap-free iterate is kept.
#include <memory>
#include <vector>

#include "paragraph/mesh/mesh.h"
#include "paragraph/param/metrics.h"

namespace paragraph::param {

// Convergence: a step on a freshly factorized proxy lowers the energy by less than
// `tolerance` (relative), or the chart's own triangles' energy changed by less than that
// since the previous fresh step (inside a scaffold the virtual triangles may keep creeping).
struct RelaxOptions {
  int max_iterations = 300;   // >= 0
  double tolerance = 1e-4;    // >= 0
  int check_every = 10;       // exact injectivity check every this many accepted steps (>= 1)
  int refresh_every = 10;     // at most this many steps between refactorizations of the proxy (>= 1)
  // > 0. A start whose energy per unit 3D area (4 is isometric) is above this is kept as it is:
  // its triangles are crowded beyond what hundreds of steps undo (a protrusion shrunk by a
  // conformal factor exponential in its length; a slit, not the relaxation, undoes that). The
  // horse subdivided three times as one chart started at 6e13 and ended at 4e10 after 300 steps
  // (3.7 s); starts the relaxation did bring back reached 6e6 (the decimated knight's charts,
  // to 13).
  double max_start_energy = 1e9;
};

// Vertices tied by a translation: uv[copy] = uv[original] + offset throughout (a cylinder's
// cut copies, so that the strip still closes seamlessly). A vertex is a copy at most once, and
// an original is neither a copy nor fixed (relax_chart throws InvalidInputError otherwise).
struct PeriodicPair {
  int original = -1, copy = -1;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
};

struct RelaxResult {
  UVs uv;
  int iterations = 0;
  // Symmetric Dirichlet energy of the chart's own triangles per unit 3D area (4 means
  // isometric), before and after; the barrier and a scaffold's virtual triangles not counted.
  double energy_before = 0, energy_after = 0;
  bool kept_initial = false;        // no overlap-free improvement: the initial map is kept
  // Kept because energy_before is above max_start_energy (kept_initial too, no iterations).
  bool out_of_reach = false;
  double scale = 1;                 // uv is the input's frame scaled by this (1 if kept_initial)
  bool stopped_by_overlap = false;  // stopped early because the boundary ran into itself
};

// Optional scaffold: vertices that stay where they are (fixed[v] != 0) and a weight per
// triangle (default 1). Relaxing a chart inside its virtual rings, with the outer ring fixed on
// a convex curve and the virtual triangles weighted lightly, lets the real boundary move while
// the map stays a flip-free map of a disk onto a convex domain, hence globally injective: the
// boundary can never run into itself. With face weights (virtual triangles) the boundary
// barrier is off; fixed vertices alone keep it (a band along the boundary, its inner edge held).
struct Scaffold {
  std::vector<char> fixed;
  std::vector<double> face_weight;
};

// What relax_chart computes from the mesh alone, before it looks at the uv: the triangles'
// rest shapes and the proxy's sparsity pattern with its fill-reducing ordering (about 40 ms
// for a coarse chart of 18k vertices). For a chart relaxed with no periodic pairs and no
// scaffold it can be built ahead, on a core that is free while the chart's start is computed,
// and handed to relax_chart, which uses it up.
struct RelaxSetup;
std::shared_ptr<RelaxSetup> prepare_relax(const TriMesh& mesh);

// The symmetric Dirichlet energy per unit 3D area of uv (one row per vertex) at the scale
// relax_chart gives it (4 is isometric), as RelaxResult::energy_before reports it; infinity if a
// triangle is flipped or flat in uv.
double relax_energy(const TriMesh& mesh, const UVs& uv);

// uv: an injective map of mesh (one row per vertex) whose boundary loop is `boundary`. The
// result is scaled to the 3D size of the weighted triangles (isometric units); a start above
// options.max_start_energy comes back as it is (out_of_reach). free_offset:
// the periodic pairs share one translation, optimized with the map (their offsets must be
// equal; a free cylinder then picks its own circumference and shear). setup: from
// prepare_relax(mesh), for one relaxation, or null (InvalidInputError if it was used before,
// was prepared for another mesh size, or periodic pairs or a scaffold are given).
RelaxResult relax_chart(const TriMesh& mesh, const UVs& uv, const std::vector<int>& boundary,
                        const std::vector<PeriodicPair>& periodic = {}, const RelaxOptions& options = {},
                        const Scaffold& scaffold = {}, bool free_offset = false,
                        std::shared_ptr<RelaxSetup> setup = nullptr);

// relax_chart in steps that may stop early: run(tolerance) relaxes until a step on a fresh proxy
// lowers the energy by less than `tolerance` (at least options.tolerance), and a later run goes
// on from there exactly as one run at the smaller tolerance would have, bit for bit. A map only
// wanted for its stretch can be relaxed loosely, and to the end only if it is kept. The
// arguments are relax_chart's (the mesh's triangles and the boundary are copied); the setup,
// the proxy's factors included, is held until the relaxation is finished.
class Relaxation {
 public:
  Relaxation(const TriMesh& mesh, const UVs& uv, const std::vector<int>& boundary,
             const std::vector<PeriodicPair>& periodic = {}, const RelaxOptions& options = {},
             const Scaffold& scaffold = {}, bool free_offset = false, std::shared_ptr<RelaxSetup> setup = nullptr);
  ~Relaxation();
  Relaxation(Relaxation&&) noexcept;
  Relaxation& operator=(Relaxation&&) noexcept;
  // The map so far, as relax_chart reports it (stopped_by_overlap only once it stopped there).
  RelaxResult run(double tolerance);
  // Converged at options.tolerance or stopped otherwise: further runs change nothing.
  bool finished() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace paragraph::param
