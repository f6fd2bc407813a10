// The production loop allocates nothing once its sizes have settled (issue 6: "no allocation
// in the step"): every operator new of this test binary is counted while steps run, on any
// thread, list rebuilds and renumberings included. The scene's arrays stay below 2 MiB, so
// BigVector's blocks come from operator new too (core/big_vector.hpp) and are counted.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdlib>
#include <new>
#include <omp.h>

#include "core/registry.hpp"
#include "core/simulation.hpp"

using namespace agglo;

namespace {
std::atomic<long> allocations{0};
std::atomic<bool> counting{false};

void* allocate(size_t n, size_t align) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
  if (n == 0) n = 1;
  void* p = align > alignof(std::max_align_t) ? std::aligned_alloc(align, (n + align - 1) / align * align)
                                              : std::malloc(n);
  if (!p) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(size_t n) { return allocate(n, 0); }
void* operator new[](size_t n) { return allocate(n, 0); }
void* operator new(size_t n, std::align_val_t a) { return allocate(n, size_t(a)); }
void* operator new[](size_t n, std::align_val_t a) { return allocate(n, size_t(a)); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { std::free(p); }

TEST_CASE("steps allocate nothing once sizes settle", "[performance][allocation]") {
  auto& reg = Registry::instance();
  auto bpca = [&](double seed) {
    return std::get<ParticlesPtr>(reg.call("build.bpca", {{"n", 1500.0}, {"seed", seed}, {"overlap", 0.49e-9}}, nullptr));
  };
  const auto start = std::get<ParticlesPtr>(reg.call(
      "build.collision",
      {{"target", bpca(1)}, {"projectile", bpca(2)}, {"v", 39.8}, {"b2", 0.5}, {"seed", 1.0}, {"gap", 2e-9}},
      nullptr));
  const int threads = GENERATE(1, 2);
  omp_set_num_threads(threads);
  Simulation sim;
  sim.scene.particles = *start;
  sim.scene.dt = 1.368e-11;
  // sort_every = 2: a renumbering every other list build, so the window below holds several.
  sim.add(reg.make_engine("collider.linked_cells", {{"skin", 0.1}, {"sort_every", 2.0}}));
  sim.add(reg.make_engine("law.adhesive_friction", {}));
  sim.add(reg.make_engine("integrator.velocity_verlet", {}));
  RunOptions settle;
  settle.steps = 300;
  sim.run(settle);

  const uint64_t generation = sim.scene.pairs.generation();
  allocations = 0;
  counting = true;
  for (int k = 0; k < 600; ++k) sim.step();
  counting = false;
  omp_set_num_threads(omp_get_num_procs());
  INFO(threads << " thread(s)");
  // The window is one of contact: the aggregates approach at 39.8 m/s, so the list is rebuilt
  // every ~18 steps (a new table generation each time, and one more per renumbering).
  CHECK(sim.scene.pairs.generation() - generation >= 30);
  if (threads == 1) {
    CHECK(allocations.load() == 0);
  } else {
    // On two threads the parts' cuts follow the threads' measured times (core/part_balance.hpp),
    // so the sizes of per-part buffers and of the law's window of pairs at the cut settle only
    // as the cuts have visited their range: a buffer grows (by half or more) when a part's
    // share reaches a new maximum. That is rare: one allocation in 2 of 120 runs of this window
    // with both cores also busy with other work, none in 90 runs otherwise. Before the fix
    // every step allocated (612 here).
    CHECK(allocations.load() <= 3);
  }
}
