// Velocity Verlet with the elastic linear spring: energy error after a collision converges at
// second order in dt; linear momentum is conserved; angular momentum about the origin (orbital
// plus spin) is conserved to round-off in an off-centre collision.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"

using namespace agglo;

namespace {

constexpr double kR = 1e-7, kRho = 1000, kK = 50;  // m, kg/m^3, N/m

struct Collision {
  double rel_energy_error;  // |E_end - E_0| / E_0 after the spheres separated
  double restitution;       // separation speed / approach speed along x
  double momentum_error;    // |P_end - P_0| / (m v)
  double v1_before, v1_after;
  uint64_t contact_steps;
};

Vec3 momentum(const Particles& p) {
  Vec3 s = Vec3::Zero();
  for (size_t i = 0; i < p.size(); ++i) s += p.mass[i] * p.vel[i];
  return s;
}

// Head-on collision of two unequal spheres, dt = contact_time / steps_per_contact. Out of
// contact the energy is exact; the error comes from the two steps in which the force switches
// on and off. Its O(dt^2) constant depends on where within those steps that happens (the
// phases), so both phases are kept the same for every dt: the first touch is placed at
// `phase` of a step, and steps_per_contact = N + 1/2 puts the separation half a step later in
// its step. (With equal entry and exit phases, the time symmetry of Verlet cancels the
// O(dt^2) terms and the error is third order: that special case is not the one tested.)
Collision head_on(double steps_per_contact, double v = 1.0, double phase = 0.37) {
  Simulation sim;
  auto& p = sim.scene.particles;
  const double r1 = kR, r2 = 0.8 * kR;
  p.add_sphere(Vec3(-r1, 0, 0), r1, kRho);
  p.add_sphere(Vec3(r2, 0, 0), r2, kRho);
  const double m1 = p.mass[0], m2 = p.mass[1], mu = m1 * m2 / (m1 + m2);
  const double tc = M_PI * std::sqrt(mu / kK);
  sim.scene.dt = tc / steps_per_contact;
  // Velocities in the centre-of-mass frame plus a drift, approach speed v.
  p.vel[0] = Vec3(v * m2 / (m1 + m2) + 0.3 * v, 0.1 * v, 0);
  p.vel[1] = Vec3(-v * m1 / (m1 + m2) + 0.3 * v, 0.1 * v, 0);
  // Open a gap that closes after one contact time of free flight plus `phase` of a step.
  const double t_touch = tc + phase * sim.scene.dt;
  p.pos[0].x() -= v * m2 / (m1 + m2) * t_touch;
  p.pos[1].x() += v * m1 / (m1 + m2) * t_touch;
  sim.add(Registry::instance().make_engine("collider.brute_force", {{"skin", 0.2 * kR}}));
  sim.add(Registry::instance().make_engine("law.linear_spring", {{"stiffness", kK}, {"damping", 0.0}}));
  sim.add(Registry::instance().make_engine("integrator.velocity_verlet", {{"check_every", 1.0}}));

  sim.measure_energy();
  const double e0 = sim.scene.energy.total();
  const Vec3 p0 = momentum(p);
  Collision c{};
  c.v1_before = p.vel[0].x() - 0.3 * v;
  // Free flight for one contact time, the contact (one contact time), then one more.
  c.contact_steps = 0;
  const uint64_t total = uint64_t(3 * steps_per_contact);  // flight, contact, flight
  for (uint64_t s = 0; s < total; ++s) {
    sim.step();
    c.contact_steps += sim.scene.pairs.bonded_count() > 0;
  }
  REQUIRE(sim.scene.pairs.bonded_count() == 0);  // separated again
  sim.measure_energy();
  c.rel_energy_error = std::fabs(sim.scene.energy.total() - e0) / e0;
  c.restitution = (p.vel[1].x() - p.vel[0].x()) / v;
  c.momentum_error = (momentum(p) - p0).norm() / (m1 * v);
  c.v1_after = p.vel[0].x() - 0.3 * v;
  return c;
}

Vec3 angular_momentum(const Particles& p) {
  Vec3 l = Vec3::Zero();
  for (size_t i = 0; i < p.size(); ++i)
    l += p.mass[i] * p.pos[i].cross(p.vel[i]) + p.inertia[i] * p.angvel[i];
  return l;
}

}  // namespace

