// The collider's cell order (plugins/colliders/cell_order.hpp): whichever way a stretch is
// sorted (insertion sort for a nearly sorted order, radix sort past its budget of moves, with
// digits that depend on the grid's size) and however the order is cut into stretches, the
// result is the one stable order by cell key that std::stable_sort gives.
#include <catch2/catch.hpp>

#include <algorithm>
#include <numeric>
#include <random>

#include "plugins/colliders/cell_order.hpp"

namespace cells = agglo::cells;

namespace {
// Keys of n particles in random cells of coordinates lo .. g - lo (on each axis) of a grid
// whose largest coordinates are g.
std::vector<uint64_t> random_keys(size_t n, const uint64_t g[3], uint64_t lo, unsigned seed) {
  std::mt19937 rng(seed);
  auto coordinate = [&](uint64_t top) { return int64_t(lo + rng() % (top - 2 * lo + 1)); };
  std::vector<uint64_t> key(n);
  for (auto& k : key) {
    const int64_t x = coordinate(g[0]), y = coordinate(g[1]), z = coordinate(g[2]);
    k = cells::pack(x, y, z);
  }
  return key;
}

std::vector<uint32_t> stable_order(const std::vector<uint32_t>& from, const std::vector<uint64_t>& key) {
  std::vector<uint32_t> o = from;
  std::stable_sort(o.begin(), o.end(), [&](uint32_t a, uint32_t b) { return key[a] < key[b]; });
  return o;
}

// Sorts `order` in stretches cut at `bounds` (then merged) and checks it against the stable order.
void check_sorted_in_stretches(cells::CellOrder& co, const std::vector<uint64_t>& key,
                               const uint64_t grid_max[3], const std::vector<long>& bounds) {
  const std::vector<uint32_t> want = stable_order(co.order, key);
  co.prepare(key.size());
  for (size_t q = 0; q + 1 < bounds.size(); ++q) co.sort_stretch(key, grid_max, size_t(bounds[q]), size_t(bounds[q + 1]));
  co.merge_stretches(key, bounds);
  CHECK(co.order == want);
}
}  // namespace

TEST_CASE("a shuffled order sorts by the radix path into the stable order, for any grid size",
          "[collider][cell_order]") {
  // Grids whose coordinates need 1 + 1 + 1 bits (one pass), 15 bits (two passes of 8), 25 bits
  // (three of 9) and 36 bits (three of 12).
  const uint64_t grids[][3] = {{1, 1, 1}, {31, 31, 31}, {300, 200, 100}, {4000, 4000, 4000}};
  for (const auto& g : grids) {
    INFO("grid max " << g[0] << " x " << g[1] << " x " << g[2]);
    const size_t n = 20000;  // far past the insertion sort's budget once shuffled
    const std::vector<uint64_t> key = random_keys(n, g, 0, 7);
    cells::CellOrder co;
    co.order.resize(n);
    std::iota(co.order.begin(), co.order.end(), 0u);
    std::shuffle(co.order.begin(), co.order.end(), std::mt19937(3));
    check_sorted_in_stretches(co, key, g, {0, long(n)});
  }
}

TEST_CASE("a nearly sorted order (insertion path) and stretches cut anywhere give the same order",
          "[collider][cell_order]") {
  const uint64_t g[3] = {40, 30, 20};
  const size_t n = 5000;
  std::vector<uint64_t> key = random_keys(n, g, 1, 11);
  cells::CellOrder co;
  co.order.resize(n);
  std::iota(co.order.begin(), co.order.end(), 0u);
  co.order = stable_order(co.order, key);
  // A few particles move to a neighbouring cell (along z or y), as between two list builds.
  // (Their coordinates stay within 0 .. g: the keys lie within 1 .. g - 1.)
  std::mt19937 rng(5);
  for (int m = 0; m < 60; ++m) {
    const uint64_t step = rng() % 2 ? 1 : uint64_t(1) << cells::kBits;
    uint64_t& k = key[rng() % n];
    k = rng() % 2 ? k + step : k - step;
  }
  for (const std::vector<long>& bounds :
       {std::vector<long>{0, long(n)}, std::vector<long>{0, 1237, long(n)}, std::vector<long>{0, 1, 2500, 4999, long(n)}}) {
    INFO("stretches: " << bounds.size() - 1);
    cells::CellOrder c = co;
    check_sorted_in_stretches(c, key, g, bounds);
  }
}
