// Energy ledger closure, momentum conservation, invariance and sub-model switches of
// law.adhesive_friction in dynamic runs (velocity Verlet).
#include <catch2/catch.hpp>
#include <cstdio>
#include <random>

#include "tests/physics/physics_helpers.hpp"

using namespace phys;

namespace {

struct RunResult {
  double closure = 0;  // max_t |E(t) - E(0)| / E_kin(0)
  double e0 = 0, ekin0 = 0;
  std::map<std::string, double> channels;
  size_t bonded0 = 0, bonded = 0;
  Vec3 p0, p1, l0, l1;  // linear and angular momentum (about the origin) after step 1 and at the end
};

Vec3 momentum(const Simulation& s) {
  Vec3 p = Vec3::Zero();
  for (size_t i = 0; i < s.scene.particles.size(); ++i)
    p += s.scene.particles.mass[i] * s.scene.particles.vel[i];
  return p;
}
Vec3 angular_momentum(const Simulation& s) {
  const auto& q = s.scene.particles;
  Vec3 l = Vec3::Zero();
  for (size_t i = 0; i < q.size(); ++i)
    l += q.mass[i] * q.pos[i].cross(q.vel[i]) + q.inertia[i] * q.angvel[i];
  return l;
}

// The energy reference is taken after setup (which evaluates the initial forces): contacts
// present at the law's first evaluation are initial bonds (no connection energy is booked).
RunResult run(Simulation& sim, int steps, int every = 5) {
  RunResult r;
  sim.setup();
  r.e0 = total_energy(sim);
  r.ekin0 = sim.scene.energy.total(agglo::EnergyKind::Kinetic);
  r.bonded0 = sim.scene.pairs.bonded_count();
  r.p0 = momentum(sim), r.l0 = angular_momentum(sim);
  for (int s = 1; s <= steps; ++s) {
    sim.step();
    if (s % every == 0) r.closure = std::max(r.closure, std::abs(total_energy(sim) - r.e0));
  }
  r.closure = std::max(r.closure, std::abs(total_energy(sim) - r.e0)) / r.ekin0;
  for (const auto& c : sim.scene.energy.channels()) r.channels[c.name] = c.value;
  r.bonded = sim.scene.pairs.bonded_count();
  r.p1 = momentum(sim), r.l1 = angular_momentum(sim);
  return r;
}

void print(const char* what, const RunResult& r) {
  std::printf("%s: closure %.3e of E_kin(0) = %.4g F_c delta_c; bonds %zu -> %zu\n", what,
              r.closure, r.ekin0 / jkr_pair().energy_unit, r.bonded0, r.bonded);
  for (const auto& [name, v] : r.channels)
    if (name.rfind("dissipated", 0) == 0)
      std::printf("   %-22s %9.4f F_c delta_c\n", name.c_str(), v / jkr_pair().energy_unit);
}

// Three grains in a line at the equilibrium distance; the end grain is kicked.
std::unique_ptr<Simulation> chain(double dt_over_tc, const Vec3& kick, LawParams law = {},
                                  const Eigen::Matrix3d& rot = Eigen::Matrix3d::Identity(),
                                  const Vec3& shift = Vec3::Zero()) {
  auto sim = make_sim(dt_over_tc * t_c(), law);
  for (int k = 0; k < 3; ++k) add(*sim, rot * Vec3(k * d_eq(), 0, 0) + shift);
  auto& p = sim->scene.particles;
  p.vel[2] = rot * kick;
  p.vel[0] = rot * Vec3(0, -0.1 * kick.y(), 0.05 * kick.norm());  // some 3-d motion
  p.angvel[2] = rot * Vec3(5e6 * kick.norm(), 0, 0);               // spin about the chain: twisting
  // an arbitrary initial orientation (pointers are stored in body frames)
  for (size_t i = 0; i < 3; ++i)
    p.orient[i] = agglo::Quat(rot) * agglo::Quat(Eigen::AngleAxisd(0.3 + i, Vec3(1, 2, 3).normalized()));
  return sim;
}

// A random tree of n grains at the equilibrium distance, hit by one grain at speed v.
std::unique_ptr<Simulation> cluster(int n, double v, double dt_over_tc, LawParams law = {}) {
  auto sim = make_sim(dt_over_tc * t_c(), law);
  const std::vector<Vec3> x = tree(n);
  size_t top = 0;
  for (size_t k = 0; k < x.size(); ++k) {
    add(*sim, x[k]);
    if (x[k].z() > x[top].z()) top = k;
  }
  // projectile: above the topmost grain, a little off-centre, 0.05 r1 gap
  const Vec3 off(0.6 * r1, 0, 0);
  const Vec3 start = x[top] + off + Vec3(0, 0, std::sqrt(4 * r1 * r1 - off.squaredNorm()) + 0.05 * r1);
  add(*sim, start, Vec3(0, 0, -v));
  return sim;
}

}  // namespace

