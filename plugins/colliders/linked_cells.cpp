// Linked-cell collider with a Verlet skin. Pairs whose surface gap is at most reach + skin
// are listed; the list stays valid until some particle has moved more than skin/2 since the
// last build, so most steps cost one O(N) displacement check (a branch-free max over the
// particles). Cells are kept as a sorted array of packed cell keys, so memory follows the
// particles, not the size of the domain.
//
// A rebuild (docs/performance.md):
//  1. every particle's cell key; the particle order sorted by key, starting from the previous
//     build's order (particles move little between builds, so an insertion sort is O(N); a
//     radix sort when many cross cells, as a translating aggregate's do);
//  2. the occupied cells as (key, first particle) runs, and the particles' positions and radii
//     copied in that order (contiguous reads in the pair search);
//  3. the columns of cells (same x, y) and each column's 4 forward neighbour columns;
//  4. for every cell, its own particles and those of the 13 forward neighbour cells (the half
//     shell: the next cell of its own column, and 3 consecutive keys in each neighbour
//     column, found by a cursor per neighbour column), so every candidate pair is tested
//     once; columns are shared among threads;
//  5. the pairs ordered by (first, second) with a counting sort, handed to PairList::rebuild
//     already sorted (no O(M log M) sort there).
// Optionally (sort_every > 0) the particles themselves are renumbered into cell order after the
// first build and then every sort_every builds, so that the pairs' particles are close in
// memory (Particles::permute + PairList::renumber, at the start of a step, before any other
// engine looks at the step).
#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"

namespace agglo {
namespace {

constexpr int kBits = 21;  // bits per axis in a packed cell key
constexpr int64_t kMaxCell = (int64_t(1) << kBits) - 2;
// Below this many particles a parallel loop costs more in thread wake-ups than it saves (for
// the per-step check; and for the copies and keys of a rebuild, which are shorter per particle).
constexpr long kParallelMin = 1024;
constexpr long kParallelBuild = 4096;
// Candidates tested at once, without branches, in the pair search.
constexpr uint32_t kWindow = 4;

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
    auto moved2 = [&](long i) {
      const double dx = x[3 * i] - r[3 * i], dy = x[3 * i + 1] - r[3 * i + 1],
                   dz = x[3 * i + 2] - r[3 * i + 2];
      return dx * dx + dy * dy + dz * dz;
    };
    return parallel_max(n, kParallelMin, 0.0, moved2, &sim.scene.particle_cuts) > limit;
  }

