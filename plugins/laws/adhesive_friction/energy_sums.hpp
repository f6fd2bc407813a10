#pragma once
// law.adhesive_friction: the energies an evaluation books, summed exactly. Each contribution
// is rounded to a whole number of quanta (2^-40, about 10^-12, of the energy unit F_c delta_c
// of the smallest pair: 3.6e-29 J for ice grains of 0.1 um; docs/physics.md has what the
// rounding adds up to) and the whole numbers are added as integers.
// Integer addition is associative, so the sums do not depend on the order of the additions:
// not on the number of threads, on where the parts are cut, nor on which lanes of a vectorised
// batch a contact took. The parts can then be cut anywhere, and still book the energies a
// serial loop would.
#include <cmath>
#include <cstdint>

namespace agglo::adhesive {

// What one pair books in one evaluation (J), per mechanism.
struct PairEnergies {
  double connection = 0, rolling = 0, sliding = 0, twisting = 0, viscous = 0;
};

// Quanta per joule for the energy unit of the smallest pair.
inline double quanta_per_joule(double energy_unit) { return 0x1p40 / energy_unit; }

// The quanta of a vectorised batch's lanes (each lane's count is below 2^51, so their sum
// fits in 64 bits).
struct BatchQuanta {
  int64_t rolling = 0, sliding = 0, twisting = 0, viscous = 0;
};

struct ExactSums {
  __int128 connection = 0, rolling = 0, sliding = 0, twisting = 0, viscous = 0;

  // e (J) in quanta, rounded to nearest (any magnitude: 128 bits hold 2^87 energy units).
  static __int128 quanta(double e, double per_joule) {
    const double q = std::nearbyint(e * per_joule);
    return std::fabs(q) < 0x1p62 ? __int128(int64_t(q)) : __int128(q);
  }
  // (Most of a pair's five energies are zero in most evaluations.)
  void add(const PairEnergies& e, double per_joule) {
    if (e.connection != 0) connection += quanta(e.connection, per_joule);
    if (e.rolling != 0) rolling += quanta(e.rolling, per_joule);
    if (e.sliding != 0) sliding += quanta(e.sliding, per_joule);
    if (e.twisting != 0) twisting += quanta(e.twisting, per_joule);
    if (e.viscous != 0) viscous += quanta(e.viscous, per_joule);
  }
  void add(const BatchQuanta& q) {
    rolling += q.rolling, sliding += q.sliding, twisting += q.twisting, viscous += q.viscous;
  }
  void add(const ExactSums& o) {
    connection += o.connection, rolling += o.rolling, sliding += o.sliding;
    twisting += o.twisting, viscous += o.viscous;
  }
  static double joules(__int128 q, double per_joule) { return double(q) / per_joule; }
};

}  // namespace agglo::adhesive
