// Linked-cell collider with a Verlet skin. Pairs whose surface gap is at most reach + skin
// are listed; the list stays valid until some particle has moved more than skin/2 since the
// last build, so most steps cost one O(N) displacement check (a branch-free max over the
// particles). Cells are kept as a sorted array of packed cell keys, so memory follows the
// particles, not the size of the domain.
//
// A rebuild (docs/performance-history.md, tenth pass) runs in parts, one per thread, each
// owning a range of particle indices (a slab of cells once the particles are renumbered into
// cell order):
//  1. every particle's cell key; the particle order sorted by key, starting from the previous
//     build's order: each part its stretch (particles move little between builds, so an
//     insertion sort is O(N); a radix sort when many cross cells, as a translating aggregate's
//     do), then the stretches merged where they interleave (cell_order.hpp);
//  2. the occupied cells as (key, first position in cell order) runs and the columns of cells
//     (same x, y), and the particles' positions and radii copied in cell order (contiguous
//     reads in the pair search);
//  3. each column's 4 forward neighbour columns;
//  4. for every cell of a part's columns, its own particles and those of the 13 forward
//     neighbour cells (the half shell: the next cell of its own column, and 3 consecutive keys
//     in each neighbour column, found by a cursor per neighbour column), so every candidate
//     pair is tested once (with AVX-512, four candidates in one vector test: pairs_of);
//  5. the pairs ordered by (first, second) with a counting sort, each part those whose first
//     particle it owns, handed to PairList::rebuild_from already sorted and in those parts.
// Optionally (sort_every > 0) the particles themselves are renumbered into cell order after the
// first build and then every sort_every builds, so that the pairs' particles are close in
// memory (Particles::permute + PairList::renumber, in the same parts, at the start of a step,
// before any other engine looks at the step).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"
#include "plugins/colliders/cell_order.hpp"

#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__BMI2__)
#include <immintrin.h>
#define AGGLO_SEARCH_AVX512 1
#endif

namespace agglo {
namespace {

// Below this many particles a rebuild (or a renumbering) runs in one part: more parts would
// cost more in thread wake-ups than they save.
constexpr long kParallelMin = 1024;
// Candidates tested at once, without branches, in the pair search.
constexpr uint32_t kWindow = 4;

using PairVec = std::vector<std::pair<uint32_t, uint32_t>>;

// The pairs of particle a (a position in cell order) among the candidates of the 5 ranges
// [b0[d], b1[d]) (consecutive in cell order), written as (a, b) at out[cnt], ...; returns the
// new count. x, y, z, r: positions and radii in cell order, padded with kWindow lanes that
// fail every test. A range here holds 0 to 3 particles, so loops over it mispredict more than
// they work: each range is a fixed window of kWindow candidates without branches, then a loop
// for the rare rest. With AVX-512 a window is one vector test whose hits are compressed into
// place (one store, whatever their count); without, every candidate is written and counted if
// it is a pair. (The same test either way: the compiler contracts the scalar sum of squares
// into these two fused multiply-adds.)
inline size_t pairs_of(uint32_t a, const uint32_t* b0, const uint32_t* b1, double reach, const double* x,
                       const double* y, const double* z, const double* r,
                       std::pair<uint32_t, uint32_t>* out, size_t cnt) {
  const double ax = x[a], ay = y[a], az = z[a], ra = r[a] + reach;
#ifdef AGGLO_SEARCH_AVX512
  const __m256d vx = _mm256_set1_pd(ax), vy = _mm256_set1_pd(ay), vz = _mm256_set1_pd(az),
                vr = _mm256_set1_pd(ra);
  // (a, b + w) as pairs in memory: a in the low half of each 64-bit lane.
  const __m256i step = _mm256_setr_epi64x(0, int64_t(1) << 32, int64_t(2) << 32, int64_t(3) << 32);
#endif
  for (int d = 0; d < 5; ++d) {
    const uint32_t b = b0[d], e = b1[d];
#ifdef AGGLO_SEARCH_AVX512
    const __m256d dx = _mm256_sub_pd(vx, _mm256_loadu_pd(x + b));
    const __m256d dy = _mm256_sub_pd(vy, _mm256_loadu_pd(y + b));
    const __m256d dz = _mm256_sub_pd(vz, _mm256_loadu_pd(z + b));
    const __m256d cut = _mm256_add_pd(vr, _mm256_loadu_pd(r + b));
    const __m256d d2 = _mm256_fmadd_pd(dz, dz, _mm256_fmadd_pd(dy, dy, _mm256_mul_pd(dx, dx)));
    const __mmask8 hit = __mmask8(_mm256_cmp_pd_mask(d2, _mm256_mul_pd(cut, cut), _CMP_LE_OQ) &
                                  _bzhi_u32(0xF, e - b));
    const __m256i lanes = _mm256_add_epi64(_mm256_set1_epi64x(int64_t((uint64_t(b) << 32) | a)), step);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + cnt), _mm256_maskz_compress_epi64(hit, lanes));
    cnt += size_t(__builtin_popcount(hit));
#else
    for (uint32_t w = 0; w < kWindow; ++w) {
      const double dx = ax - x[b + w], dy = ay - y[b + w], dz = az - z[b + w], cut = ra + r[b + w];
      out[cnt] = {a, b + w};
      cnt += size_t((b + w < e) & (dx * dx + dy * dy + dz * dz <= cut * cut));
    }
#endif
    for (uint32_t k = b + kWindow; k < e; ++k) {
      const double dx = ax - x[k], dy = ay - y[k], dz = az - z[k], cut = ra + r[k];
      out[cnt] = {a, k};
      cnt += size_t(dx * dx + dy * dy + dz * dz <= cut * cut);
    }
  }
  return cnt;
}