TEST_CASE("ledger closes for a three-grain chain that vibrates, rolls and breaks",
          "[physics][ledger]") {
  {
    auto sim = chain(0.05, Vec3(0, 5, 0));
    const auto r = run(*sim, 20000);
    print("chain, 5 m/s kick, dt = 0.05 t_c", r);
    CHECK(r.closure < 2e-3);  // stated tolerance at dt = 0.05 t_c
    CHECK(r.channels.at("dissipated.rolling") > 0);
  }
  {
    auto sim = chain(0.0125, Vec3(0, 5, 0));
    const auto r = run(*sim, 80000, 20);
    print("chain, 5 m/s kick, dt = 0.0125 t_c", r);
    CHECK(r.closure < 2e-4);  // O(dt^2): 16x tighter at 4x smaller dt
  }
  {
    auto sim = chain(0.05, Vec3(10, 40, 0));
    const auto r = run(*sim, 8000);
    print("chain, 41 m/s kick, dt = 0.05 t_c", r);
    CHECK(r.bonded < r.bonded0);  // it breaks
    CHECK(r.closure < 2e-3);
    CHECK(r.channels.at("dissipated.connection") > 0);
    CHECK(r.channels.at("dissipated.twisting") > 0);
  }
}

TEST_CASE("ledger closes and momentum is conserved for a cluster hit by a grain",
          "[physics][ledger][momentum]") {
  auto sim = cluster(40, 50, 0.05);
  const auto r = run(*sim, 4000);
  print("40-grain cluster hit at 50 m/s, dt = 0.05 t_c", r);
  CHECK(r.bonded0 >= 39);
  CHECK(r.bonded != r.bonded0);  // contacts were made or broken
  CHECK(r.closure < 2e-3);
  const double m = mass(), pscale = m * 50;
  CHECK((r.p1 - r.p0).norm() < 1e-12 * pscale);
  CHECK((r.l1 - r.l0).norm() < 1e-11 * pscale * 20 * r1);
  auto fine = cluster(40, 50, 0.0125);
  const auto rf = run(*fine, 16000, 20);
  print("40-grain cluster hit at 50 m/s, dt = 0.0125 t_c", rf);
  CHECK(rf.closure < 5e-4);
}

TEST_CASE("rotating and translating the whole configuration changes no scalar",
          "[physics][invariance]") {
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(1.1, Vec3(-0.3, 0.5, 0.8).normalized()).toRotationMatrix();
  auto a = chain(0.05, Vec3(10, 40, 0));
  auto b = chain(0.05, Vec3(10, 40, 0), {}, rot, Vec3(3e-7, -2e-7, 5e-7));
  const auto ra = run(*a, 3000), rb = run(*b, 3000);
  REQUIRE(ra.bonded == rb.bonded);
  for (const auto& [name, v] : ra.channels) {
    CAPTURE(name);
    CHECK(rb.channels.at(name) == Approx(v).margin(1e-9 * ra.ekin0));
  }
}

