// Linked-cell collider with a Verlet skin. Pairs whose surface gap is at most reach + skin
// are listed; the list stays valid until some particle has moved more than skin/2 since the
// last build, so most steps cost one O(N) displacement check (a branch-free max over the
// particles). Cells are kept as a sorted array of packed cell keys, so memory follows the
// particles, not the size of the domain.
//
// A rebuild (docs/performance.md):
//  1. every particle's cell key; the particle order sorted by key, starting from the previous
//     build's order (particles move little between builds, so an insertion sort is O(N));
//  2. the occupied cells as (key, first particle) runs, and the particles' positions and radii
//     copied in that order (contiguous reads in the pair search);
//  3. for every cell, its own particles and those of the 13 forward neighbour cells (the half
//     shell, as 4 column ranges of 3 consecutive keys plus the next cell of its own column),
//     so every candidate pair is tested once; cells are shared among threads;
//  4. the pairs ordered by (first, second) with a counting sort, handed to PairList::rebuild
//     already sorted (no O(M log M) sort there).
// Optionally (sort_every > 0) the particles themselves are renumbered into cell order every
// sort_every builds, so that the pairs' particles are close in memory (Particles::permute +
// PairList::renumber, at the start of a step, before any other engine looks at the step).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <omp.h>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"

namespace agglo {
namespace {

constexpr int kBits = 21;  // bits per axis in a packed cell key
constexpr int64_t kMaxCell = (int64_t(1) << kBits) - 2;
// Below this many particles a parallel loop costs more in thread wake-ups than it saves.
constexpr long kParallelMin = 4096;

using PairVec = std::vector<std::pair<uint32_t, uint32_t>>;

class LinkedCells final : public Engine {
 public:
  explicit LinkedCells(const Params& p)
      : skin_ratio_(p.real("skin")), sort_every_(uint64_t(p.integer("sort_every"))) {}
  EngineKind kind() const override { return EngineKind::Collider; }

  void setup(Simulation& sim) override {
    // Renumbering particles at the start of a step is safe only if no law has looked at the
    // step before us (laws keep per-particle scratch computed in begin_step).
    sort_allowed_ = true;
    for (const auto& e : sim.engines()) {
      if (e.get() == this) break;
      if (e->kind() == EngineKind::Law || e->kind() == EngineKind::Integrator) sort_allowed_ = false;
    }
  }

  void begin_step(Simulation& sim) override {
    if (sort_pending_) renumber(sim);
  }

  void step(Simulation& sim) override {
    if (needs_rebuild(sim)) rebuild(sim);
  }

  uint64_t builds() const { return builds_; }

 private:
  bool needs_rebuild(const Simulation& sim) const {
    const auto& p = sim.scene.particles;
    if (ref_.size() != p.size() || sim.scene.pairs.generation() != generation_) return true;
    const double limit = 0.25 * skin_ * skin_;  // (skin/2)^2
    const long n = long(p.size());
    const double* x = p.pos.data()->data();
    const double* r = ref_.data()->data();
    double worst = 0;
#pragma omp parallel for schedule(static) reduction(max : worst) if (n > kParallelMin)
    for (long i = 0; i < n; ++i) {
      const double dx = x[3 * i] - r[3 * i], dy = x[3 * i + 1] - r[3 * i + 1],
                   dz = x[3 * i + 2] - r[3 * i + 2];
      worst = std::max(worst, dx * dx + dy * dy + dz * dz);
    }
    return worst > limit;
  }

  void rebuild(Simulation& sim) {
    const auto& p = sim.scene.particles;
    const size_t n = p.size();
    double r_max = 0;
    for (double r : p.radius) r_max = std::max(r_max, r);
    skin_ = skin_ratio_ * r_max;
    const double reach = sim.reach() + skin_;
    const double h = 2 * r_max + reach;  // a listed pair is never more than one cell apart
    const double inv_h = 1 / h;

    // 1. Cell keys (coordinates start at 1, so that "coordinate - 1" never borrows).
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
    for (const auto& x : p.pos) lo = lo.cwiseMin(x);
    lo -= Vec3::Constant(h);
    key_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const Vec3 c = (p.pos[i] - lo) * inv_h;
      const int64_t cx = int64_t(c.x()), cy = int64_t(c.y()), cz = int64_t(c.z());
      if (cx >= kMaxCell || cy >= kMaxCell || cz >= kMaxCell)
        throw Error("scene too wide for the cell grid (particle " + std::to_string(i) + " is " +
                        format_number((p.pos[i] - lo).norm()) + " m from the others)",
                    "collider.linked_cells",
                    "particles flew far apart; remove escaped ones or use a larger skin");
      key_[i] = pack(cx, cy, cz);
    }
    if (order_.size() != n) {
      order_.resize(n);
      std::iota(order_.begin(), order_.end(), 0u);
    }
    sort_order();

