// Total order (value, vertex index) made explicit in the values themselves.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "paragraph/errors.h"
#include "paragraph/fields/fields.h"
#include "paragraph/parallel.h"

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
  // (value, index) pairs sort faster than indices compared through f; (value, index) is a
  // strict order, so sorting the two halves on two threads and merging them gives the same.
  std::vector<std::pair<double, Eigen::Index>> order(n);
  for (Eigen::Index i = 0; i < n; ++i) order[i] = {f[i], i};
  const auto middle = order.begin() + n / 2;
  constexpr Eigen::Index kParallelSort = 50000;
  if (n >= kParallelSort) {
    run_both([&]() { std::sort(order.begin(), middle); }, [&]() { std::sort(middle, order.end()); });
    std::inplace_merge(order.begin(), middle, order.end());
  } else {
    std::sort(order.begin(), order.end());
  }
  Eigen::VectorXd out = f;
  for (Eigen::Index k = 1; k < n; ++k) {
    const double prev = out[order[k - 1].second];
    double& cur = out[order[k].second];
    if (!(cur > prev)) cur = std::nextafter(prev, std::numeric_limits<double>::infinity());
    if (!std::isfinite(cur))
      throw InvalidInputError("break_ties: values too close to the largest double to separate");
  }
  return out;
}

}  // namespace paragraph::fields