TEST_CASE("every sub-model combination runs; switching one off removes its channel",
          "[physics][switches]") {
  const char* names[] = {"rolling", "sliding", "twisting", "viscous"};
  for (int mask = 0; mask < 17; ++mask) {
    LawParams law;
    bool on[4];
    for (int b = 0; b < 4; ++b) on[b] = mask == 16 ? b == 3 : ((mask >> b) & 1);
    if (mask == 16) law["friction"] = false;  // the frictionless cohesive switch
    else
      for (int b = 0; b < 4; ++b) law[names[b]] = on[b];
    CAPTURE(mask);
    auto sim = chain(0.05, Vec3(10, 40, 0), law);
    const auto r = run(*sim, 2000);
    CHECK(r.closure < 3e-3);
    CHECK(r.channels.count("stored.normal") == 1);
    CHECK(r.channels.count("dissipated.connection") == 1);
    double friction = 0;
    for (int b = 0; b < 4; ++b) {
      CAPTURE(names[b]);
      CHECK(r.channels.count(std::string("dissipated.") + names[b]) == size_t(on[b]));
      if (b < 3) CHECK(r.channels.count(std::string("stored.") + names[b]) == size_t(on[b]));
      if (!on[b]) continue;
      const double d = r.channels.at(std::string("dissipated.") + names[b]);
      CHECK(d >= -1e-9 * r.ekin0);
      if (b < 3) friction += d;
      if (mask == 15 || b == 3) CHECK(d > 0);  // all on: every mechanism dissipates here
    }
    // (rolling alone: the kicked grain slides off freely without yielding the rolling spring)
    if (on[1] || on[2]) CHECK(friction > 0);
  }
}

TEST_CASE("unequal radii: force-free at the analytic equilibrium, ledger and momentum",
          "[physics][polydisperse]") {
  const double est = estar();
  const double radii[3] = {1e-7, 0.6e-7, 1.4e-7};
  auto sim = make_sim(0.05 * t_c(), {});
  double x = 0;
  for (int k = 0; k < 3; ++k) {
    if (k > 0) {
      const double R = radii[k - 1] * radii[k] / (radii[k - 1] + radii[k]);
      x += radii[k - 1] + radii[k] - agglo::jkr::Contact(R, est, surf).delta0;
    }
    sim->scene.particles.add_sphere(Vec3(x, 0, 0), radii[k], rho);
  }
  sim->setup();  // evaluates the initial forces
  const auto& p = sim->scene.particles;
  for (int k = 0; k < 3; ++k) CHECK(p.force[k].norm() < 1e-9 * jkr_pair().Fc);
  CHECK(sim->scene.pairs.bonded_count() == 2);
  auto& q = sim->scene.particles;
  q.vel[0] = Vec3(0, 30, 5);
  q.angvel[2] = Vec3(3e8, 0, 1e8);
  const auto r = run(*sim, 6000);
  print("unequal radii chain, 30 m/s kick", r);
  CHECK(r.closure < 2e-3);
  CHECK((r.p1 - r.p0).norm() < 1e-12 * mass() * 30);
  CHECK((r.l1 - r.l0).norm() < 1e-11 * mass() * 30 * 10 * r1);
}