class LinkedCells final : public Engine {
 public:
  explicit LinkedCells(const Params& p)
      : skin_ratio_(p.real("skin")), sort_every_(uint64_t(p.integer("sort_every"))) {}
  EngineKind kind() const override { return EngineKind::Collider; }

  void setup(Simulation& sim) override {
    // Renumbering particles at the start of a step is safe only if no law or integrator has
    // begun the step before us (it would have begun it with the old numbering).
    // The particle pass's check of how far particles moved is this step's if no engine
    // before us in the list can move particles in its step() (a user's function can).
    sort_allowed_ = true, pass_check_valid_ = true;
    for (const auto& e : sim.engines()) {
      if (e.get() == this) break;
      if (e->kind() == EngineKind::Law || e->kind() == EngineKind::Integrator) sort_allowed_ = false;
      if (e->kind() == EngineKind::Recorder || e->kind() == EngineKind::Generic) pass_check_valid_ = false;
    }
  }

  void begin_step(Simulation& sim) override {
    if (sort_pending_) renumber(sim);
  }

  // The per-step check, made in the particle pass: the largest squared displacement since
  // the last build in each piece.
  void observe_piece(const Simulation& sim, int piece, long b, long e) override {
    if (ref_.size() == sim.scene.particles.size()) moved2_[piece] = max_moved2(sim.scene.particles, b, e);
  }

  void step(Simulation& sim) override {
    // After a restore the pair table is the checkpoint's: the list of the build that ref_ is
    // the positions of.
    if (adopt_pairs_) adopt_pairs_ = false, generation_ = sim.scene.pairs.generation();
    if (needs_rebuild(sim)) rebuild(sim);
  }

  // Checkpoints: what decides when lists are built and particles renumbered, and into which
  // order (the positions at the last build, the build count, a renumbering due and the cell
  // order), so that a resumed run builds and renumbers at the steps of the run it continues,
  // with its bits. (Without it the resumed run would build at once and count builds afresh.)
  std::string save_state() const override {
    if (ref_.empty()) return {};  // no list built yet: a resumed run builds as this one will
    std::string b(kStateTag);
    auto put = [&b](const void* data, size_t bytes) { b.append(static_cast<const char*>(data), bytes); };
    const uint64_t n = ref_.size(), m = cell_order_.order.size();
    const uint8_t pending = sort_pending_;
    put(&builds_, sizeof builds_), put(&pending, 1);
    put(&n, sizeof n), put(ref_.data(), n * sizeof(Vec3));
    put(&m, sizeof m), put(cell_order_.order.data(), m * sizeof(uint32_t));
    return b;
  }
  void load_state(const std::string& bytes) override {
    if (bytes.empty()) return;  // a checkpoint of an older version: the restored build stands
    size_t at = 0;
    auto get = [&](void* data, size_t size) {
      if (bytes.size() - at < size) throw Error("collider state truncated", "collider.linked_cells");
      std::memcpy(data, bytes.data() + at, size), at += size;
    };
    char tag[sizeof kStateTag - 1];
    get(tag, sizeof tag);
    if (std::memcmp(tag, kStateTag, sizeof tag) != 0) throw Error("collider state of an unknown format", "collider.linked_cells");
    uint64_t builds = 0, n = 0, m = 0;
    uint8_t pending = 0;
    get(&builds, sizeof builds), get(&pending, 1);
    get(&n, sizeof n);
    if (n > bytes.size() / sizeof(Vec3)) throw Error("collider state truncated", "collider.linked_cells");
    BigVector<Vec3> ref(n);
    get(ref.data(), n * sizeof(Vec3));
    get(&m, sizeof m);
    if (m > bytes.size() / sizeof(uint32_t)) throw Error("collider state truncated", "collider.linked_cells");
    std::vector<uint32_t> order(m);
    get(order.data(), m * sizeof(uint32_t));
    builds_ = builds, sort_pending_ = pending != 0;
    ref_.swap(ref);
    cell_order_.order.swap(order);
    adopt_pairs_ = true;
  }

