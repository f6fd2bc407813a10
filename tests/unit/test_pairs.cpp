// PairList: carried state, bonded pairs, renumbering, CSR incident lists.
#include <catch2/catch.hpp>

#include <algorithm>
#include <random>

#include "core/pairs.hpp"
#include "core/particles.hpp"

using namespace agglo;
using P = std::pair<uint32_t, uint32_t>;

namespace {
struct Tagged {
  int tag = -1;  // -1: default-constructed (a new pair)
  int flips = 0;
  uint32_t a = 0, b = 0;  // the particles this state was made for, as (first, second)
  void flip() { ++flips, std::swap(a, b); }
};
struct Plain {
  double x = 0;
};

std::vector<P> pairs_of(const PairList& pl) {
  std::vector<P> v;
  for (size_t k = 0; k < pl.size(); ++k) v.emplace_back(pl.first[k], pl.second[k]);
  return v;
}

// Checks offsets/incident against a direct scan.
void check_csr(const PairList& pl, size_t n) {
  REQUIRE(pl.offsets().size() == n + 1);
  REQUIRE(pl.incident().size() == 2 * pl.size());
  CHECK(pl.offsets().front() == 0);
  CHECK(pl.offsets().back() == 2 * pl.size());
  for (uint32_t i = 0; i < n; ++i) {
    std::vector<uint32_t> want;
    for (uint32_t k = 0; k < pl.size(); ++k)
      if (pl.first[k] == i || pl.second[k] == i) want.push_back(k);
    std::vector<uint32_t> got(pl.incident().begin() + pl.offsets()[i],
                              pl.incident().begin() + pl.offsets()[i + 1]);
    INFO("particle " << i);
    CHECK(got == want);  // ascending, complete
  }
}
}  // namespace

TEST_CASE("rebuild keeps pairs sorted and carries state of surviving pairs", "[pairs]") {
  PairList pl;
  pl.rebuild({{2, 3}, {0, 1}, {1, 4}, {0, 1}}, 5);  // unsorted, duplicated
  REQUIRE(pairs_of(pl) == std::vector<P>{{0, 1}, {1, 4}, {2, 3}});
  CHECK(pl.bonded == BigVector<uint8_t>{0, 0, 0});
  const uint64_t g = pl.generation();

  auto& s = pl.state<Tagged>("law");
  REQUIRE(s.size() == 3);
  for (size_t k = 0; k < 3; ++k) s[k].tag = int(10 * pl.first[k] + pl.second[k]);
  pl.state<Plain>("other")[2].x = 7.5;  // pair (2,3)

  pl.rebuild({{0, 1}, {0, 2}, {2, 3}, {3, 4}}, 5);  // (1,4) dropped, (0,2), (3,4) new
  CHECK(pl.generation() == g + 1);
  REQUIRE(pairs_of(pl) == std::vector<P>{{0, 1}, {0, 2}, {2, 3}, {3, 4}});
  auto& t = pl.state<Tagged>("law");
  REQUIRE(t.size() == 4);
  CHECK(t[0].tag == 1);    // (0,1) carried
  CHECK(t[1].tag == -1);   // (0,2) new: default state
  CHECK(t[2].tag == 23);   // (2,3) carried
  CHECK(t[3].tag == -1);   // (3,4) new
  auto& o = pl.state<Plain>("other");
  CHECK(o[2].x == 7.5);
  CHECK(o[0].x == 0);
  check_csr(pl, 5);

  // Same key, another type: refused.
  CHECK_THROWS_AS(pl.state<Plain>("law"), Error);
}

TEST_CASE("bonded pairs survive a rebuild that does not list them", "[pairs]") {
  PairList pl;
  pl.rebuild({{0, 1}, {1, 2}, {2, 3}}, 4);
  auto& s = pl.state<Tagged>("law");
  s[1].tag = 12;
  s[2].tag = 23;
  pl.bonded[1] = 1;  // (1,2) bonded
  REQUIRE(pl.bonded_count() == 1);

  pl.rebuild({{0, 3}}, 4);  // the collider no longer sees (1,2): it must stay
  REQUIRE(pairs_of(pl) == std::vector<P>{{0, 3}, {1, 2}});
  CHECK(pl.bonded == BigVector<uint8_t>{0, 1});
  CHECK(pl.bonded_count() == 1);
  auto& t = pl.state<Tagged>("law");
  CHECK(t[0].tag == -1);
  CHECK(t[1].tag == 12);  // state of the bonded pair kept
  check_csr(pl, 4);

  // Once unbonded, a rebuild without it drops it.
  pl.bonded[1] = 0;
  pl.rebuild({{0, 3}}, 4);
  CHECK(pairs_of(pl) == std::vector<P>{{0, 3}});
  // A bonded pair that the collider also lists is not duplicated.
  pl.bonded[0] = 1;
  pl.rebuild({{0, 3}, {0, 1}}, 4);
  CHECK(pairs_of(pl) == std::vector<P>{{0, 1}, {0, 3}});
  CHECK(pl.bonded == BigVector<uint8_t>{0, 1});
}