    // 2. Occupied cells, and the particles' data in cell order.
    cell_key_.clear();
    cell_start_.clear();
    spos_.resize(n);
    srad_.resize(n);
    for (size_t k = 0; k < n; ++k) {
      const uint32_t i = order_[k];
      if (k == 0 || key_[i] != cell_key_.back()) cell_key_.push_back(key_[i]), cell_start_.push_back(uint32_t(k));
      spos_[k] = p.pos[i];
      srad_[k] = p.radius[i];
    }
    cell_start_.push_back(uint32_t(n));

    // 3. Half-shell search.
    const long nc = long(cell_key_.size());
    const int threads = n > size_t(kParallelMin) ? omp_get_max_threads() : 1;
    found_.resize(size_t(threads));
    const uint64_t dy1 = uint64_t(1) << kBits, dx1 = uint64_t(1) << (2 * kBits);
    // Column ranges [key + off - 1, key + off + 1] of the forward neighbour columns.
    const uint64_t column[4] = {dy1, dx1 - dy1, dx1, dx1 + dy1};
#pragma omp parallel num_threads(threads) if (threads > 1)
    {
      auto& mine = found_[size_t(omp_get_thread_num())];
      mine.clear();
      auto test = [&](uint32_t a, uint32_t b) {
        const double cut = srad_[a] + srad_[b] + reach;
        if ((spos_[a] - spos_[b]).squaredNorm() <= cut * cut) {
          const uint32_t i = order_[a], j = order_[b];
          mine.emplace_back(std::min(i, j), std::max(i, j));
        }
      };
      // Occupied cells with keys in [from, to]. Consecutive cells look at increasing keys in
      // each column, so a cursor per column walks forward (a binary search only where a
      // thread's run of cells starts).
      size_t cursor[4] = {0, 0, 0, 0};
      long last = -2;
      auto cells_in = [&](int col, uint64_t from, uint64_t to, bool fresh, uint32_t& b0, uint32_t& b1) {
        size_t& it = cursor[col];
        if (fresh)
          it = size_t(std::lower_bound(cell_key_.begin(), cell_key_.end(), from) - cell_key_.begin());
        else
          while (it < cell_key_.size() && cell_key_[it] < from) ++it;
        size_t end = it;
        while (end < cell_key_.size() && cell_key_[end] <= to) ++end;
        b0 = cell_start_[it];
        b1 = cell_start_[end];
      };
#pragma omp for schedule(dynamic, 512)
      for (long c = 0; c < nc; ++c) {
        const bool fresh = c != last + 1;
        last = c;
        const uint64_t key = cell_key_[size_t(c)];
        const uint32_t a0 = cell_start_[size_t(c)], a1 = cell_start_[size_t(c) + 1];
        for (uint32_t a = a0; a < a1; ++a)
          for (uint32_t b = a + 1; b < a1; ++b) test(a, b);
        if (size_t(c) + 1 < cell_key_.size() && cell_key_[size_t(c) + 1] == key + 1) {
          const uint32_t b1 = cell_start_[size_t(c) + 2];
          for (uint32_t a = a0; a < a1; ++a)
            for (uint32_t b = a1; b < b1; ++b) test(a, b);
        }
        for (int col = 0; col < 4; ++col) {
          uint32_t b0, b1;
          cells_in(col, key + column[col] - 1, key + column[col] + 1, fresh, b0, b1);
          for (uint32_t a = a0; a < a1; ++a)
            for (uint32_t b = b0; b < b1; ++b) test(a, b);
        }
      }
    }