TEST_CASE("elastic head-on collision: energy error converges at second order", "[integrator]") {
  const int base = 16;
  std::vector<Collision> runs;
  std::vector<double> spc;  // steps per contact
  for (int k = 0; k < 4; ++k) spc.push_back((base << k) + 0.5);
  for (double n : spc) runs.push_back(head_on(n));
  for (size_t k = 0; k < runs.size(); ++k) {
    const auto& c = runs[k];
 INFO("steps per contact " << spc[k] << ": energy error " << c.rel_energy_error
                              << ", restitution " << c.restitution);
    // A real bounce: the first sphere reverses (a repulsive law), elastic restitution.
    CHECK(c.v1_before > 0);
    CHECK(c.v1_after < 0);
    CHECK(c.restitution == Approx(1.0).margin(0.02));
    CHECK(double(c.contact_steps) >= spc[k] - 2);
    CHECK(double(c.contact_steps) <= spc[k] + 2);
    CHECK(c.momentum_error < 1e-12);
    CHECK(c.rel_energy_error > 0);  // the error is measured, not zero by construction
  }
  CHECK(runs.back().rel_energy_error < 1e-4);
  CHECK(std::fabs(runs.back().restitution - 1.0) < 1e-3);
  for (size_t k = 1; k < runs.size(); ++k) {
    const double dt_ratio = spc[k] / spc[k - 1];  // ~2
    const double ratio = runs[k - 1].rel_energy_error / runs[k].rel_energy_error;
    const double local = std::log(ratio) / std::log(dt_ratio);
    INFO("dt ratio " << dt_ratio << " -> energy error ratio " << ratio << " (order " << local << ")");
    CHECK(local > 1.8);
    CHECK(local < 2.2);
  }
  // Fitted order over the whole sequence.
  const double order = std::log(runs.front().rel_energy_error / runs.back().rel_energy_error) /
                       std::log(spc.back() / spc.front());
  INFO("fitted order " << order);
  CHECK(order > 1.8);
  CHECK(order < 2.2);
}