TEST_CASE("renumber follows Particles::permute and flips swapped pairs", "[pairs]") {
  const size_t n = 6;
  Particles parts;
  for (size_t i = 0; i < n; ++i) parts.add(Vec3(double(i), 0, 0), 1.0, 1.0, 1.0, int32_t(i));
  PairList pl;
  pl.rebuild({{0, 1}, {0, 5}, {1, 2}, {2, 4}, {3, 5}}, n);
  auto& s = pl.state<Tagged>("law");
  for (size_t k = 0; k < pl.size(); ++k) {
    s[k].tag = int(10 * pl.first[k] + pl.second[k]);
    s[k].a = pl.first[k], s[k].b = pl.second[k];  // old indices, as (first, second)
  }
  pl.bonded = {1, 0, 1, 0, 1};
  const uint64_t g = pl.generation();

  const std::vector<uint32_t> order = {5, 3, 0, 4, 1, 2};  // new k holds old order[k]
  parts.permute(order);
  pl.renumber(order, n);
  CHECK(pl.generation() == g + 1);

  std::vector<uint32_t> new_of(n);
  for (uint32_t k = 0; k < n; ++k) new_of[order[k]] = k;
  auto& t = pl.state<Tagged>("law");
  REQUIRE(t.size() == 5);
  std::vector<int> tags;
  for (size_t k = 0; k < pl.size(); ++k) {
    INFO("pair " << k << " = (" << pl.first[k] << ", " << pl.second[k] << ")");
    REQUIRE(pl.first[k] < pl.second[k]);
    if (k) CHECK(P(pl.first[k - 1], pl.second[k - 1]) < P(pl.first[k], pl.second[k]));
    // The state follows its pair: its old particles are now these two (group = old index).
    const int32_t gi = parts.group[pl.first[k]], gj = parts.group[pl.second[k]];
    CHECK(t[k].tag == 10 * std::min(gi, gj) + std::max(gi, gj));
    // flip() exactly when the old first became the new second; then (a, b) is (first, second).
    const bool swapped = new_of[uint32_t(std::min(gi, gj))] > new_of[uint32_t(std::max(gi, gj))];
    CHECK(t[k].flips == (swapped ? 1 : 0));
    CHECK(new_of[t[k].a] == pl.first[k]);
    CHECK(new_of[t[k].b] == pl.second[k]);
    // bonded follows the pair
    const int old_tag = 10 * std::min(gi, gj) + std::max(gi, gj);
    CHECK(pl.bonded[k] == ((old_tag == 1 || old_tag == 12 || old_tag == 35) ? 1 : 0));
    tags.push_back(t[k].tag);
  }
  std::sort(tags.begin(), tags.end());
  CHECK(tags == std::vector<int>{1, 5, 12, 24, 35});
  // At least one pair of this permutation swaps (so the flip check is not vacuous).
  int flips = 0;
  for (auto& x : t) flips += x.flips;
  CHECK(flips > 0);
  check_csr(pl, n);
}

TEST_CASE("CSR incident lists on a random table", "[pairs]") {
  std::mt19937 rng(3);
  const uint32_t n = 50;
  std::vector<P> pairs;
  std::uniform_int_distribution<uint32_t> pick(0, n - 1);
  for (int k = 0; k < 300; ++k) {
    uint32_t i = pick(rng), j = pick(rng);
    if (i == j) continue;
    pairs.emplace_back(std::min(i, j), std::max(i, j));
  }
  PairList pl;
  pl.rebuild(pairs, n + 3);  // particles without pairs at the end
  check_csr(pl, n + 3);
  pl.clear();
  CHECK(pl.size() == 0);
  CHECK(pl.state<Plain>("x").empty());
}

TEST_CASE("in-place remap of a rebuild equals the copying remap", "[pairs]") {
  // Random rebuild patterns: old states kept in order, some dropped, new ones inserted, the
  // table shrinking or growing; runs of drops and inserts as long as 40 (states shifted far
  // both ways in one remap).
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const size_t old = rng() % 300;
    std::vector<int64_t> from;
    for (size_t o = 0; o < old;) {
      const int run = 1 + int(rng() % (trial % 2 ? 40 : 4));
      switch (rng() % 3) {
        case 0: for (int q = 0; q < run && o < old; ++q) from.push_back(int64_t(o++)); break;  // kept
        case 1: o += size_t(run); break;                                                        // dropped
        default: for (int q = 0; q < run; ++q) from.push_back(-1);                             // new
      }
    }
    INFO("trial " << trial << ": " << old << " -> " << from.size() << " states");
    PairState<Tagged> copy, in_place;
    for (size_t o = 0; o < old; ++o) {
      Tagged t;
      t.tag = int(o);
      copy.data.push_back(t), in_place.data.push_back(t);
    }
    copy.remap(from, nullptr);
    in_place.remap_ascending(from);
    REQUIRE(in_place.data.size() == from.size());
    for (size_t k = 0; k < from.size(); ++k) {
      REQUIRE(copy.data[k].tag == (from[k] < 0 ? -1 : int(from[k])));
      REQUIRE(in_place.data[k].tag == copy.data[k].tag);
    }
  }
}