 private:
  bool needs_rebuild(const Simulation& sim) const {
    const auto& p = sim.scene.particles;
    if (ref_.size() != p.size() || sim.scene.pairs.generation() != generation_) return true;
    const double limit = 0.25 * skin_ * skin_;  // (skin/2)^2
    const int pieces = sim.pass_pieces();
    if (pieces > 0 && pass_check_valid_) return *std::max_element(moved2_, moved2_ + pieces) > limit;
    // No pass since the last step (the initial evaluation), or one that may be stale.
    return max_moved2(p, 0, long(p.size())) > limit;
  }

  // The largest squared displacement of the particles [b, e) since the last build.
  double max_moved2(const Particles& p, long b, long e) const {
    const double* x = p.pos.data()->data();
    const double* r = ref_.data()->data();
    double m = 0;
    for (long i = b; i < e; ++i) {
      const double dx = x[3 * i] - r[3 * i], dy = x[3 * i + 1] - r[3 * i + 1],
                   dz = x[3 * i + 2] - r[3 * i + 2];
      m = std::max(m, dx * dx + dy * dy + dz * dz);
    }
    return m;
  }

  // A rebuild runs in parts, one per thread (one part below kParallelMin particles). Part q
  // owns the particles [bound_[q], bound_[q + 1]): the cuts of the engines' particle loops,
  // whose data that thread wrote last. Since the particles are renumbered into cell order, a
  // part is nearly a slab of cells: it sorts, bins and searches its own particles and orders
  // the pairs whose first particle it owns, so that little data moves between cores. The
  // result does not depend on the parts.
  void rebuild(Simulation& sim) {
    const auto& p = sim.scene.particles;
    const size_t n = p.size();
    set_parts(long(n), sim.scene.particle_cuts);
    const double reach = cell_keys(p, sim.reach());
    auto& cells = cell_order_;
    if (cells.order.size() != n) {
      cells.order.resize(n);
      std::iota(cells.order.begin(), cells.order.end(), 0u);
    }
    cells.prepare(n);
    each_part([&](int, long b, long e) { cells.sort_stretch(key_, grid_max_, size_t(b), size_t(e)); });
    cells.merge_stretches(key_, bound_);
    bin(p);
    link_columns();
    search(reach);
    order_pairs();
    sim.scene.pairs.rebuild_from(pairs_, n, parts_ > 1 ? &bound_ : nullptr);
    generation_ = sim.scene.pairs.generation();
    ref_.resize(n);
    each_part([&](int, long b, long e) { std::copy(p.pos.begin() + b, p.pos.begin() + e, ref_.begin() + b); });
    // Renumber after the first build (a scene read from a file or built by aggregation comes
    // in no spatial order), then every sort_every builds.
    if (sort_every_ && sort_allowed_ && builds_ % sort_every_ == 0) sort_pending_ = true;
    ++builds_;
  }