  void rebuild(Simulation& sim) {
    const auto& p = sim.scene.particles;
    const size_t n = p.size();
    const long nl = long(n);
    // (The particle loops below take the pieces of the engines' particle loops: each thread
    // the positions it wrote last.)
    const std::vector<long>* cuts = &sim.scene.particle_cuts;

    // 1. Cell keys (coordinates start at 1, so that "coordinate - 1" never borrows): each
    // piece's lowest corner and largest radius, then its keys, marking a particle outside the
    // grid.
    Vec3 piece_lo[ThreadTeam::kMaxThreads];
    double piece_r[ThreadTeam::kMaxThreads];
    const int pieces = parallel_pieces(nl, kParallelBuild, [&](int q, long b, long e) {
      Vec3 l = Vec3::Constant(std::numeric_limits<double>::infinity());
      double r = 0;
      for (long i = b; i < e; ++i) l = l.cwiseMin(p.pos[size_t(i)]), r = std::max(r, p.radius[size_t(i)]);
      piece_lo[q] = l, piece_r[q] = r;
    }, cuts);
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
    double r_max = 0;
    for (int q = 0; q < pieces; ++q) lo = lo.cwiseMin(piece_lo[q]), r_max = std::max(r_max, piece_r[q]);
    skin_ = skin_ratio_ * r_max;
    const double reach = sim.reach() + skin_;
    const double h = 2 * r_max + reach;  // a listed pair is never more than one cell apart
    const double inv_h = 1 / h;
    lo -= Vec3::Constant(h);
    key_.resize(n);
    long piece_bad[ThreadTeam::kMaxThreads];  // each piece's first particle outside the grid
    parallel_pieces(nl, kParallelBuild, [&](int q, long b, long e) {
      long bad = nl;
      for (long i = b; i < e; ++i) {
        const Vec3 x = (p.pos[size_t(i)] - lo) * inv_h;
        const int64_t cx = int64_t(x.x()), cy = int64_t(x.y()), cz = int64_t(x.z());
        if (cx >= kMaxCell || cy >= kMaxCell || cz >= kMaxCell) bad = std::min(bad, i);
        else key_[size_t(i)] = pack(cx, cy, cz);
      }
      piece_bad[q] = bad;
    }, cuts);
    const long bad = *std::min_element(piece_bad, piece_bad + pieces);
    if (bad < nl)
      throw Error("scene too wide for the cell grid (particle " + std::to_string(bad) + " is " +
                      format_number((p.pos[size_t(bad)] - lo).norm()) + " m from the others)",
                  "collider.linked_cells",
                  "particles flew far apart; remove escaped ones or use a larger skin");
    if (order_.size() != n) {
      order_.resize(n);
      std::iota(order_.begin(), order_.end(), 0u);
    }
    sort_order();

    // 2. Occupied cells, and the particles' data in cell order.
    cell_key_.clear();
    cell_start_.clear();
    // (Padded with kWindow lanes that never touch anything, for the fixed-size windows below.)
    for (auto* v : {&sx_, &sy_, &sz_, &sr_}) {
      v->resize(n + kWindow);
      std::fill(v->begin() + long(n), v->end(), std::numeric_limits<double>::quiet_NaN());
    }
    for (size_t k = 0; k < n; ++k) {
      const uint64_t key = key_[order_[k]];
      if (k == 0 || key != cell_key_.back()) cell_key_.push_back(key), cell_start_.push_back(uint32_t(k));
    }
    parallel_for(nl, kParallelBuild, [&](long k) {
      const uint32_t i = order_[size_t(k)];
      sx_[size_t(k)] = p.pos[i].x(), sy_[size_t(k)] = p.pos[i].y(), sz_[size_t(k)] = p.pos[i].z();
      sr_[size_t(k)] = p.radius[i];
    });
    cell_start_.push_back(uint32_t(n));
    const long nc = long(cell_key_.size());
    // A sentinel cell (no particles, a key above any real one), so that the cursors below
    // need no bounds checks.
    cell_key_.push_back(std::numeric_limits<uint64_t>::max());

    // 3. Columns: runs of cells with the same (x, y); each column's 4 forward neighbour columns
    // (x, y+1), (x+1, y-1), (x+1, y), (x+1, y+1) by a cursor per direction (ncol: none, an
    // empty column at the sentinel).
    col_cell_.clear();
    col_key_.clear();
    for (long c = 0; c < nc; ++c) {
      const uint64_t ck = cell_key_[size_t(c)] >> kBits;
      if (col_key_.empty() || ck != col_key_.back()) col_key_.push_back(ck), col_cell_.push_back(uint32_t(c));
    }
    const long ncol = long(col_key_.size());
    col_cell_.push_back(uint32_t(nc));
    col_cell_.push_back(uint32_t(nc));
    col_key_.push_back(std::numeric_limits<uint64_t>::max());
    col_nbr_.resize(size_t(4 * ncol));
    {
      const uint64_t dy = 1, dx = uint64_t(1) << kBits;  // in column-key units
      const uint64_t toward[4] = {dy, dx - dy, dx, dx + dy};
      size_t cur[4] = {0, 0, 0, 0};
      for (long c = 0; c < ncol; ++c)
        for (int d = 0; d < 4; ++d) {
          const uint64_t want = col_key_[size_t(c)] + toward[d];
          while (col_key_[cur[d]] < want) ++cur[d];
          col_nbr_[size_t(4 * c + d)] = col_key_[cur[d]] == want ? uint32_t(cur[d]) : uint32_t(ncol);
        }
    }

    // 4. Half-shell search, column by column: each cell against its own particles, the next
    // cell of its column, and the cells z-1 .. z+1 of the 4 neighbour columns.
    const int threads = n > size_t(kParallelMin) ? ThreadTeam::threads() : 1;
    found_.resize(size_t(threads));
    const uint64_t dy1 = uint64_t(1) << kBits, dx1 = uint64_t(1) << (2 * kBits);
    const uint64_t column[4] = {dy1, dx1 - dy1, dx1, dx1 + dy1};  // in cell-key units
    // (The threads take the columns in chunks of 64 as they come.)
    std::atomic<long> next_column{0};
    auto search = [&](int thread) {
      // Pairs found, as positions in cell order (mapped to particles at the end).
      auto& mine = found_[size_t(thread)];
      size_t cnt = 0;
      const uint64_t* const keys = cell_key_.data();
      const double *const sx = sx_.data(), *const sy = sy_.data(), *const sz = sz_.data(),
                   *const sr = sr_.data();
      // Particle a against the candidates b0 .. b1 - 1 (consecutive in cell order): a fixed
      // window of kWindow candidates without branches (a range here holds 0 to 3 particles, so
      // loops over it mispredict more than they work; padding lanes fail the test), a loop for
      // the rare rest. Every candidate is written, and counted if it is a pair.
      auto window = [&](uint32_t a, uint32_t b0, uint32_t b1) {
        if (mine.size() < cnt + kWindow + (b1 - b0)) mine.resize(2 * (cnt + kWindow + (b1 - b0)));
        std::pair<uint32_t, uint32_t>* const out = mine.data();
        const double ax = sx[a], ay = sy[a], az = sz[a], ra = sr[a] + reach;
        for (uint32_t q = 0; q < kWindow; ++q) {
          const uint32_t b = b0 + q;
          const double dx = ax - sx[b], dy = ay - sy[b], dz = az - sz[b], cut = ra + sr[b];
          out[cnt] = {a, b};
          cnt += size_t((b < b1) & (dx * dx + dy * dy + dz * dz <= cut * cut));
        }
        for (uint32_t b = b0 + kWindow; b < b1; ++b) {
          const double dx = ax - sx[b], dy = ay - sy[b], dz = az - sz[b], cut = ra + sr[b];
          out[cnt] = {a, b};
          cnt += size_t(dx * dx + dy * dy + dz * dz <= cut * cut);
        }
      };
      for (long from = 0; (from = next_column.fetch_add(64, std::memory_order_relaxed)) < ncol;)
      for (long col = from; col < std::min(ncol, from + 64); ++col) {
        // A cursor per neighbour column, at its first cell. Keys beyond a column's last cell
        // belong to later columns and are larger than any key of it: they stop the cursors.
        size_t cursor[4];
        for (int d = 0; d < 4; ++d) cursor[d] = col_cell_[col_nbr_[size_t(4 * col + d)]];
        for (uint32_t c = col_cell_[size_t(col)]; c < col_cell_[size_t(col) + 1]; ++c) {
          const uint64_t key = keys[c];
          const uint32_t a0 = cell_start_[c], a1 = cell_start_[c + 1];
          // The rest of its own cell and the next cell of its column are consecutive.
          const uint32_t own_end = keys[c + 1] == key + 1 ? cell_start_[c + 2] : a1;
          uint32_t b0[4], b1[4];
          for (int d = 0; d < 4; ++d) {
            // Cells with keys in [from, to] (3 consecutive keys at most). The cursor moves by
            // zero or one cell nearly always: steps without branches, a loop for longer jumps.
            const uint64_t from = key + column[d] - 1, to = key + column[d] + 1;
            size_t it = cursor[d];
            it += keys[it] < from;
            it += keys[it] < from;
            while (keys[it] < from) ++it;
            cursor[d] = it;
            size_t end = it;
            end += keys[end] <= to;
            end += keys[end] <= to;
            end += keys[end] <= to;
            b0[d] = cell_start_[it], b1[d] = cell_start_[end];
          }
          for (uint32_t a = a0; a < a1; ++a) {
            window(a, a + 1, own_end);
            for (int d = 0; d < 4; ++d) window(a, b0[d], b1[d]);
          }
        }
      }
      mine.resize(cnt);
      // Cell-order positions to particles, (i < j).
      for (auto& pr : mine) {
        const uint32_t i = order_[pr.first], j = order_[pr.second];
        pr = {std::min(i, j), std::max(i, j)};
      }
    };
    ThreadTeam::instance().run(threads, search);

    // 5. Counting sort by first, then by second within each first (short runs).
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
    ref_.resize(n);
    parallel_for(nl, kParallelBuild, [&](long i) { ref_[size_t(i)] = p.pos[size_t(i)]; }, cuts);
    // Renumber after the first build (a scene read from a file or built by aggregation comes
    // in no spatial order), then every sort_every builds.
    if (sort_every_ && sort_allowed_ && builds_ % sort_every_ == 0) sort_pending_ = true;
    ++builds_;
  }

