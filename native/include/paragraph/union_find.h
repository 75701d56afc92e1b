#pragma once
// Disjoint sets over 0..n-1 with path halving: corners of one fan (chart extraction, cutting
// open), regions to merge (Reeb regions), primitives joined by a spanning tree.
#include <numeric>
#include <utility>
#include <vector>

namespace paragraph {

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(static_cast<size_t>(n)) { std::iota(parent_.begin(), parent_.end(), 0); }

  int find(int x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }

  // Joins the sets of a and b under the lower of their two roots; false if they were one.
  bool unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    if (a > b) std::swap(a, b);
    parent_[b] = a;
    return true;
  }

  // The set of every element in set_of, the sets numbered 0, 1, ... in the order of their lowest
  // elements (each set's root, since unite keeps the lower one); returns how many there are.
  int number_sets(std::vector<int>& set_of) {
    const int n = static_cast<int>(parent_.size());
    set_of.assign(static_cast<size_t>(n), -1);
    int count = 0;
    for (int x = 0; x < n; ++x) {
      const int root = find(x);
      set_of[x] = root == x ? count++ : set_of[root];
    }
    return count;
  }

 private:
  std::vector<int> parent_;
};

}  // namespace paragraph