  // 1. Cell keys (coordinates start at 1, so that "coordinate - 1" never borrows): each part's
  // corners and largest radius, then its keys, marking a particle outside the grid. Returns
  // the listing distance beyond touching: the law's reach plus the skin.
  double cell_keys(const Particles& p, double law_reach) {
    const long n = long(p.size());
    Vec3 part_lo[ThreadTeam::kMaxThreads], part_hi[ThreadTeam::kMaxThreads];
    double part_r[ThreadTeam::kMaxThreads];
    each_part([&](int q, long b, long e) {
      Vec3 l = Vec3::Constant(std::numeric_limits<double>::infinity()), u = -l;
      double r = 0;
      for (long i = b; i < e; ++i) {
        const Vec3& x = p.pos[size_t(i)];
        l = l.cwiseMin(x), u = u.cwiseMax(x), r = std::max(r, p.radius[size_t(i)]);
      }
      part_lo[q] = l, part_hi[q] = u, part_r[q] = r;
    });
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    double r_max = 0;
    for (int q = 0; q < parts_; ++q)
      lo = lo.cwiseMin(part_lo[q]), hi = hi.cwiseMax(part_hi[q]), r_max = std::max(r_max, part_r[q]);
    skin_ = skin_ratio_ * r_max;
    const double reach = law_reach + skin_;
    const double h = 2 * r_max + reach;  // a listed pair is never more than one cell apart
    const double inv_h = 1 / h;
    lo -= Vec3::Constant(h);
    key_.resize(size_t(n));
    long part_bad[ThreadTeam::kMaxThreads];  // each part's first particle outside the grid
    each_part([&](int q, long b, long e) {
      long bad = n;
      for (long i = b; i < e; ++i) {
        const Vec3 x = (p.pos[size_t(i)] - lo) * inv_h;
        const int64_t cx = int64_t(x.x()), cy = int64_t(x.y()), cz = int64_t(x.z());
        if (cx >= cells::kMaxCell || cy >= cells::kMaxCell || cz >= cells::kMaxCell) bad = std::min(bad, i);
        else key_[size_t(i)] = cells::pack(cx, cy, cz);
      }
      part_bad[q] = bad;
    });
    const long bad = *std::min_element(part_bad, part_bad + parts_);
    if (bad < n)
      throw Error("scene too wide for the cell grid (particle " + std::to_string(bad) + " is " +
                      format_number((p.pos[size_t(bad)] - lo).norm()) + " m from the others)",
                  "collider.linked_cells",
                  "particles flew far apart; remove escaped ones or use a larger skin");
    // The largest cell coordinates (the highest corner's, by the same arithmetic as a key).
    const Vec3 top = (hi - lo) * inv_h;
    for (int a = 0; a < 3; ++a) grid_max_[a] = n ? uint64_t(top[a]) : 0;
    return reach;
  }

  // 2. Occupied cells as (key, first position in cell order) and columns (runs of cells with
  // the same x, y) as (column key, first cell), and the particles' data in cell order (padded
  // with kWindow lanes that never touch anything, for the fixed-size windows of the search):
  // each part counts its cells and columns, then writes them after the parts before it.
  void bin(const Particles& p) {
    const size_t n = p.size();
    const uint32_t* const order = cell_order_.order.data();
    for (auto* v : {&sx_, &sy_, &sz_, &sr_}) {
      v->resize(n + kWindow);
      std::fill(v->begin() + long(n), v->end(), std::numeric_limits<double>::quiet_NaN());
    }
    auto key_at = [&](long k) { return key_[order[k]]; };
    each_part([&](int q, long b, long e) {
      long cells = 0, cols = 0;
      uint64_t last = b > 0 ? key_at(b - 1) : 0;
      for (long k = b; k < e; ++k) {
        const uint32_t i = order[k];
        sx_[size_t(k)] = p.pos[i].x(), sy_[size_t(k)] = p.pos[i].y(), sz_[size_t(k)] = p.pos[i].z();
        sr_[size_t(k)] = p.radius[i];
        const uint64_t key = key_[i];
        if (k == 0 || key != last) ++cells, cols += k == 0 || (key >> cells::kBits) != (last >> cells::kBits);
        last = key;
      }
      cells_of_[q + 1] = cells, cols_of_[q + 1] = cols;
    });
    cells_of_[0] = cols_of_[0] = 0;
    for (int q = 0; q < parts_; ++q) cells_of_[q + 1] += cells_of_[q], cols_of_[q + 1] += cols_of_[q];
    const long nc = cells_of_[parts_], ncol = cols_of_[parts_];
    // (Sentinels: a cell with no particles and a key above any real one, so that the search's
    // cursors need no bounds checks, and an empty column at it.)
    cell_key_.resize(size_t(nc) + 1), cell_start_.resize(size_t(nc) + 1);
    col_key_.resize(size_t(ncol) + 1), col_cell_.resize(size_t(ncol) + 2);
    cell_key_[size_t(nc)] = col_key_[size_t(ncol)] = std::numeric_limits<uint64_t>::max();
    cell_start_[size_t(nc)] = uint32_t(n);
    col_cell_[size_t(ncol)] = col_cell_[size_t(ncol) + 1] = uint32_t(nc);
    each_part([&](int q, long b, long e) {
      long c = cells_of_[q], col = cols_of_[q];
      uint64_t last = b > 0 ? key_at(b - 1) : 0;
      for (long k = b; k < e; ++k) {
        const uint64_t key = key_at(k);
        if (k == 0 || key != last) {
          if (k == 0 || (key >> cells::kBits) != (last >> cells::kBits))
            col_key_[size_t(col)] = key >> cells::kBits, col_cell_[size_t(col++)] = uint32_t(c);
          cell_key_[size_t(c)] = key, cell_start_[size_t(c++)] = uint32_t(k);
        }
        last = key;
      }
    });
  }

