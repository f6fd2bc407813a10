// The linked-cell collider must list every pair the brute-force reference finds, on 10^4
// random polydisperse spheres at several densities, with and without a skin, on 1 to 3
// threads, and keep doing so while particles move (Verlet skin: no rebuild until someone moved
// more than skin/2).
#include <catch2/catch.hpp>
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <set>

#include "core/registry.hpp"
#include "core/simulation.hpp"

using namespace agglo;
using P = std::pair<uint32_t, uint32_t>;

namespace {

constexpr double kRmin = 0.5e-7, kRmax = 1.5e-7;

// A law that does nothing but declare how far beyond touching its contacts reach.
class ReachLaw final : public Engine {
 public:
  explicit ReachLaw(double reach) : reach_(reach) {}
  EngineKind kind() const override { return EngineKind::Law; }
  void step(Simulation&) override {}
  double reach() const override { return reach_; }

 private:
  double reach_;
};

// n spheres, radii uniform in [kRmin, kRmax], uniformly in a cube sized for solid fraction phi
// (overlaps allowed, so dense cases have many pairs and clusters).
Particles random_spheres(size_t n, double phi, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ur(kRmin, kRmax), u01(0, 1);
  std::vector<double> r(n);
  double vol = 0;
  for (auto& x : r) x = ur(rng), vol += 4.0 / 3.0 * M_PI * x * x * x;
  const double side = std::cbrt(vol / phi);
  Particles p;
  for (size_t i = 0; i < n; ++i)
    p.add_sphere(Vec3(side * u01(rng), side * u01(rng), side * u01(rng)) - Vec3::Constant(0.3 * side),
                 r[i], 1000.0);
  return p;
}

std::vector<P> listed(const Simulation& sim) {
  std::vector<P> v;
  const auto& pl = sim.scene.pairs;
  for (size_t k = 0; k < pl.size(); ++k) v.emplace_back(pl.first[k], pl.second[k]);
  return v;
}

// The listed pairs whose surface gap is at most `reach` (the exact cutoff).
std::vector<P> within(const Simulation& sim, double reach) {
  std::vector<P> v;
  const auto& p = sim.scene.particles;
  for (auto [i, j] : listed(sim)) {
    const double cut = p.radius[i] + p.radius[j] + reach;
    if ((p.pos[i] - p.pos[j]).squaredNorm() <= cut * cut) v.emplace_back(i, j);
  }
  return v;
}

Simulation make_sim(const Particles& parts, const std::string& collider, double skin, double reach) {
  Simulation sim;
  sim.scene.particles = parts;
  if (reach > 0) sim.add(std::make_unique<ReachLaw>(reach));
  sim.add(Registry::instance().make_engine(collider, {{"skin", skin}}));
  return sim;
}

Engine& collider(Simulation& sim) { return *sim.engines().back(); }

void check_sorted_unique(const std::vector<P>& v) {
  for (size_t k = 1; k < v.size(); ++k) REQUIRE(v[k - 1] < v[k]);
  for (auto [i, j] : v) REQUIRE(i < j);
}

// Moves every particle by its own fixed displacement each step: in the particle pass, as an
// integrator does, or else in step(), as a user's function may.
class Mover final : public Engine {
 public:
  Mover(std::vector<Vec3> step_by, bool in_pass) : by_(std::move(step_by)), in_pass_(in_pass) {}
  EngineKind kind() const override { return in_pass_ ? EngineKind::Integrator : EngineKind::Generic; }
  void move_piece(Simulation& sim, int, long b, long e) override {
    if (in_pass_) move(sim, b, e);
  }
  void step(Simulation& sim) override {
    if (!in_pass_) move(sim, 0, long(by_.size()));
  }

 private:
  void move(Simulation& sim, long b, long e) {
    for (long i = b; i < e; ++i) sim.scene.particles.pos[size_t(i)] += by_[size_t(i)];
  }
  std::vector<Vec3> by_;
  bool in_pass_;
};

}  // namespace

