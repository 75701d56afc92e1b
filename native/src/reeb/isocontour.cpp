#include "paragraph/reeb/isocontour.h"

#include <array>
#include <unordered_map>

namespace paragraph::reeb {

void insert_isocontours(TriMesh& mesh, Eigen::VectorXd& f, const std::vector<double>& levels,
                        std::vector<int>& parent_face) {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> values;
  const int nv0 = mesh.num_vertices();
  points.reserve(nv0);
  values.reserve(nv0);
  for (int v = 0; v < nv0; ++v) {
    points.emplace_back(mesh.positions.row(v).transpose());
    values.push_back(f[v]);
  }
  std::vector<std::array<int, 3>> faces(mesh.num_faces());
  for (int i = 0; i < mesh.num_faces(); ++i)
    faces[i] = {mesh.triangles(i, 0), mesh.triangles(i, 1), mesh.triangles(i, 2)};

  for (double level : levels) {
    std::unordered_map<long long, int> crossing;  // edge key -> inserted vertex
    auto cut = [&](int a, int b) {
      const long long key = a < b ? (static_cast<long long>(a) << 32) | b
                                  : (static_cast<long long>(b) << 32) | a;
      auto it = crossing.find(key);
      if (it != crossing.end()) return it->second;
      const double t = (level - values[a]) / (values[b] - values[a]);
      points.push_back((1 - t) * points[a] + t * points[b]);
      values.push_back(level);
      const int id = static_cast<int>(points.size()) - 1;
      crossing.emplace(key, id);
      return id;
    };
    const size_t nf = faces.size();
    for (size_t i = 0; i < nf; ++i) {
      const auto tri = faces[i];
      const bool above[3] = {values[tri[0]] > level, values[tri[1]] > level, values[tri[2]] > level};
      if (above[0] == above[1] && above[1] == above[2]) continue;
      // Rotate so that corner 0 is alone on its side.
      int k = 0;
      if (above[1] != above[0] && above[1] != above[2]) k = 1;
      else if (above[2] != above[0] && above[2] != above[1]) k = 2;
      const int a = tri[k], b = tri[(k + 1) % 3], c = tri[(k + 2) % 3];
      const int pab = cut(a, b), pca = cut(c, a);
      faces[i] = {a, pab, pca};
      // The quadrilateral (pab, b, c, pca) along its shorter diagonal.
      const double d1 = (points[pab] - points[c]).squaredNorm();
      const double d2 = (points[b] - points[pca]).squaredNorm();
      if (d1 <= d2) {
        faces.push_back({pab, b, c});
        faces.push_back({pab, c, pca});
      } else {
        faces.push_back({pab, b, pca});
        faces.push_back({b, c, pca});
      }
      const int parent = parent_face[i];
      parent_face.push_back(parent);
      parent_face.push_back(parent);
    }
  }

  mesh.positions.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t v = 0; v < points.size(); ++v) mesh.positions.row(v) = points[v].transpose();
  mesh.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i)
    for (int c = 0; c < 3; ++c) mesh.triangles(i, c) = faces[i][c];
  mesh.polygon_ids.resize(0);
  f = Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

}  // namespace paragraph::reeb