  // 3. Each column's 4 forward neighbour columns (x, y+1), (x+1, y-1), (x+1, y), (x+1, y+1)
  // by a cursor per direction, which each part starts by a binary search (ncol: none, the
  // empty column at the sentinel).
  void link_columns() {
    const long ncol = cols_of_[parts_];
    col_nbr_.resize(size_t(4 * ncol));
    each_part([&](int q, long, long) {
      const long c0 = cols_of_[q], c1 = cols_of_[q + 1];
      if (c0 == c1) return;
      const uint64_t dy = 1, dx = uint64_t(1) << cells::kBits;  // in column-key units
      const uint64_t toward[4] = {dy, dx - dy, dx, dx + dy};
      size_t cur[4];
      for (int d = 0; d < 4; ++d)
        cur[d] = size_t(std::lower_bound(col_key_.begin(), col_key_.end(), col_key_[size_t(c0)] + toward[d]) -
                        col_key_.begin());
      for (long c = c0; c < c1; ++c)
        for (int d = 0; d < 4; ++d) {
          const uint64_t want = col_key_[size_t(c)] + toward[d];
          while (col_key_[cur[d]] < want) ++cur[d];
          col_nbr_[size_t(4 * c + d)] = col_key_[cur[d]] == want ? uint32_t(cur[d]) : uint32_t(ncol);
        }
    });
  }

