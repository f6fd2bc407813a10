// The vectorised common path of law.adhesive_friction (plugins/laws/adhesive_friction/batch.hpp)
// must be the general scalar code's physics, evaluated faster: an aggregate collision that
// creates, breaks and yields contacts gives the same trajectories, contacts and booked energies
// to round-off with vector_path = true and false. And the route of a contact that yielded last
// time (remember_yield) changes no bit.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <map>

#include "core/registry.hpp"
#include "core/simulation.hpp"

using namespace agglo;

namespace {

struct Outcome {
  Particles p;
  size_t bonded = 0;
  std::map<std::string, double> energy;
};

Outcome collide(bool vector_path, bool remember_yield = true) {
  auto& reg = Registry::instance();
  auto bpca = [&](double seed) {
    return std::get<ParticlesPtr>(
        reg.call("build.bpca", {{"n", 300.0}, {"seed", seed}, {"overlap", 0.49e-9}}, nullptr));
  };
  auto start = std::get<ParticlesPtr>(reg.call(
      "build.collision",
      {{"target", bpca(1)}, {"projectile", bpca(2)}, {"v", 39.8}, {"b2", 0.3}, {"seed", 1.0}, {"gap", 2e-9}},
      nullptr));
  Simulation sim;
  sim.scene.particles = *start;
  sim.scene.dt = 1.368e-11;  // 0.05 t_c
  sim.add(reg.make_engine("collider.linked_cells", {{"skin", 0.5}}));
  sim.add(reg.make_engine("law.adhesive_friction",
                          {{"vector_path", vector_path}, {"remember_yield", remember_yield}}));
  sim.add(reg.make_engine("integrator.velocity_verlet", {}));
  RunOptions o;
  o.steps = 3000;  // 41 ns: the projectile has ploughed ~1.6 um into the target
  sim.run(o);
  sim.measure_energy();
  Outcome r;
  r.p = sim.scene.particles;
  r.bonded = sim.scene.pairs.bonded_count();
  for (const auto& c : sim.scene.energy.channels()) r.energy[c.name] = c.value;
  return r;
}

}  // namespace

TEST_CASE("the vectorised contact path gives the scalar path's collision to round-off",
          "[performance][vector]") {
  const Outcome vec = collide(true), ref = collide(false);
  // The run exercises every fallback: contacts formed and broke, springs yielded.
  REQUIRE(ref.energy.at("dissipated.connection") != 0);
  REQUIRE(ref.energy.at("dissipated.rolling") > 0);
  REQUIRE(ref.energy.at("dissipated.sliding") > 0);
  REQUIRE(ref.energy.at("dissipated.twisting") > 0);
  REQUIRE(ref.energy.at("dissipated.viscous") > 0);
  CHECK(vec.bonded == ref.bonded);

  const double r = ref.p.radius[0];
  double dx = 0, dv = 0, vmax = 0;
  for (size_t i = 0; i < ref.p.size(); ++i) {
    dx = std::max(dx, (vec.p.pos[i] - ref.p.pos[i]).norm());
    dv = std::max(dv, (vec.p.vel[i] - ref.p.vel[i]).norm());
    vmax = std::max(vmax, ref.p.vel[i].norm());
  }
  INFO("max position difference " << dx / r << " r, velocity " << dv / vmax << " v_max");
  CHECK(dx < 1e-9 * r);
  CHECK(dv < 1e-9 * vmax);

  // Every booked channel within 1e-9 of the total dissipated energy.
  double scale = 0;
  for (const auto& [name, v] : ref.energy)
    if (name.rfind("dissipated", 0) == 0) scale += std::abs(v);
  for (const auto& [name, v] : ref.energy) {
    INFO(name << ": vector " << vec.energy.at(name) << ", scalar " << v);
    CHECK(std::abs(vec.energy.at(name) - v) < 1e-9 * scale);
  }
}

// A contact that yielded at its last evaluation goes straight to the batch with the pointer
// corrections; if it does not yield this time, that variant must give it the plain variant's
// bits, or the results would depend on the route (and a restart, which forgets the marks,
// would not continue bit for bit). Both variants compute such a contact by the same
// expressions, but the compiler could round them differently (FMA contraction), as it did for
// one rewrite of the corrections variant.
TEST_CASE("sending yielded contacts straight to the corrections batch changes no bit",
          "[performance][vector]") {
  const Outcome routed = collide(true, true), plain_first = collide(true, false);
  REQUIRE(plain_first.energy.at("dissipated.rolling") > 0);
  REQUIRE(plain_first.energy.at("dissipated.sliding") > 0);
  REQUIRE(routed.bonded == plain_first.bonded);
  const auto& p = routed.p;
  const auto& q = plain_first.p;
  REQUIRE(p.size() == q.size());
  size_t differ = 0;
  for (size_t i = 0; i < p.size(); ++i)
    differ += std::memcmp(p.pos[i].data(), q.pos[i].data(), 3 * sizeof(double)) != 0 ||
              std::memcmp(p.vel[i].data(), q.vel[i].data(), 3 * sizeof(double)) != 0 ||
              std::memcmp(p.angvel[i].data(), q.angvel[i].data(), 3 * sizeof(double)) != 0 ||
              std::memcmp(p.orient[i].coeffs().data(), q.orient[i].coeffs().data(), 4 * sizeof(double)) != 0;
  CHECK(differ == 0);
  for (const auto& [name, v] : plain_first.energy) {
    INFO(name);
    CHECK(std::memcmp(&routed.energy.at(name), &v, sizeof(double)) == 0);
  }
}
