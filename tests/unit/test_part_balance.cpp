// PartBalance: the cuts stay a valid split of the blocks, and move to where the parts' times
// are equal when the work per block (or a core's speed) differs.
#include <catch2/catch.hpp>

#include "core/part_balance.hpp"

using agglo::PartBalance;

namespace {
// Each part's time for the current cuts when block b costs cost(b).
template <class F>
void evaluate(PartBalance& pb, const std::vector<size_t>& cuts, F cost) {
  for (size_t p = 0; p + 1 < cuts.size(); ++p) {
    double t = 0;
    for (size_t b = cuts[p]; b < cuts[p + 1]; ++b) t += cost(b);
    pb.record(int(p), t);
  }
  pb.rebalance();
}

void check_valid(const std::vector<size_t>& cuts, size_t nb, int parts) {
  REQUIRE(cuts.size() == size_t(parts) + 1);
  CHECK(cuts.front() == 0);
  CHECK(cuts.back() == nb);
  for (int p = 0; p < parts; ++p) CHECK(cuts[size_t(p) + 1] > cuts[size_t(p)]);  // >= 1 block each
}
}  // namespace

TEST_CASE("part balance starts even and stays even for uniform work", "[balance]") {
  PartBalance pb;
  for (int k = 0; k < 100; ++k) evaluate(pb, pb.cuts(40, 2), [](size_t) { return 1.0; });
  const auto& c = pb.cuts(40, 2);
  check_valid(c, 40, 2);
  CHECK(c[1] == 20);
}

TEST_CASE("part balance moves the cuts to equal times", "[balance]") {
  const int parts = GENERATE(2, 3, 4);
  const size_t nb = 200;
  INFO(parts << " parts");
  // The first quarter of the blocks costs 4 times the rest (contacts slipping there).
  auto cost = [&](size_t b) { return b < nb / 4 ? 4.0 : 1.0; };
  PartBalance pb;
  for (int k = 0; k < 40 * PartBalance::kEvery; ++k) evaluate(pb, pb.cuts(nb, parts), cost);
  const auto& c = pb.cuts(nb, parts);
  check_valid(c, nb, parts);
  double lo = 1e300, hi = 0;
  for (int p = 0; p < parts; ++p) {
    double t = 0;
    for (size_t b = c[size_t(p)]; b < c[size_t(p) + 1]; ++b) t += cost(b);
    lo = std::min(lo, t), hi = std::max(hi, t);
  }
  // Equal to within two blocks of the costly kind (each cut is rounded to a block: 8 of the
  // 350 units in all).
  CHECK(hi - lo <= 8.0 + 1e-9);
  // (Evenly cut, the first part would take 2.3x the others' time for 2 parts.)
}

TEST_CASE("part balance keeps every part a block when blocks are few", "[balance]") {
  PartBalance pb;
  // All the work in the last block: the cuts crowd toward it but each part keeps a block.
  for (int k = 0; k < 20 * PartBalance::kEvery; ++k)
    evaluate(pb, pb.cuts(3, 3), [](size_t b) { return b == 2 ? 100.0 : 0.0; });
  check_valid(pb.cuts(3, 3), 3, 3);
  check_valid(pb.cuts(5, 2), 5, 2);  // the table shrank: the same fractions, valid cuts
}

TEST_CASE("part balance does not follow timing noise smaller than a block", "[balance]") {
  // 41 blocks of equal work: equal times lie halfway between two cuts (20 or 21 blocks for
  // the first part), and each part's time is off by up to +-1 % at random (a shared machine).
  // Following that noise would flip the cut at nearly every move, and each move costs the law
  // a recomputation of its particles' owners.
  const size_t nb = 41;
  PartBalance pb;
  uint64_t seed = 12345;
  auto noise = [&] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return 0.01 * (double(seed >> 11) / double(1ull << 53) * 2 - 1);
  };
  int moves = 0;
  std::vector<size_t> last = pb.cuts(nb, 2);
  for (int k = 0; k < 100 * PartBalance::kEvery; ++k) {
    const auto& c = pb.cuts(nb, 2);
    if (c != last) ++moves, last = c;
    for (int p = 0; p < 2; ++p) pb.record(p, double(c[size_t(p) + 1] - c[size_t(p)]) * (1 + noise()));
    pb.rebalance();
  }
  INFO(moves << " moves of the cut in 100 rebalances");
  CHECK(moves <= 2);
  const size_t cut = pb.cuts(nb, 2)[1];
  CHECK((cut == 20 || cut == 21));
}

TEST_CASE("part balance moves a cut by one block when blocks are few", "[balance]") {
  // 5 blocks, the last one short (a small scene's pair table): the even split gives the first
  // part 3 blocks (3 units against 1.3); the cut at 2 gives 2 against 2.3.
  auto cost = [](size_t b) { return b == 4 ? 0.3 : 1.0; };
  PartBalance pb;
  REQUIRE(pb.cuts(5, 2)[1] == 3);
  for (int k = 0; k < 10 * PartBalance::kEvery; ++k) evaluate(pb, pb.cuts(5, 2), cost);
  CHECK(pb.cuts(5, 2)[1] == 2);
}

TEST_CASE("part balance moves a cut when the other core runs slower", "[balance]") {
  // 8 blocks of equal work, the second part's core 1.5 times slower: the even split takes 4
  // against 6 units; equal times lie 2/3 of a block away, and the cut at 5 gives 5 against 4.5.
  PartBalance pb;
  for (int k = 0; k < 10 * PartBalance::kEvery; ++k) {
    const auto& c = pb.cuts(8, 2);
    pb.record(0, double(c[1] - c[0]));
    pb.record(1, 1.5 * double(c[2] - c[1]));
    pb.rebalance();
  }
  CHECK(pb.cuts(8, 2)[1] == 5);
}

TEST_CASE("part balance does not follow timing noise of a percent when blocks are many", "[balance]") {
  // 336 units of 64 pairs (the law at 10^4 grains), equal work, each part's time off by up to
  // +-1 % at random: equal times are always within a percent of the cut, which PartBalance
  // leaves alone (kSlack); a real imbalance of 5 % is still followed.
  const size_t nb = 336;
  uint64_t seed = 99;
  auto noise = [&] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return 0.01 * (double(seed >> 11) / double(1ull << 53) * 2 - 1);
  };
  PartBalance pb;
  int moves = 0;
  std::vector<size_t> last = pb.cuts(nb, 2);
  for (int k = 0; k < 100 * PartBalance::kEvery; ++k) {
    const auto& c = pb.cuts(nb, 2);
    if (c != last) ++moves, last = c;
    for (int p = 0; p < 2; ++p) pb.record(p, double(c[size_t(p) + 1] - c[size_t(p)]) * (1 + noise()));
    pb.rebalance();
  }
  INFO(moves << " moves of the cut in 100 rebalances");
  CHECK(moves <= 2);
  // The second core 10 % slower: the cut moves to within kSlack of equal times.
  for (int k = 0; k < 40 * PartBalance::kEvery; ++k) {
    const auto& c = pb.cuts(nb, 2);
    pb.record(0, double(c[1] - c[0]));
    pb.record(1, 1.1 * double(c[2] - c[1]));
    pb.rebalance();
  }
  const auto& c = pb.cuts(nb, 2);
  const double t0 = double(c[1] - c[0]), t1 = 1.1 * double(c[2] - c[1]);
  CHECK(std::fabs(t0 - t1) / t0 < 2 * PartBalance::kSlack);
}
