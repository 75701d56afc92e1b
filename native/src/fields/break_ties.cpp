// Total order (value, vertex index) made explicit in the values themselves.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/fields/fields.h"

namespace paragraph::fields {

// Walks the vertices in (value, index) order and lifts each value to at least the next double
// above its predecessor. A run of k equal values therefore moves by at most k - 1 ulps, and a
// value is only changed when it would otherwise not exceed its predecessor. Non-finite values
// cannot be ordered strictly this way (nextafter(inf) == inf) and are rejected.
Eigen::VectorXd break_ties(const Eigen::VectorXd& f) {
  const Eigen::Index n = f.size();
  for (Eigen::Index i = 0; i < n; ++i)
    if (!std::isfinite(f[i])) {
      std::ostringstream msg;
      msg << "break_ties: value " << f[i] << " at vertex " << i << " is not finite";
      throw InvalidInputError(msg.str());
    }
  std::vector<Eigen::Index> order(n);
  std::iota(order.begin(), order.end(), Eigen::Index(0));
  std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return f[a] < f[b] || (f[a] == f[b] && a < b);
  });
  Eigen::VectorXd out = f;
  for (Eigen::Index k = 1; k < n; ++k) {
    const double prev = out[order[k - 1]];
    double& cur = out[order[k]];
    if (!(cur > prev)) cur = std::nextafter(prev, std::numeric_limits<double>::infinity());
    if (!std::isfinite(cur))
      throw InvalidInputError("break_ties: values too close to the largest double to separate");
  }
  return out;
}

}  // namespace paragraph::fields