TEST_CASE("linked cells and brute force find identical pair sets", "[collider]") {
  const size_t n = 10000;
  const double phi = GENERATE(0.02, 0.2, 0.5);
  const double reach = GENERATE(0.0, 0.2e-7);     // law reach (m)
  const double skin_ratio = GENERATE(0.0, 0.3);   // linked-cell skin (units of r_max)
  INFO("phi = " << phi << ", reach = " << reach << ", skin = " << skin_ratio << " r_max");
  const Particles parts = random_spheres(n, phi, 1234 + uint64_t(phi * 100));

  Simulation bf = make_sim(parts, "collider.brute_force", 0.0, reach);
  collider(bf).step(bf);
  const std::vector<P> ref = listed(bf);
  check_sorted_unique(ref);
  REQUIRE(ref.size() > n / 100);  // enough pairs to be a meaningful comparison
  REQUIRE(within(bf, reach) == ref);  // the brute force lists exactly the pairs within reach

  // Each thread of a rebuild takes a range of particle indices; these are in random order in
  // space, so every thread's cells interleave with every other's.
  const int threads = GENERATE(1, 2, 3);
  INFO(threads << " threads");
  omp_set_num_threads(threads);
  Simulation lc = make_sim(parts, "collider.linked_cells", skin_ratio, reach);
  collider(lc).step(lc);
  omp_set_num_threads(omp_get_num_procs());
  const std::vector<P> got = listed(lc);
  check_sorted_unique(got);
  CHECK(within(lc, reach) == ref);
  if (skin_ratio == 0) {
    CHECK(got == ref);
  } else {
    // With a skin it lists more, but nothing beyond reach + skin.
    CHECK(got.size() > ref.size());
    const double r_max = *std::max_element(parts.radius.begin(), parts.radius.end());
    const auto& p = lc.scene.particles;
    for (auto [i, j] : got)
      REQUIRE((p.pos[i] - p.pos[j]).norm() <= p.radius[i] + p.radius[j] + reach + skin_ratio * r_max);
    // ... and exactly what the brute force lists with the same absolute skin.
    Simulation bf2 = make_sim(parts, "collider.brute_force", skin_ratio * r_max, reach);
    collider(bf2).step(bf2);
    CHECK(got == listed(bf2));
  }
}

TEST_CASE("linked-cell Verlet list stays complete while particles move", "[collider]") {
  const size_t n = 10000;
  const double phi = GENERATE(0.05, 0.4);
  const double reach = 0.1e-7;
  const double skin_ratio = 0.2;
  INFO("phi = " << phi);
  Particles parts = random_spheres(n, phi, 99);
  const double r_max = *std::max_element(parts.radius.begin(), parts.radius.end());
  const double skin = skin_ratio * r_max;
  const int threads = GENERATE(1, 3);
  INFO(threads << " threads");
  omp_set_num_threads(threads);

  Simulation bf = make_sim(parts, "collider.brute_force", 0.0, reach);
  Simulation lc = make_sim(parts, "collider.linked_cells", skin_ratio, reach);
  collider(lc).step(lc);
  const uint64_t g0 = lc.scene.pairs.generation();

  // Every particle moves ballistically by 0.12 skin per step in its own random direction, so
  // after 4 steps nobody has moved skin/2 (no rebuild allowed, yet pairs approach by up to
  // 0.96 skin); step 5 must trigger a rebuild.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0, 1);
  std::vector<Vec3> dir(n);
  for (auto& d : dir) d = Vec3(g(rng), g(rng), g(rng)).normalized();
  size_t rebuilds = 0;
  uint64_t last_gen = g0;
  for (int step = 1; step <= 10; ++step) {
    INFO("step " << step);
    for (size_t i = 0; i < n; ++i) {
      bf.scene.particles.pos[i] += 0.12 * skin * dir[i];
      lc.scene.particles.pos[i] = bf.scene.particles.pos[i];
    }
    collider(bf).step(bf);
    collider(lc).step(lc);
    const uint64_t gen = lc.scene.pairs.generation();
    if (gen != last_gen) ++rebuilds, last_gen = gen;
    if (step <= 4) CHECK(gen == g0);  // the skin saves rebuilds
    if (step == 5) CHECK(gen != g0);
    const std::vector<P> ref = listed(bf);
    const std::vector<P> have = listed(lc);
    // Every pair within reach is in the linked-cell list ...
    std::vector<P> missing;
    std::set_difference(ref.begin(), ref.end(), have.begin(), have.end(), std::back_inserter(missing));
    CHECK(missing.empty());
    // ... and filtered to the exact cutoff, the sets are identical.
    CHECK(within(lc, reach) == ref);
  }
  CHECK(rebuilds >= 2);
  CHECK(rebuilds <= 3);
  omp_set_num_threads(omp_get_num_procs());
}