TEST_CASE("a repeated law evaluation at the same time changes nothing", "[physics][repeat]") {
  auto a = chain(0.05, Vec3(10, 40, 0));
  auto b = chain(0.05, Vec3(10, 40, 0));
  auto& eng = b->engines();
  agglo::Engine* law = eng[1].get();
  REQUIRE(law->name() == "law.adhesive_friction");
  auto& p = b->scene.particles;
  for (int s = 0; s < 3000; ++s) {
    a->step();
    b->begin_step();  // what Simulation::step does before the engines' step()
    eng[0]->step(*b);
    law->step(*b);
    const auto f1 = p.force, t1 = p.torque;
    const double dis1 = b->scene.energy.total(agglo::EnergyKind::Dissipated);
    std::fill(p.force.begin(), p.force.end(), Vec3::Zero());
    std::fill(p.torque.begin(), p.torque.end(), Vec3::Zero());
    law->step(*b);  // again, same scene.time
    for (size_t i = 0; i < p.size(); ++i) {
      CAPTURE(s, i, (p.force[i] - f1[i]).norm() / jkr_pair().Fc, p.force[i].norm() / jkr_pair().Fc);
      REQUIRE((p.force[i] - f1[i]).norm() <= 1e-12 * jkr_pair().Fc);
      REQUIRE((p.torque[i] - t1[i]).norm() <= 1e-12 * jkr_pair().Fc * r1);
    }
    REQUIRE(b->scene.energy.total(agglo::EnergyKind::Dissipated) ==
            Approx(dis1).margin(1e-12 * jkr_pair().energy_unit));
    eng[2]->step(*b);
  }
  a->measure_energy();
  b->measure_energy();
  for (const auto& c : a->scene.energy.channels()) {
    CAPTURE(c.name);
    CHECK(b->scene.energy.value(c.name) == Approx(c.value).margin(1e-9 * jkr_pair().energy_unit));
  }
}

// The law keeps no forces in its contact state: when a contact breaks it rebuilds the last
// evaluation's forces from the state and the positions a step back. The energy it books must
// be the one of the forces the particles actually felt: the stored energy U lost, less the
// work 0.5 dt (f . v_rel + t_i . w_i + t_j . w_j) those forces did in the breaking step (at
// the half-step velocities). Without viscous damping the forces on the two grains are the
// contact's, so the test reads them off the particles the step before the break.
TEST_CASE("the energy booked at a break uses the last evaluation's forces", "[physics][break]") {
  auto sim = make_sim(0.05 * t_c(), {{"viscous", false}});
  add(*sim, Vec3::Zero());
  add(*sim, Vec3(d_eq(), 0, 0), Vec3(15, 6, -4));  // pulled off with a shear
  auto& p = sim->scene.particles;
  p.angvel[0] = Vec3(3e8, -2e8, 1e8);  // twisting and rolling
  p.angvel[1] = Vec3(-4e8, 1e8, 3e8);
  p.orient[0] = agglo::Quat(Eigen::AngleAxisd(0.7, Vec3(1, -2, 1).normalized()));
  p.orient[1] = agglo::Quat(Eigen::AngleAxisd(2.1, Vec3(0, 1, 3).normalized()));
  sim->setup();
  REQUIRE(sim->scene.pairs.bonded_count() == 1);
  const double dt = sim->scene.dt, h = 0.5 * dt, unit = jkr_pair().energy_unit;
  int steps = 0;
  for (; sim->scene.pairs.bonded_count() == 1 && steps < 1000; ++steps) {
    sim->measure_energy();
    const double stored = sim->scene.energy.total(agglo::EnergyKind::Stored);
    const double booked = channel(*sim, "dissipated.connection");
    const Vec3 f = p.force[0], ti = p.torque[0], tj = p.torque[1];
    // The velocities the breaking step's evaluation sees: half a kick on.
    const Vec3 vrel = (p.vel[0] + h * f / p.mass[0]) - (p.vel[1] - h * f / p.mass[1]);
    const Vec3 wi = p.angvel[0] + h * ti / p.inertia[0], wj = p.angvel[1] + h * tj / p.inertia[1];
    const double work = 0.5 * dt * (f.dot(vrel) + ti.dot(wi) + tj.dot(wj));
    sim->step();
    if (sim->scene.pairs.bonded_count() == 1) continue;
    sim->measure_energy();
    const double got = channel(*sim, "dissipated.connection") - booked;
    CAPTURE(steps, stored / unit, work / unit, 0.5 * dt * (ti.dot(wi) + tj.dot(wj)) / unit);
    REQUIRE(ti.norm() > 1e-3 * jkr_pair().Fc * r1);  // the torques take part
    CHECK(got == Approx(stored - work).epsilon(0).margin(1e-11 * unit));
  }
  REQUIRE(sim->scene.pairs.bonded_count() == 0);
}