  // 4. Half-shell search over each part's columns: each cell against its own particles, the
  // next cell of its column, and the cells z-1 .. z+1 of the 4 neighbour columns, for pairs
  // whose surface gap is at most `reach`. The pairs found, as particles (i < j), grouped by
  // the part that owns i.
  void search(double reach) {
    found_.resize(size_t(parts_)), grouped_.resize(size_t(parts_));
    const uint64_t dy1 = uint64_t(1) << cells::kBits, dx1 = uint64_t(1) << (2 * cells::kBits);
    const uint64_t column[4] = {dy1, dx1 - dy1, dx1, dx1 + dy1};  // in cell-key units
    const uint32_t* const order = cell_order_.order.data();
    each_part([&](int q, long, long) {
      // Pairs found, as positions in cell order (mapped to particles at the end).
      auto& mine = found_[size_t(q)];
      size_t cnt = 0;
      const uint64_t* const keys = cell_key_.data();
      for (long col = cols_of_[q]; col < cols_of_[q + 1]; ++col) {
        // A cursor per neighbour column, at its first cell. Keys beyond a column's last cell
        // belong to later columns and are larger than any key of it: they stop the cursors.
        size_t cursor[4];
        for (int d = 0; d < 4; ++d) cursor[d] = col_cell_[col_nbr_[size_t(4 * col + d)]];
        for (uint32_t c = col_cell_[size_t(col)]; c < col_cell_[size_t(col) + 1]; ++c) {
          const uint64_t key = keys[c];
          const uint32_t a0 = cell_start_[c], a1 = cell_start_[c + 1];
          // The candidate ranges: the rest of its own cell and the next cell of its column
          // (consecutive; range 0, from a + 1), then those of the 4 neighbour columns.
          uint32_t b0[5], b1[5];
          b0[0] = a0, b1[0] = keys[c + 1] == key + 1 ? cell_start_[c + 2] : a1;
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
            b0[d + 1] = cell_start_[it], b1[d + 1] = cell_start_[end];
          }
          // Room for every candidate of the cell's particles (and a window's overhang).
          size_t most = 5 * kWindow;
          for (int d = 0; d < 5; ++d) most += b1[d] - b0[d];
          if (mine.size() < cnt + (a1 - a0) * most) mine.resize(2 * (cnt + (a1 - a0) * most));
          for (uint32_t a = a0; a < a1; ++a) {
            b0[0] = a + 1;
            cnt = pairs_of(a, b0, b1, reach, sx_.data(), sy_.data(), sz_.data(), sr_.data(), mine.data(), cnt);
          }
        }
      }
      // Cell-order positions to particles (i < j), grouped by the part that owns i (stably).
      size_t* const at = group_at_[q];
      std::fill(at, at + parts_ + 1, 0);
      for (size_t k = 0; k < cnt; ++k) {
        const uint32_t i = order[mine[k].first], j = order[mine[k].second];
        mine[k] = {std::min(i, j), std::max(i, j)};
        ++at[owner(mine[k].first) + 1];
      }
      for (int r = 0; r < parts_; ++r) at[r + 1] += at[r];
      auto& grouped = grouped_[size_t(q)];
      grouped.resize(cnt);
      size_t fill[ThreadTeam::kMaxThreads];
      std::copy(at, at + parts_, fill);
      for (size_t k = 0; k < cnt; ++k) grouped[fill[owner(mine[k].first)]++] = mine[k];
    });
  }

  // 5. The pairs ordered by (first, second): each part takes those whose first particle it
  // owns, counting-sorts them by first (the pairs of each thread in turn), then sorts each
  // particle's (short) run by second, into its stretch of pairs_.
  void order_pairs() {
    size_t pairs_of[ThreadTeam::kMaxThreads + 1];
    pairs_of[0] = 0;
    for (int r = 0; r < parts_; ++r) {
      size_t m = 0;
      for (int q = 0; q < parts_; ++q) m += group_at_[q][r + 1] - group_at_[q][r];
      pairs_of[r + 1] = pairs_of[r] + m;
    }
    // (PairList::rebuild_from empties pairs_ and keeps its capacity, to which resize would
    // then fit it exactly: with room to spare, a growing list does not allocate every build.)
    if (pairs_.capacity() < pairs_of[parts_]) pairs_.reserve(pairs_of[parts_] + pairs_of[parts_] / 8);
    pairs_.resize(pairs_of[parts_]);
    per_first_.resize(size_t(parts_));
    each_part([&](int r, long b, long e) {
      auto& start = per_first_[size_t(r)];  // start[i - b]: particle i's next slot
      // (With room to spare, half an equal share: the parts' cuts follow the threads' measured
      // times and move from one build to the next, and an exact fit would allocate each time
      // a part grows.)
      const size_t need = size_t(e - b) + 1;
      if (start.capacity() < need) start.reserve(need + size_t(bound_[size_t(parts_)]) / (2 * size_t(parts_)));
      start.assign(need, 0);
      for (int q = 0; q < parts_; ++q)
        for (size_t k = group_at_[q][r]; k < group_at_[q][r + 1]; ++k) ++start[grouped_[size_t(q)][k].first - size_t(b) + 1];
      start[0] = pairs_of[r];
      for (long i = 0; i < e - b; ++i) start[size_t(i) + 1] += start[size_t(i)];
      for (int q = 0; q < parts_; ++q)
        for (size_t k = group_at_[q][r]; k < group_at_[q][r + 1]; ++k) {
          const auto& pr = grouped_[size_t(q)][k];
          pairs_[start[pr.first - size_t(b)]++] = pr;
        }
      // start[i - b] is now the end of particle i's run; runs start at start[i - b - 1].
      for (long i = 0, r0 = long(pairs_of[r]); i < e - b; r0 = long(start[size_t(i)]), ++i)
        for (long k = r0 + 1; k < long(start[size_t(i)]); ++k)
          for (long w = k; w > r0 && pairs_[size_t(w)].second < pairs_[size_t(w) - 1].second; --w)
            std::swap(pairs_[size_t(w)], pairs_[size_t(w) - 1]);
    });
  }

  // The parts of a rebuild for n particles and the particle loops' cuts (equal parts if they
  // do not fit).
  void set_parts(long n, const std::vector<long>& cuts) {
    parts_ = worth_threads(n, kParallelMin) ? ThreadTeam::threads() : 1;
    const bool given = cuts.size() == size_t(parts_) + 1 && cuts.front() == 0 && cuts.back() == n &&
                       std::is_sorted(cuts.begin(), cuts.end());
    bound_.resize(size_t(parts_) + 1);
    for (int q = 0; q <= parts_; ++q) bound_[size_t(q)] = given ? cuts[size_t(q)] : long((__int128)n * q / parts_);
  }
  // fn(q, begin, end) for every part q, part q on thread q.
  template <class Fn>
  void each_part(const Fn& fn) {
    ThreadTeam::instance().run(parts_, [&](int q) { fn(q, bound_[size_t(q)], bound_[size_t(q) + 1]); });
  }
  // The part that owns particle i.
  int owner(uint32_t i) const {
    int q = 0;
    while (q + 1 < parts_ && long(i) >= bound_[size_t(q) + 1]) ++q;
    return q;
  }

  // Renumbers the particles into the cell order of the last build (new k = old order[k]).
  void renumber(Simulation& sim) {
    sort_pending_ = false;
    auto& p = sim.scene.particles;
    std::vector<uint32_t>& order = cell_order_.order;
    if (order.size() != p.size()) return;
    // In parts of the new indices (the cell order, whose stretches the threads' particles
    // mostly are).
    set_parts(long(p.size()), sim.scene.particle_cuts);
    const std::vector<long>* parts = parts_ > 1 ? &bound_ : nullptr;
    p.permute(order, permute_scratch_, parts);
    sim.scene.pairs.renumber(order, p.size(), parts);
    auto& r = permute_scratch_.vec3;  // (permute() leaves its buffers free for reuse)
    r.resize(ref_.size());
    key_tmp_.resize(key_.size());
    each_part([&](int, long b, long e) {
      for (long k = b; k < e; ++k) r[size_t(k)] = ref_[order[size_t(k)]], key_tmp_[size_t(k)] = key_[order[size_t(k)]];
    });
    ref_.swap(r);
    key_.swap(key_tmp_);
    std::iota(order.begin(), order.end(), 0u);
    generation_ = sim.scene.pairs.generation();
  }

  static constexpr char kStateTag[] = "linked_cells 1\n";  // save_state's format
  double skin_ratio_, skin_ = 0;
  uint64_t sort_every_ = 0, builds_ = 0;
  bool sort_allowed_ = true, sort_pending_ = false, pass_check_valid_ = true;
  bool adopt_pairs_ = false;  // restored from a checkpoint: keep its pair table (step())
  double moved2_[ThreadTeam::kMaxThreads] = {};  // per piece of the particle pass
  BigVector<Vec3> ref_;  // positions at the last build
  uint64_t generation_ = 0;
  // Scratch kept between builds (no allocation once sizes settle).
  std::vector<uint64_t> key_, key_tmp_, cell_key_, col_key_;  // (key_tmp_: renumbering)
  std::vector<uint32_t> cell_start_, col_cell_, col_nbr_;
  cells::CellOrder cell_order_;
  uint64_t grid_max_[3] = {0, 0, 0};  // the largest cell coordinate on each axis
  int parts_ = 1;                     // a rebuild's parts, and their particles
  std::vector<long> bound_;
  // Each part's first cell and first column, and [q][r]: where part q's pairs for part r start.
  long cells_of_[ThreadTeam::kMaxThreads + 1] = {}, cols_of_[ThreadTeam::kMaxThreads + 1] = {};
  size_t group_at_[ThreadTeam::kMaxThreads][ThreadTeam::kMaxThreads + 1] = {};
  Particles::PermuteScratch permute_scratch_;  // renumbering reuses its buffers
  std::vector<double> sx_, sy_, sz_, sr_;  // positions and radii in cell order (padded)
  std::vector<PairVec> found_, grouped_;           // each part's pairs, and grouped by owner
  std::vector<std::vector<size_t>> per_first_;     // each part's counting sort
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
