// The adhesive law's exact energy sums (plugins/laws/adhesive_friction/energy_sums.hpp): the
// same total, bit for bit, in any order and any split into partial sums, where plain double
// sums differ; within half a quantum per term of the exact real sum; any magnitude.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstring>
#include <random>
#include <vector>

#include "plugins/laws/adhesive_friction/energy_sums.hpp"

using agglo::adhesive::ExactSums;
using agglo::adhesive::PairEnergies;
using agglo::adhesive::quanta_per_joule;

namespace {
constexpr double kUnit = 1.6e-17;  // F_c delta_c of two 0.1 um ice grains (J), about

// A step's viscous work, contact by contact: both signs, 15 decades of magnitude.
std::vector<double> step_energies(size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> exponent(-15, 0), mantissa(1, 10);
  std::vector<double> e(n);
  for (auto& x : e) x = (rng() & 1 ? 1 : -0.2) * mantissa(rng) * std::pow(10.0, exponent(rng)) * kUnit;
  return e;
}

ExactSums exact(const std::vector<double>& e, double per_joule) {
  ExactSums s;
  for (double x : e) {
    PairEnergies p;
    p.viscous = x;
    s.add(p, per_joule);
  }
  return s;
}

double plain(const std::vector<double>& e) {
  double s = 0;
  for (double x : e) s += x;
  return s;
}
}  // namespace

TEST_CASE("exact energy sums do not depend on the order or the split of the additions", "[energy]") {
  const double pj = quanta_per_joule(kUnit);
  std::vector<double> e = step_energies(100000, 7);
  const ExactSums forward = exact(e, pj);
  std::vector<double> reversed(e.rbegin(), e.rend()), shuffled = e;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937_64(11));
  CHECK(exact(reversed, pj).viscous == forward.viscous);
  CHECK(exact(shuffled, pj).viscous == forward.viscous);
  // Split into parts at random cuts (threads), each summed alone, then merged.
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<size_t> cuts = {0, e.size()};
    for (int k = 0; k < 3; ++k) cuts.push_back(rng() % e.size());
    std::sort(cuts.begin(), cuts.end());
    ExactSums merged;
    for (size_t p = 0; p + 1 < cuts.size(); ++p)
      merged.add(exact(std::vector<double>(e.begin() + long(cuts[p]), e.begin() + long(cuts[p + 1])), pj));
    REQUIRE(merged.viscous == forward.viscous);
  }
  // The data are such that plain double sums do depend on the order (else this proves little).
  const double a = plain(e), b = plain(reversed), c = plain(shuffled);
  CHECK((std::memcmp(&a, &b, sizeof a) != 0 || std::memcmp(&a, &c, sizeof a) != 0));
}

TEST_CASE("exact energy sums are within half a quantum per term of the real sum", "[energy]") {
  const double pj = quanta_per_joule(kUnit);
  const std::vector<double> e = step_energies(100000, 5);
  long double ref = 0;  // 64-bit mantissa: far closer to the real sum than the bound below
  for (double x : e) ref += x;
  const double got = ExactSums::joules(exact(e, pj).viscous, pj);
  const double bound = 0.5 * double(e.size()) / pj + 1e-15 * std::fabs(double(ref));
  CHECK(std::fabs(got - double(ref)) <= bound);
  CHECK(1 / pj < 1e-28);  // the quantum: 2^-40 energy units, ~1.5e-29 J here
}

TEST_CASE("exact energy sums take energies of any magnitude and sign", "[energy]") {
  const double pj = quanta_per_joule(kUnit);
  for (double units : {1e-12, 1.0, 3e4, 1e7, 1e12}) {  // beyond 2^22 units: past 64 bits of quanta
    INFO(units << " energy units");
    for (double sign : {1.0, -1.0}) {
      ExactSums s;
      PairEnergies p;
      p.connection = sign * units * kUnit;
      s.add(p, pj);
      s.add(p, pj);
      CHECK(ExactSums::joules(s.connection, pj) == Approx(2 * sign * units * kUnit).epsilon(1e-12).margin(1 / pj));
    }
  }
}