TEST_CASE("off-centre collision conserves angular momentum about the origin", "[integrator]") {
  Simulation sim;
  auto& p = sim.scene.particles;
  const double r1 = kR, r2 = 0.6 * kR, v = 2.0;
  const Vec3 centre(3e-7, -2e-7, 1e-7);  // away from the origin: orbital terms matter
  p.add_sphere(Vec3::Zero(), r1, kRho);
  p.add_sphere(Vec3::Zero(), r2, 2 * kRho);
  p.vel[0] = Vec3(0.5 * v, 0.05 * v, 0);
  p.vel[1] = Vec3(-0.5 * v, 0, -0.02 * v);
  p.angvel[0] = Vec3(1e6, -2e6, 3e6);  // spins (rad/s): frictionless law, so they stay
  p.angvel[1] = Vec3(-4e6, 0, 5e5);
  const double m1 = p.mass[0], m2 = p.mass[1], mu = m1 * m2 / (m1 + m2);
  const double tc = M_PI * std::sqrt(mu / kK);
  // Off-centre impact: at first touch the line of centres makes 50 degrees with the relative
  // velocity u; the touch happens after one contact time of free flight.
  const Vec3 u = p.vel[0] - p.vel[1];
  const Vec3 perp = u.unitOrthogonal();
  const double theta = 50 * M_PI / 180;
  const Vec3 n = (std::cos(theta) * u.normalized() + std::sin(theta) * perp).normalized();
  const Vec3 sep = (r1 + r2) * n + u * tc;  // x2 - x1 at t = 0
  p.pos[0] = centre - m2 / (m1 + m2) * sep;
  p.pos[1] = centre + m1 / (m1 + m2) * sep;
  const Vec3 w0 = p.angvel[0], w1 = p.angvel[1];
  sim.scene.dt = tc / 50;
  sim.add(Registry::instance().make_engine("collider.linked_cells", {}));
  sim.add(Registry::instance().make_engine("law.linear_spring", {{"stiffness", kK}}));
  sim.add(Registry::instance().make_engine("integrator.velocity_verlet", {}));

  const Vec3 l0 = angular_momentum(p);
  const Vec3 dir0 = p.vel[0].normalized();
  const double l_scale = m1 * v * centre.norm();  // typical size of the terms
  bool touched = false;
  double max_dev = 0;
  for (int s = 0; s < 400; ++s) {
    sim.step();
    touched = touched || sim.scene.pairs.bonded_count() > 0;
    max_dev = std::max(max_dev, (angular_momentum(p) - l0).norm() / l_scale);
  }
  REQUIRE(touched);
  REQUIRE(sim.scene.pairs.bonded_count() == 0);
  INFO("max relative deviation of L: " << max_dev);
  CHECK(max_dev < 1e-12);
  // The collision deflected the spheres (the test is not a free flight) ...
  CHECK(p.vel[0].normalized().dot(dir0) < 0.95);
  // ... and a frictionless central force exerts no torque: spins unchanged.
  CHECK((p.angvel[0] - w0).norm() <= 1e-12 * w0.norm());
  CHECK((p.angvel[1] - w1).norm() <= 1e-12 * w1.norm());
  // Orientation integrated from the constant spin.
  const Quat want(Eigen::AngleAxisd(400 * sim.scene.dt * w0.norm(), w0.normalized()));
  CHECK(p.orient[0].angularDistance(want) < 1e-9);
}

namespace {

// Three adhesive spheres in contact, spinning and moving: every term of the kicks is non-zero.
void spinning_triplet(Simulation& sim) {
  auto& p = sim.scene.particles;
  const double r = 1e-7, d = 2 * r * (1 - 1e-3);
  p.add_sphere(Vec3(0, 0, 0), r, 1000);
  p.add_sphere(Vec3(d, 0, 0), r, 1000);
  p.add_sphere(Vec3(0.5 * d, 0.8 * d, 0.1 * r), r, 1000);
  p.vel[0] = Vec3(0.3, -0.2, 0.1), p.vel[1] = Vec3(-0.4, 0.1, 0), p.vel[2] = Vec3(0, 0.2, -0.3);
  p.angvel[0] = Vec3(2e6, 0, -1e6), p.angvel[1] = Vec3(0, 3e6, 0), p.angvel[2] = Vec3(-1e6, 1e6, 4e6);
  sim.scene.dt = 2e-12;
  sim.add(Registry::instance().make_engine("collider.linked_cells", {}));
  sim.add(Registry::instance().make_engine("law.adhesive_friction", {}));
  sim.add(Registry::instance().make_engine("integrator.velocity_verlet", {}));
}

struct Snapshot {
  BigVector<Vec3> pos, vel, angvel;
  BigVector<Quat> orient;
  bool operator==(const Snapshot& o) const {
    // Exact comparison: the same bits, not merely close.
    bool same_q = orient.size() == o.orient.size();
    for (size_t i = 0; same_q && i < orient.size(); ++i) same_q = orient[i].coeffs() == o.orient[i].coeffs();
    return pos == o.pos && vel == o.vel && angvel == o.angvel && same_q;
  }
};
Snapshot snapshot(const Particles& p) { return {p.pos, p.vel, p.angvel, p.orient}; }

// Looks at the scene every 7th step, and says so.
class EverySeventh final : public Engine {
 public:
  explicit EverySeventh(std::vector<Snapshot>& seen) : seen_(seen) {}
  EngineKind kind() const override { return EngineKind::Recorder; }
  bool observes(uint64_t step) const override { return step % 7 == 0; }
  void step(Simulation& sim) override {
    if (sim.scene.step % 7 == 0) seen_.push_back(snapshot(sim.scene.particles));
  }
  std::vector<Snapshot>& seen_;
};

// Fails at the start of step `at`, before the integrator moves anything; observes nothing.
class FailAt final : public Engine {
 public:
  explicit FailAt(uint64_t at) : at_(at) {}
  EngineKind kind() const override { return EngineKind::Generic; }
  bool observes(uint64_t) const override { return false; }
  void begin_step(Simulation& sim) override {
    if (sim.scene.step + 1 == at_) throw Error("planned failure", "test");
  }
  void step(Simulation&) override {}
  uint64_t at_;
};

}  // namespace