TEST_CASE("a rebuild merged in parts equals the serial one", "[pairs]") {
  // Random old tables (some pairs bonded, each with a state naming its pair) rebuilt from random
  // new lists, serially and in parts of particles (given as the collider gives them, one part
  // per thread; some parts empty); then unsorted input, which the parts refuse and the serial
  // merge sorts.
  std::mt19937_64 rng(5);
  const uint32_t n = 60;
  auto random_pairs = [&](size_t count) {
    std::vector<P> v;
    for (size_t c = 0; c < count; ++c) {
      const uint32_t i = uint32_t(rng() % n), j = uint32_t(rng() % n);
      if (i != j) v.emplace_back(std::min(i, j), std::max(i, j));
    }
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    return v;
  };
  for (int trial = 0; trial < 100; ++trial) {
    const std::vector<P> old = random_pairs(rng() % 200), fresh = random_pairs(rng() % 200);
    std::vector<long> parts = {0};
    for (int q = 1 + int(rng() % 4); q > 0; --q) parts.push_back(long(rng() % (n + 1)));
    parts.push_back(n);
    std::sort(parts.begin(), parts.end());
    INFO("trial " << trial << ": " << old.size() << " -> " << fresh.size() << " pairs, " << parts.size() - 1 << " parts");
    PairList serial, in_parts;
    for (PairList* pl : {&serial, &in_parts}) {
      pl->rebuild(old, n);
      auto& st = pl->state<Tagged>("t");
      for (size_t k = 0; k < pl->size(); ++k) {
        pl->bonded[k] = uint8_t(k % 3 == 0);
        st[k].tag = int(k), st[k].a = pl->first[k], st[k].b = pl->second[k];
      }
    }
    std::vector<P> a = fresh, b = fresh;
    serial.rebuild_from(a, n);
    in_parts.rebuild_from(b, n, &parts);
    REQUIRE(pairs_of(in_parts) == pairs_of(serial));
    REQUIRE(in_parts.bonded == serial.bonded);
    const auto &s1 = serial.state<Tagged>("t"), &s2 = in_parts.state<Tagged>("t");
    for (size_t k = 0; k < serial.size(); ++k) {
      REQUIRE(s2[k].tag == s1[k].tag);
      if (s1[k].tag >= 0) REQUIRE((s1[k].a == serial.first[k] && s1[k].b == serial.second[k]));
    }
  }
  PairList pl;
  std::vector<P> unsorted = {{3, 4}, {0, 1}, {1, 2}};
  const std::vector<long> parts = {0, 2, 5};
  pl.rebuild_from(unsorted, 5, &parts);
  CHECK(pairs_of(pl) == std::vector<P>{{0, 1}, {1, 2}, {3, 4}});
}

TEST_CASE("a renumbering in parts equals the serial one", "[pairs]") {
  // Random tables (states naming their pairs, some bonded) renumbered by random permutations,
  // serially and in random parts of the new indices: the same table, bonded flags and states,
  // each state flipped where its pair's particles swapped roles.
  std::mt19937_64 rng(8);
  const uint32_t n = 50;
  for (int trial = 0; trial < 100; ++trial) {
    std::vector<P> v;
    for (size_t c = rng() % 150; c > 0; --c) {
      const uint32_t i = uint32_t(rng() % n), j = uint32_t(rng() % n);
      if (i != j) v.emplace_back(std::min(i, j), std::max(i, j));
    }
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    std::vector<uint32_t> order(n);
    for (uint32_t k = 0; k < n; ++k) order[k] = k;
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<long> parts = {0};
    for (int q = 1 + int(rng() % 4); q > 0; --q) parts.push_back(long(rng() % (n + 1)));
    parts.push_back(n);
    std::sort(parts.begin(), parts.end());
    INFO("trial " << trial << ": " << v.size() << " pairs, " << parts.size() - 1 << " parts");
    PairList serial, in_parts;
    for (PairList* pl : {&serial, &in_parts}) {
      pl->rebuild(v, n);
      auto& st = pl->state<Tagged>("t");
      for (size_t k = 0; k < pl->size(); ++k) {
        pl->bonded[k] = uint8_t(k % 3 == 0);
        st[k].tag = int(k), st[k].a = pl->first[k], st[k].b = pl->second[k];
      }
    }
    serial.renumber(order, n);
    in_parts.renumber(order, n, &parts);
    REQUIRE(pairs_of(in_parts) == pairs_of(serial));
    REQUIRE(in_parts.bonded == serial.bonded);
    const auto &s1 = serial.state<Tagged>("t"), &s2 = in_parts.state<Tagged>("t");
    for (size_t k = 0; k < serial.size(); ++k) {
      REQUIRE(s2[k].tag == s1[k].tag);
      REQUIRE(s2[k].flips == s1[k].flips);
      // The state's particles, renamed, are the pair's (a flip swapped them where needed).
      std::vector<uint32_t> inverse(n);
      for (uint32_t q = 0; q < n; ++q) inverse[order[q]] = q;
      REQUIRE((inverse[s2[k].a] == in_parts.first[k] && inverse[s2[k].b] == in_parts.second[k]));
    }
  }
}
