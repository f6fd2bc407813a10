#pragma once
// The linked-cell collider's packed cell keys, and the order of the particles by them
// (plugins/colliders/linked_cells.cpp).
#include <algorithm>
#include <bit>
#include <cstdint>
#include <vector>

namespace agglo::cells {

constexpr int kBits = 21;  // bits per axis in a packed cell key
constexpr int64_t kMaxCell = (int64_t(1) << kBits) - 2;

inline uint64_t pack(int64_t x, int64_t y, int64_t z) {
  return (uint64_t(x) << (2 * kBits)) | (uint64_t(y) << kBits) | uint64_t(z);
}

// The particles by cell key (order[k]: the particle at position k), sorted stably from the
// previous build's order: particles of one cell keep their order, and a stable sort has one
// result, however it is done. So the stretches of the order can be sorted by different threads
// and then merged where they interleave (near a cut).
class CellOrder {
 public:
  std::vector<uint32_t> order;

  // Sizes the scratch for n particles (before sorting stretches in parallel).
  void prepare(size_t n) {
    dense_.resize(n), dense_tmp_.resize(n), order_tmp_.resize(n);
  }

  // Sorts order[b, e) by key. Particles move little between builds, so an insertion sort is
  // O(N); past a budget of moves (a translating aggregate: a particle that crosses a slab of
  // cells jumps a whole slab in this order) a radix sort, whose field widths come from the
  // largest coordinate on each axis.
  void sort_stretch(const std::vector<uint64_t>& key, const uint64_t grid_max[3], size_t b, size_t e) {
    if (!insertion_sort(key, b, e)) radix_sort(key, grid_max, b, e);
  }

  // With [0, bound[q]) and [bound[q], bound[q + 1]) sorted for every q, sorts all: merges
  // each stretch into the sorted ones before it, from the first of their keys above its first
  // to the first of its keys not below their last.
  void merge_stretches(const std::vector<uint64_t>& key, const std::vector<long>& bound) {
    auto by_key = [&](uint32_t a, uint32_t b) { return key[a] < key[b]; };
    uint32_t* const o = order.data();
    for (size_t q = 1; q + 1 < bound.size(); ++q) {
      const long mid = bound[q], end = bound[q + 1];
      if (mid == 0 || mid == end || !by_key(o[mid], o[mid - 1])) continue;
      uint32_t* const a = std::upper_bound(o, o + mid, o[mid], by_key);
      uint32_t* const b = std::lower_bound(o + mid, o + end, o[mid - 1], by_key);
      order_tmp_.resize(size_t(b - a));
      std::merge(a, o + mid, o + mid, b, order_tmp_.begin(), by_key);
      std::copy(order_tmp_.begin(), order_tmp_.end(), a);
    }
  }

 private:
  // False (and half done, which a stable sort may start from) past the budget: half a move per
  // particle, and never under 8192 moves, which cost less than a radix sort of a stretch of a
  // few thousand particles (docs/performance-history.md, eighteenth pass).
  bool insertion_sort(const std::vector<uint64_t>& key, size_t b, size_t e) {
    size_t work = 0;
    const size_t budget = std::max((e - b) / 2 + 1024, size_t(8192));
    for (size_t k = b + 1; k < e; ++k) {
      const uint32_t v = order[k];
      const uint64_t kv = key[v];
      size_t q = k;
      while (q > b && key[order[q - 1]] > kv) order[q] = order[q - 1], --q, ++work;
      order[q] = v;
      if (work > budget) return false;
    }
    return true;
  }

  // LSD radix sort of order[b, e) (in the same stretch of the scratch): the cell coordinates
  // packed densely (as many bits per axis as the largest one needs: about 24 in all for 10^5
  // grains), then counting passes of at most 12 bits, each stable. The bits are spread evenly
  // over the fewest passes (15 bits: two of 8), since clearing and summing the buckets is most
  // of a pass over a thousand particles.
  void radix_sort(const std::vector<uint64_t>& key, const uint64_t grid_max[3], size_t b, size_t e) {
    constexpr int kMaxDigit = 12;
    const uint64_t mask = (uint64_t(1) << kBits) - 1;
    const int by = std::bit_width(grid_max[1]), bz = std::bit_width(grid_max[2]);
    const int bits = std::bit_width(grid_max[0]) + by + bz;
    const int passes = std::max(1, (bits + kMaxDigit - 1) / kMaxDigit);
    const int digit_bits = (bits + passes - 1) / passes;
    const size_t buckets = size_t(1) << digit_bits;
    uint64_t* const dense = dense_.data();
    uint64_t* const tmp = dense_tmp_.data();
    uint32_t* const otmp = order_tmp_.data();
    uint32_t* const o = order.data();
    for (size_t k = b; k < e; ++k) {
      const uint64_t x = key[o[k]];
      dense[k] = ((x >> (2 * kBits)) << (by + bz)) | (((x >> kBits) & mask) << bz) | (x & mask);
    }
    uint32_t count[size_t(1) << kMaxDigit];
    bool in_tmp = false;
    for (int shift = 0; shift < bits; shift += digit_bits) {
      uint64_t* const from = in_tmp ? tmp : dense;
      uint64_t* const to = in_tmp ? dense : tmp;
      uint32_t* const ofrom = in_tmp ? otmp : o;
      uint32_t* const oto = in_tmp ? o : otmp;
      std::fill(count, count + buckets, 0u);
      const uint64_t digit = buckets - 1;
      for (size_t k = b; k < e; ++k) ++count[(from[k] >> shift) & digit];
      uint32_t sum = uint32_t(b);
      for (size_t d = 0; d < buckets; ++d) sum += count[d], count[d] = sum - count[d];  // each digit's start
      for (size_t k = b; k < e; ++k) {
        const uint32_t at = count[(from[k] >> shift) & digit]++;
        to[at] = from[k], oto[at] = ofrom[k];
      }
      in_tmp = !in_tmp;
    }
    if (in_tmp) std::copy(otmp + b, otmp + e, o + b);
  }

  std::vector<uint64_t> dense_, dense_tmp_;
  std::vector<uint32_t> order_tmp_;
};

}  // namespace agglo::cells