TEST_CASE("closing kicks left to the next step give the bits of separate steps", "[integrator]") {
  // Reference: single steps (each one settled: Simulation::step outside a run).
  Simulation ref;
  spinning_triplet(ref);
  std::vector<Snapshot> every7;
  for (int s = 1; s <= 60; ++s) {
    ref.step();
    if (s % 7 == 0) every7.push_back(snapshot(ref.scene.particles));
  }
  REQUIRE(ref.scene.pairs.bonded_count() > 0);
  REQUIRE(ref.scene.particles.angvel[0] != Vec3(2e6, 0, -1e6));  // torques acted

  SECTION("one run, observed every 7th step") {
    Simulation sim;
    std::vector<Snapshot> seen;
    spinning_triplet(sim);
    sim.add(std::make_unique<EverySeventh>(seen));
    REQUIRE(sim.run({.steps = 60}) == 60);
    CHECK(snapshot(sim.scene.particles) == snapshot(ref.scene.particles));
    REQUIRE(seen.size() == every7.size());
    for (size_t k = 0; k < seen.size(); ++k) CHECK(seen[k] == every7[k]);
  }
  SECTION("a run that fails mid-way leaves the state of its last complete step") {
    Simulation sim, ref29;
    sim.add(std::make_unique<FailAt>(30));
    spinning_triplet(sim);
    spinning_triplet(ref29);
    for (int s = 0; s < 29; ++s) ref29.step();
    CHECK_THROWS_WITH(sim.run({.steps = 60}), Catch::Contains("planned failure"));
    CHECK(sim.scene.step == 29);
    CHECK(snapshot(sim.scene.particles) == snapshot(ref29.scene.particles));
  }
}

TEST_CASE("a free spinning sphere's orientation follows the exact rotation and stays a unit quaternion",
          "[integrator]") {
  // Half-turns per step of 5e-4 (the Taylor series of the particle pass) and 0.02 (the exact
  // rotation for large turns), 2 x 10^4 steps: round-off only, and the norm's one Newton step
  // per step keeps |q| = 1 to a few ulps.
  for (const double half_turn : {5e-4, 0.02}) {
    INFO("half turn per step " << half_turn);
    Simulation sim;
    sim.scene.dt = 1e-9;
    sim.scene.particles.add_sphere(Vec3(0, 0, 0), 1e-7, 1000);
    const Vec3 w = 2 * half_turn / sim.scene.dt * Vec3(1, -2, 2).normalized();
    sim.scene.particles.angvel[0] = w;
    sim.add(Registry::instance().make_engine("integrator.velocity_verlet", {}));
    const int steps = 20000;
    RunOptions o;
    o.steps = steps;
    sim.run(o);
    const Quat& q = sim.scene.particles.orient[0];
    const Quat want(Eigen::AngleAxisd(std::fmod(steps * 2 * half_turn, 4 * M_PI), w.normalized()));
    CHECK(std::abs(q.norm() - 1) < 1e-14);
    CHECK(q.angularDistance(want) < 1e-10);
  }
}
