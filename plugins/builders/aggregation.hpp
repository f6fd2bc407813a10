#pragma once
// Ballistic aggregation (BPCA, BCCA) and the geometric helpers the collision set-up shares
// with it: seeded random directions and rotations, and the rigid sweep "how far can set B move
// along d before it touches set A". All randomness comes from one std::mt19937_64 and is
// turned into doubles by hand, so a seed gives bit-identical aggregates with any standard
// library.
#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "core/params.hpp"
#include "core/vec.hpp"

namespace agglo {

struct AggregationOptions {
  size_t n = 1;
  double radius = 1e-7;     // grain radius [m]
  double density = 1000;    // [kg/m^3]
  double overlap = 0;       // centre distance of a new contact is r_i + r_j - overlap [m]
  double clearance = 1e-10; // minimum surface gap to every grain other than the one hit [m]
  uint64_t seed = 1;
};

struct AggregationReport {
  uint64_t lines = 0;     // straight lines drawn
  uint64_t misses = 0;    // lines that touched nothing (redrawn)
  uint64_t rejected = 0;  // first touches that would have come closer than `clearance` to a
                          // second grain (redrawn, so every grain has exactly one new contact)
};

// BPCA: grains arrive one at a time along uniformly random lines and stick at first touch.
// Returns group 0, centred on the centre of mass.
ParticlesPtr build_bpca(const AggregationOptions& o, AggregationReport* report = nullptr);
// BCCA: n = 2^k; equal clusters are paired, the second randomly rotated, and shot at the first
// along a random direction with a random offset; hit-and-stick.
ParticlesPtr build_bcca(const AggregationOptions& o, AggregationReport* report = nullptr);

double uniform01(std::mt19937_64& rng);            // [0, 1), 53 random bits
Vec3 random_direction(std::mt19937_64& rng);       // uniform on the unit sphere
Quat random_rotation(std::mt19937_64& rng);        // uniform on SO(3) (Shoemake 1992)
void perpendicular_basis(const Vec3& d, Vec3& u, Vec3& w);  // u, w, d orthonormal

// Rigid sweep: B (centres pb, radii rb) translates along the unit vector d by t in [0, t_max].
// Returns the smallest t at which some b comes to centre distance r_a + r_b - overlap of some a
// (infinity if none); ia, ib name the touching pair. B must start clear of A.
double sweep_contact(std::span<const Vec3> pa, std::span<const double> ra, std::span<const Vec3> pb,
                     std::span<const double> rb, const Vec3& d,
                     double t_max, double overlap, uint32_t& ia, uint32_t& ib);

}  // namespace agglo