  // Sorts order_ by key_, stably from the previous order (particles of one cell keep their
  // order): an insertion sort while particles moved little (O(N) then); past a budget of moves
  // (a translating aggregate: a particle that crosses a slab of cells jumps a whole slab in
  // this order) an LSD radix sort.
  void sort_order() {
    const size_t n = order_.size();
    size_t work = 0;
    const size_t budget = n / 2 + 1024;
    for (size_t k = 1; k < n && work <= budget; ++k) {
      const uint32_t v = order_[k];
      const uint64_t kv = key_[v];
      size_t q = k;
      while (q > 0 && key_[order_[q - 1]] > kv) order_[q] = order_[q - 1], --q, ++work;
      order_[q] = v;
    }
    if (work > budget) radix_sort_order();
  }

  // The cell coordinates packed densely (as many bits per axis as the largest one needs:
  // about 24 in all for 10^5 grains), then 12 bits per counting pass, each stable.
  void radix_sort_order() {
    constexpr int kDigit = 12;
    const size_t n = order_.size();
    const uint64_t mask = (uint64_t(1) << kBits) - 1;
    uint64_t mx = 0, my = 0, mz = 0;
    for (const uint64_t k : key_)
      mx = std::max(mx, k >> (2 * kBits)), my = std::max(my, (k >> kBits) & mask), mz = std::max(mz, k & mask);
    const int by = std::bit_width(my), bz = std::bit_width(mz);
    const int bits = std::bit_width(mx) + by + bz;
    dense_.resize(n), dense_tmp_.resize(n), order_tmp_.resize(n);
    for (size_t k = 0; k < n; ++k) {
      const uint64_t key = key_[order_[k]];
      dense_[k] = ((key >> (2 * kBits)) << (by + bz)) | (((key >> kBits) & mask) << bz) | (key & mask);
    }
    std::vector<uint32_t> count(size_t(1) << kDigit);
    for (int shift = 0; shift < bits; shift += kDigit) {
      std::fill(count.begin(), count.end(), 0u);
      const uint64_t digit = (uint64_t(1) << kDigit) - 1;
      for (size_t k = 0; k < n; ++k) ++count[(dense_[k] >> shift) & digit];
      uint32_t sum = 0;
      for (auto& c : count) sum += c, c = sum - c;  // exclusive prefix sums: each digit's start
      for (size_t k = 0; k < n; ++k) {
        const uint32_t to = count[(dense_[k] >> shift) & digit]++;
        dense_tmp_[to] = dense_[k], order_tmp_[to] = order_[k];
      }
      dense_.swap(dense_tmp_), order_.swap(order_tmp_);
    }
  }

