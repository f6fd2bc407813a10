// Micro-benchmarks of the hot parts of a collision step (docs/performance.md):
//   collider: the per-step displacement check, and a full list rebuild;
//   law: one evaluation of law.adhesive_friction, per listed pair and per contact;
//   integrator: velocity Verlet's two halves, per particle;
//   memory: heap bytes per particle and per contact of a running scene, and the peak resident
//   size of a 10^6-grain scene.
// The scene is the main job's: two BPCA ice aggregates (N per aggregate = the benchmark's
// argument) built at the JKR equilibrium overlap, colliding at 39.8 m/s. Threads: OMP_NUM_THREADS.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <sys/resource.h>

#include <cmath>
#include <map>
#include <memory>

#include "core/registry.hpp"
#include "core/simulation.hpp"

using namespace agglo;

namespace {

constexpr double kDelta0 = 0.4892e-9;  // JKR equilibrium overlap of two 0.1 um ice grains (m)
constexpr double kDt = 1.368e-11;      // 0.05 t_c

ParticlesPtr collision(double n) {
  static std::map<double, ParticlesPtr> cache;
  auto& c = cache[n];
  if (c) return c;
  auto& reg = Registry::instance();
  auto bpca = [&](double seed) {
    return std::get<ParticlesPtr>(reg.call("build.bpca", {{"n", n}, {"seed", seed}, {"overlap", kDelta0}}, nullptr));
  };
  c = std::get<ParticlesPtr>(reg.call("build.collision",
                                      {{"target", bpca(1)}, {"projectile", bpca(2)}, {"v", 39.8},
                                       {"b2", 0.5}, {"seed", 1.0}, {"gap", 2e-9}},
                                      nullptr));
  return c;
}

std::unique_ptr<Simulation> production(const Particles& p, bool with_law = true) {
  auto& reg = Registry::instance();
  auto sim = std::make_unique<Simulation>();
  sim->scene.particles = p;
  sim->scene.dt = kDt;
  sim->add(reg.make_engine("collider.linked_cells", {{"skin", 0.1}}));
  if (with_law) sim->add(reg.make_engine("law.adhesive_friction", {}));
  sim->add(reg.make_engine("integrator.velocity_verlet", {}));
  sim->setup();
  return sim;
}

Engine& engine(Simulation& s, EngineKind k) {
  for (auto& e : s.engines())
    if (e->kind() == k) return *e;
  throw Error("no such engine");
}

void BM_ColliderCheck(benchmark::State& st) {
  auto sim = production(*collision(double(st.range(0))), false);
  Engine& c = engine(*sim, EngineKind::Collider);
  for (auto _ : st) c.step(*sim);  // nobody moved: the displacement check only
  st.SetItemsProcessed(int64_t(st.iterations()) * int64_t(sim->scene.particles.size()));
  st.counters["ns_per_particle"] = benchmark::Counter(double(sim->scene.particles.size()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_ColliderRebuild(benchmark::State& st) {
  auto sim = production(*collision(double(st.range(0))), false);
  Engine& c = engine(*sim, EngineKind::Collider);
  for (auto _ : st) {
    sim->scene.pairs.clear();  // new generation: the next step rebuilds
    c.step(*sim);
  }
  st.counters["pairs"] = double(sim->scene.pairs.size());
  st.counters["ns_per_particle"] = benchmark::Counter(double(sim->scene.particles.size()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// One evaluation of the law on the scene after `warm` steps (contacts exist, some slip).
void BM_Law(benchmark::State& st) {
  auto sim = production(*collision(double(st.range(0))));
  RunOptions o;
  o.steps = 200;
  sim->run(o);
  Engine& law = engine(*sim, EngineKind::Law);
  for (auto _ : st) {
    law.begin_step(*sim);
    law.step(*sim);  // same instant each time: the same work, no history drift
  }
  const double pairs = double(sim->scene.pairs.size()), contacts = double(sim->scene.pairs.bonded_count());
  st.counters["pairs"] = pairs;
  st.counters["contacts"] = contacts;
  st.counters["ns_per_contact"] =
      benchmark::Counter(contacts, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_Integrator(benchmark::State& st) {
  auto sim = production(*collision(double(st.range(0))));
  Engine& vv = engine(*sim, EngineKind::Integrator);
  const long n = long(sim->scene.particles.size());
  // No forces: the same arithmetic, without the grains accelerating for 10^5 iterations
  // until the integrator's max_speed stops the benchmark.
  for (auto& f : sim->scene.particles.force) f.setZero();
  for (auto& t : sim->scene.particles.torque) t.setZero();
  for (auto _ : st) {
    vv.begin_step(*sim);
    vv.move_piece(*sim, 0, 0, n);  // the integrator's part of the particle pass, on one thread
    vv.step(*sim);
  }
  st.counters["ns_per_particle"] = benchmark::Counter(double(sim->scene.particles.size()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// A full step of the production loop.
void BM_Step(benchmark::State& st) {
  auto sim = production(*collision(double(st.range(0))));
  for (auto _ : st) sim->step();
  st.counters["ns_per_particle_step"] = benchmark::Counter(double(sim->scene.particles.size()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// (malloc's, and the large arrays' own mappings: core/big_vector.hpp)
size_t heap_bytes() { return mallinfo2().uordblks + mallinfo2().hblkhd + big_vector_mapped_bytes(); }

// Heap bytes of a running scene (particles, pair table with the law's state, collider and law
// scratch), per particle (scene without pairs) and per listed pair.
void BM_Memory(benchmark::State& st) {
  const auto parts = collision(double(st.range(0)));
  for (auto _ : st) {
    const size_t h0 = heap_bytes();
    auto empty = std::make_unique<Simulation>();
    empty->scene.particles = *parts;
    const size_t h1 = heap_bytes();
    auto sim = production(*parts);
    RunOptions o;
    o.steps = 50;
    sim->run(o);
    const size_t h2 = heap_bytes();
    const double n = double(parts->size()), m = double(sim->scene.pairs.size());
    // Per-particle arrays of the engines (collider: 5 doubles and 1 index; law: 3 doubles)
    // are counted with the particles; the rest of the growth is per pair.
    const double per_particle = double(h1 - h0) / n + 8.0 * (5 + 3) + 4 + 8;
    st.counters["bytes_per_particle"] = per_particle;
    st.counters["bytes_per_pair"] = (double(h2 - h1) - (per_particle * n - double(h1 - h0))) / m;
    st.counters["pairs_per_particle"] = m / n;
    st.counters["contacts_per_particle"] = double(sim->scene.pairs.bonded_count()) / n;
    benchmark::DoNotOptimize(h2);
  }
}

// 10^6 grains: a simple cubic lattice at the equilibrium overlap (3 contacts per grain, three
// times a BPCA aggregate's), 20 steps; the peak resident size must stay below 4 GiB.
void BM_Memory1M(benchmark::State& st) {
  for (auto _ : st) {
    Particles p;
    const int side = 100;
    const double r = 1e-7, a = 2 * r - kDelta0;
    p.reserve(size_t(side) * side * side);
    for (int x = 0; x < side; ++x)
      for (int y = 0; y < side; ++y)
        for (int z = 0; z < side; ++z) p.add_sphere(Vec3(x * a, y * a, z * a), r, 1000);
    auto sim = production(p);
    RunOptions o;
    o.steps = 20;
    sim->run(o);
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    st.counters["grains"] = double(p.size());
    st.counters["contacts"] = double(sim->scene.pairs.bonded_count());
    st.counters["peak_rss_GiB"] = double(u.ru_maxrss) * 1024.0 / double(1 << 30);
  }
}

}  // namespace

BENCHMARK(BM_ColliderCheck)->Arg(1000)->Arg(25000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ColliderRebuild)->Arg(1000)->Arg(25000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Law)->Arg(1000)->Arg(25000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Integrator)->Arg(1000)->Arg(25000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Step)->Arg(1000)->Arg(25000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Memory)->Arg(25000)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Memory1M)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
