// Parallel loops must not change results: the production loop (linked_cells +
// adhesive_friction + velocity_verlet) on a collision large enough for every parallel path
// (> 4096 particles and pairs) gives bit-identical positions, velocities, spins, contacts and
// energy ledger on 1 and 2 threads, with and without renumbering the particles into cell order.
#include <catch2/catch.hpp>

#include <cstring>
#include <omp.h>

#include "core/registry.hpp"
#include "core/simulation.hpp"

using namespace agglo;

namespace {

ParticlesPtr collision(double n) {
  auto& reg = Registry::instance();
  const double delta0 = 0.49e-9;  // about the JKR equilibrium overlap of two 0.1 um ice grains
  auto bpca = [&](double seed) {
    return std::get<ParticlesPtr>(reg.call("build.bpca", {{"n", n}, {"seed", seed}, {"overlap", delta0}}, nullptr));
  };
  auto r = reg.call("build.collision",
                    {{"target", bpca(1)}, {"projectile", bpca(2)}, {"v", 39.8}, {"b2", 0.5}, {"seed", 1.0},
                     {"gap", 2e-9}},
                    nullptr);
  return std::get<ParticlesPtr>(r);
}

struct Result {
  Particles p;
  BigVector<uint32_t> first, second;
  BigVector<uint8_t> bonded;
  double total = 0, dissipated = 0;
  std::vector<double> channels;  // each step's dissipated energies (run: ledger_from)
};

// `steps` steps on `threads` threads; with `ledger_from` > 0, the first `ledger_from` steps run
// on one thread, and then each step's bookings are kept alone (Result::channels, per step).
Result run(const Particles& start, int threads, double sort_every, int steps, int ledger_from = 0) {
  omp_set_num_threads(ledger_from > 0 ? 1 : threads);
  auto& reg = Registry::instance();
  Simulation sim;
  sim.scene.particles = start;
  sim.scene.dt = 1.368e-11;
  sim.add(reg.make_engine("collider.linked_cells", {{"skin", 0.1}, {"sort_every", sort_every}}));
  sim.add(reg.make_engine("law.adhesive_friction", {}));
  sim.add(reg.make_engine("integrator.velocity_verlet", {}));
  RunOptions o;
  o.steps = uint64_t(ledger_from > 0 ? ledger_from : steps);
  sim.run(o);
  std::vector<double> booked;
  if (ledger_from > 0) {
    omp_set_num_threads(threads);
    o.steps = 1;
    for (int k = ledger_from; k < steps; ++k) {
      for (auto& c : sim.scene.energy.channels())
        if (c.kind == EnergyKind::Dissipated) c.value = 0;
      sim.run(o);
      for (const auto& c : sim.scene.energy.channels())
        if (c.kind == EnergyKind::Dissipated) booked.push_back(c.value);
    }
  }
  sim.measure_energy();
  Result r;
  r.p = sim.scene.particles;
  r.first = sim.scene.pairs.first, r.second = sim.scene.pairs.second, r.bonded = sim.scene.pairs.bonded;
  r.total = sim.scene.energy.total();
  r.dissipated = sim.scene.energy.total(EnergyKind::Dissipated);
  r.channels = booked;
  omp_set_num_threads(omp_get_num_procs());
  return r;
}

template <class V>
bool same_bits(const V& a, const V& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
}

void require_identical(const Result& a, const Result& b) {
  REQUIRE(same_bits(a.p.pos, b.p.pos));
  REQUIRE(same_bits(a.p.vel, b.p.vel));
  REQUIRE(same_bits(a.p.angvel, b.p.angvel));
  REQUIRE(same_bits(a.p.orient, b.p.orient));
  REQUIRE(same_bits(a.p.force, b.p.force));
  REQUIRE(same_bits(a.p.torque, b.p.torque));
  REQUIRE(a.first == b.first);
  REQUIRE(a.second == b.second);
  REQUIRE(a.bonded == b.bonded);
  REQUIRE(std::memcmp(&a.total, &b.total, sizeof(double)) == 0);
  REQUIRE(std::memcmp(&a.dissipated, &b.dissipated, sizeof(double)) == 0);
  REQUIRE(same_bits(a.channels, b.channels));
}

}  // namespace

TEST_CASE("1 and 2 threads give bit-identical collisions", "[performance][threads]") {
  const auto start = collision(3000);  // 6000 grains, ~6000 contacts: every loop is parallel
  REQUIRE(start->size() == 6000);
  const int steps = 400;  // several list rebuilds (the aggregates approach at 39.8 m/s)
  SECTION("particles in build order") {
    const Result one = run(*start, 1, 0, steps), two = run(*start, 2, 0, steps);
    REQUIRE(one.bonded.size() > 4096);
    require_identical(one, two);
  }
  SECTION("renumbered into cell order every 2 list builds") {
    const Result one = run(*start, 1, 2, steps), two = run(*start, 2, 2, steps);
    require_identical(one, two);
    // Renumbering changes particle indices, not the physics: same contact count, and the same
    // energies to round-off (sums are taken in a different order).
    const Result plain = run(*start, 1, 0, steps);
    size_t b1 = 0, b2 = 0;
    for (auto b : one.bonded) b1 += b;
    for (auto b : plain.bonded) b2 += b;
    CHECK(b1 == b2);
    CHECK(one.total == Approx(plain.total).epsilon(1e-9));
  }
  SECTION("each step's dissipated energies, per mechanism, on 1, 2 and 3 threads") {
    // Added to a run's total, a difference in the last bits of one step's sum is lost; here
    // each of 10 steps of the compaction is booked alone. The parts' cuts fall inside the law's
    // blocks of pairs, so this holds only because the energies are summed exactly
    // (plugins/laws/adhesive_friction/energy_sums.hpp).
    const Result one = run(*start, 1, 0, 210, 200), two = run(*start, 2, 0, 210, 200),
                 three = run(*start, 3, 0, 210, 200);
    REQUIRE(one.channels.size() == 10 * 5);
    CHECK(one.dissipated > 0);
    require_identical(one, two);
    require_identical(one, three);
  }
  SECTION("a particle count whose halves end inside a vector (2 x 3001 grains)") {
    // A piece of a vectorised loop that ended off a multiple of the vector's width would take
    // its last grains in the scalar remainder, which rounds differently (core/parallel.hpp).
    const auto odd = collision(3001);
    const Result one = run(*odd, 1, 0, steps), two = run(*odd, 2, 0, steps);
    require_identical(one, two);
  }
}