  // Renumbers the particles into the cell order of the last build (new k = old order_[k]).
  void renumber(Simulation& sim) {
    sort_pending_ = false;
    auto& p = sim.scene.particles;
    if (order_.size() != p.size()) return;
    p.permute(order_, permute_scratch_);
    sim.scene.pairs.renumber(order_, p.size());
    auto& r = permute_scratch_.vec3;  // (permute() leaves its buffers free for reuse)
    r.resize(ref_.size());
    for (size_t k = 0; k < order_.size(); ++k) r[k] = ref_[order_[k]];
    ref_.swap(r);
    dense_tmp_.resize(key_.size());
    for (size_t k = 0; k < order_.size(); ++k) dense_tmp_[k] = key_[order_[k]];
    key_.swap(dense_tmp_);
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
  std::vector<uint64_t> key_, cell_key_, col_key_;
  std::vector<uint32_t> order_, cell_start_, col_cell_, col_nbr_;
  std::vector<uint64_t> dense_, dense_tmp_;  // radix sort (and renumbering) scratch
  std::vector<uint32_t> order_tmp_;
  Particles::PermuteScratch permute_scratch_;  // renumbering reuses its buffers
  std::vector<size_t> count_;
  std::vector<double> sx_, sy_, sz_, sr_;  // positions and radii in cell order (padded)
  std::vector<PairVec> found_;
  PairVec pairs_;  // the sorted list handed to PairList::rebuild_from
};

const Registrar reg{EnginePlugin{
    "collider.linked_cells", EngineKind::Collider,
    "Linked cells with a Verlet skin: lists pairs whose surface gap is at most reach + skin "
    "and rebuilds only when a particle has moved more than skin/2 since the last build. "
    "Optionally renumbers the particles into cell order after the first build and every "
    "sort_every builds (memory locality for large scenes; particle indices then change during "
    "the run).",
    {real("skin", "1", 0.1, 0, 10,
          "Verlet skin in units of the largest particle radius (larger: fewer rebuilds, longer lists)"),
     integer("sort_every", 0, 0, 1e9,
             "renumber particles into cell order after the first list build and every this many "
             "builds (0: never); needs the collider before the laws and the integrator in the "
             "engine list")},
    [](const Params& p) { return std::make_unique<LinkedCells>(p); }}};

}  // namespace
}  // namespace agglo