TEST_CASE("sort_every renumbers the particles into cell order from the first build on",
          "[collider]") {
  // Random order in space, like a scene read from a file or grown by aggregation: the pairs'
  // particles are far apart in memory until the collider renumbers them.
  const size_t n = 10000;
  const Particles parts = random_spheres(n, 0.2, 5);
  auto mean_index_gap = [](const Simulation& sim) {
    const std::vector<P> v = listed(sim);
    double s = 0;
    for (auto [i, j] : v) s += double(j - i);
    return s / double(v.size());
  };
  auto sorted_positions = [](const Particles& p) {
    std::vector<std::array<double, 4>> v;
    for (size_t i = 0; i < p.size(); ++i) v.push_back({p.pos[i].x(), p.pos[i].y(), p.pos[i].z(), p.radius[i]});
    std::sort(v.begin(), v.end());
    return v;
  };
  for (const double sort_every : {0.0, 100.0}) {
    INFO("sort_every = " << sort_every);
    Simulation sim;
    sim.scene.particles = parts;
    sim.scene.dt = 1e-12;
    sim.add(Registry::instance().make_engine("collider.linked_cells", {{"skin", 0.1}, {"sort_every", sort_every}}));
    sim.step();  // the first build (setup), then the renumbering at the start of the step
    const double gap = mean_index_gap(sim);
    if (sort_every == 0) {
      CHECK(gap > double(n) / 5);  // random order: about n / 3
    } else {
      CHECK(gap < double(n) / 20);  // neighbours in space are neighbours in memory
      // The same particles, renumbered, and the list still exactly the brute force's.
      CHECK(sorted_positions(sim.scene.particles) == sorted_positions(parts));
      Simulation bf = make_sim(sim.scene.particles, "collider.brute_force",
                               0.1 * *std::max_element(parts.radius.begin(), parts.radius.end()), 0.0);
      collider(bf).step(bf);
      CHECK(listed(sim) == listed(bf));
    }
  }
}

TEST_CASE("within Simulation::step the list check sees this step's motion, also after a mover's step()",
          "[collider]") {
  // The check is made in the particle pass, after the integrator's drift; an engine before the
  // collider that moves particles in its step() must make the collider check again itself.
  const size_t n = 10000;
  const double reach = 0.1e-7, skin_ratio = 0.2;
  const bool in_pass = GENERATE(true, false);
  const int threads = GENERATE(1, 3);
  INFO((in_pass ? "moved in the pass, " : "moved in step(), ") << threads << " threads");
  omp_set_num_threads(threads);
  Particles parts = random_spheres(n, 0.4, 99);
  const double skin = skin_ratio * *std::max_element(parts.radius.begin(), parts.radius.end());
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  std::vector<Vec3> by(n);
  for (auto& d : by) d = 0.12 * skin * Vec3(g(rng), g(rng), g(rng)).normalized();

  Simulation bf = make_sim(parts, "collider.brute_force", 0.0, reach);
  Simulation lc;
  lc.scene.particles = parts;
  lc.scene.dt = 1;
  lc.add(std::make_unique<Mover>(by, in_pass));
  lc.add(std::make_unique<ReachLaw>(reach));
  lc.add(Registry::instance().make_engine("collider.linked_cells", {{"skin", skin_ratio}}));
  lc.setup();
  const uint64_t g0 = lc.scene.pairs.generation();
  for (int step = 1; step <= 6; ++step) {
    INFO("step " << step);
    lc.step();
    bf.scene.particles.pos = lc.scene.particles.pos;
    collider(bf).step(bf);
    // 0.48 skin in 4 steps: no rebuild; 0.60 skin in 5: a rebuild, in that very step.
    if (step <= 4) CHECK(lc.scene.pairs.generation() == g0);
    if (step == 5) CHECK(lc.scene.pairs.generation() != g0);
    CHECK(within(lc, reach) == listed(bf));
  }
  omp_set_num_threads(omp_get_num_procs());
}