    // 4. Counting sort by first, then by second within each first (short runs).
    size_t m = 0;
    for (const auto& f : found_) m += f.size();
    count_.assign(n + 1, 0);
    for (const auto& f : found_)
      for (const auto& pr : f) ++count_[pr.first + 1];
    for (size_t i = 0; i < n; ++i) count_[i + 1] += count_[i];
    PairVec& pairs = pairs_;
    pairs.resize(m);
    for (const auto& f : found_)
      for (const auto& pr : f) pairs[count_[pr.first]++] = pr;
    // count_[i] is now the end of i's run; runs start at count_[i - 1].
    for (size_t i = 0, b = 0; i < n; b = count_[i], ++i) {
      const size_t e = count_[i];
      for (size_t k = b + 1; k < e; ++k)  // insertion sort of a short run
        for (size_t q = k; q > b && pairs[q].second < pairs[q - 1].second; --q)
          std::swap(pairs[q], pairs[q - 1]);
    }
    sim.scene.pairs.rebuild_from(pairs, n);
    generation_ = sim.scene.pairs.generation();
    ref_ = p.pos;
    ++builds_;
    if (sort_every_ && sort_allowed_ && builds_ % sort_every_ == 0) sort_pending_ = true;
  }

  // Sorts order_ by key_, starting from the previous order: insertion sort while the
  // particles moved little (O(N) then), a full sort if that gets expensive.
  void sort_order() {
    const size_t n = order_.size();
    size_t work = 0;
    const size_t budget = 16 * n + 1024;
    for (size_t k = 1; k < n && work <= budget; ++k) {
      const uint32_t v = order_[k];
      const uint64_t kv = key_[v];
      size_t q = k;
      while (q > 0 && key_[order_[q - 1]] > kv) order_[q] = order_[q - 1], --q, ++work;
      order_[q] = v;
    }
    if (work > budget)
      std::sort(order_.begin(), order_.end(), [&](uint32_t a, uint32_t b) {
        return key_[a] < key_[b] || (key_[a] == key_[b] && a < b);
      });
  }

  // Renumbers the particles into the cell order of the last build (new k = old order_[k]).
  void renumber(Simulation& sim) {
    sort_pending_ = false;
    auto& p = sim.scene.particles;
    if (order_.size() != p.size()) return;
    p.permute(order_);
    sim.scene.pairs.renumber(order_, p.size());
    std::vector<Vec3> r(ref_.size());
    for (size_t k = 0; k < order_.size(); ++k) r[k] = ref_[order_[k]];
    ref_.swap(r);
    std::vector<uint64_t> kk(key_.size());
    for (size_t k = 0; k < order_.size(); ++k) kk[k] = key_[order_[k]];
    key_.swap(kk);
    std::iota(order_.begin(), order_.end(), 0u);
    generation_ = sim.scene.pairs.generation();
  }

  static uint64_t pack(int64_t x, int64_t y, int64_t z) {
    return (uint64_t(x) << (2 * kBits)) | (uint64_t(y) << kBits) | uint64_t(z);
  }

  double skin_ratio_, skin_ = 0;
  uint64_t sort_every_ = 0, builds_ = 0;
  bool sort_allowed_ = true, sort_pending_ = false;
  std::vector<Vec3> ref_;  // positions at the last build
  uint64_t generation_ = 0;
  // Scratch kept between builds (no allocation once sizes settle).
  std::vector<uint64_t> key_, cell_key_;
  std::vector<uint32_t> order_, cell_start_;
  std::vector<size_t> count_;
  std::vector<Vec3> spos_;
  std::vector<double> srad_;
  std::vector<PairVec> found_;
  PairVec pairs_;  // the sorted list handed to PairList::rebuild_from
};

const Registrar reg{EnginePlugin{
    "collider.linked_cells", EngineKind::Collider,
    "Linked cells with a Verlet skin: lists pairs whose surface gap is at most reach + skin "
    "and rebuilds only when a particle has moved more than skin/2 since the last build. "
    "Optionally renumbers the particles into cell order every sort_every builds (memory "
    "locality for large scenes; particle indices then change during the run).",
    {real("skin", "1", 0.1, 0, 10,
          "Verlet skin in units of the largest particle radius (larger: fewer rebuilds, longer lists)"),
     integer("sort_every", 0, 0, 1e9,
             "renumber particles into cell order every this many list builds (0: never); "
             "needs the collider before the laws and the integrator in the engine list")},
    [](const Params& p) { return std::make_unique<LinkedCells>(p); }}};

}  // namespace
}  // namespace agglo
