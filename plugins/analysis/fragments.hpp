#pragma once
// Fragments: connected components of the bonded-pair graph (scene.pairs.bonded), by
// union-find with path halving and union by size. Header-only so that any plugin (recorders,
// stop criteria, scene drivers) can use it.
//
//   fragment_ids(pairs, n)[i]  fragment of particle i; fragments are numbered by size,
//                              0 = largest (ties: the one holding the lower particle index)
//   fragment_sizes(ids)        sizes by fragment id, i.e. sorted descending
#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

#include "core/pairs.hpp"

namespace agglo {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n), size_(n, 1) {
    std::iota(parent_.begin(), parent_.end(), uint32_t(0));
  }
  uint32_t find(uint32_t i) {
    while (parent_[i] != i) i = parent_[i] = parent_[parent_[i]];
    return i;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a), b = find(b);
    if (a == b) return;
    if (size_[a] < size_[b]) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
  }
  uint32_t size_of(uint32_t i) { return size_[find(i)]; }

 private:
  std::vector<uint32_t> parent_, size_;
};

// Components of the graph with edges (first[k], second[k]) where keep(k); ids as above.
template <class Indices, class Keep>
std::vector<uint32_t> component_ids(const Indices& first, const Indices& second, size_t n, Keep&& keep) {
  UnionFind uf(n);
  for (size_t k = 0; k < first.size(); ++k)
    if (keep(k) && first[k] < n && second[k] < n) uf.unite(first[k], second[k]);
  // Roots in order of first appearance (lowest particle index), then stable sort by size.
  std::vector<uint32_t> root_rank(n, UINT32_MAX), roots;
  for (size_t i = 0; i < n; ++i) {
    const uint32_t r = uf.find(uint32_t(i));
    if (root_rank[r] == UINT32_MAX) root_rank[r] = uint32_t(roots.size()), roots.push_back(r);
  }
  std::vector<uint32_t> order(roots.size());
  std::iota(order.begin(), order.end(), uint32_t(0));
  std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    return uf.size_of(roots[a]) > uf.size_of(roots[b]);
  });
  std::vector<uint32_t> id_of_root_rank(roots.size());
  for (size_t k = 0; k < order.size(); ++k) id_of_root_rank[order[k]] = uint32_t(k);
  std::vector<uint32_t> ids(n);
  for (size_t i = 0; i < n; ++i) ids[i] = id_of_root_rank[root_rank[uf.find(uint32_t(i))]];
  return ids;
}

inline std::vector<uint32_t> fragment_ids(const PairList& pairs, size_t n) {
  const auto& bonded = pairs.bonded;
  return component_ids(pairs.first, pairs.second, n,
                       [&](size_t k) { return k < bonded.size() && bonded[k] != 0; });
}

inline std::vector<size_t> fragment_sizes(const std::vector<uint32_t>& ids) {
  std::vector<size_t> sizes;
  for (uint32_t id : ids) {
    if (id >= sizes.size()) sizes.resize(size_t(id) + 1, 0);
    ++sizes[id];
  }
  return sizes;  // descending, by construction of the ids
}

// Number of bonded contacts of each particle (the coordination number).
inline std::vector<uint32_t> bonded_coordination(const PairList& pairs, size_t n) {
  std::vector<uint32_t> c(n, 0);
  for (size_t k = 0; k < pairs.size(); ++k)
    if (k < pairs.bonded.size() && pairs.bonded[k] && pairs.first[k] < n && pairs.second[k] < n)
      ++c[pairs.first[k]], ++c[pairs.second[k]];
  return c;
}

}  // namespace agglo
