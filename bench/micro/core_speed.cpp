// The state of the two vCPUs right now, in 0.2 s: how fast each runs a dependent chain of
// multiply-adds (no memory traffic), and how long a cache line takes to go from one to the
// other. On this VM both move with the host's other load: one vCPU has run the chain 1.8x
// slower than the other, and which one changes within minutes. bench/compare_lammps.py runs
// this before every round, so that each timing can be read against the cores it ran on.
//   build/bench/agglo_core_speed      -> {"chain_ns": [core 0, core 1, ...], "handoff_ns": x}
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

bool pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

// ns per step of 8 independent chains of a multiply then an add (bound by the latency of the
// operations, so it measures the core's speed, not its width), best of 5 bursts of ~20 ms.
double chain_ns() {
  const long steps = 2'000'000;
  double best = 1e30;
  for (int burst = 0; burst < 5; ++burst) {
    volatile double seed = 1.0;
    double a[8];
    for (int c = 0; c < 8; ++c) a[c] = seed + c;
    const auto t0 = Clock::now();
    for (long i = 0; i < steps; ++i)
      for (double& x : a) x = x * 0.9999999 + 1e-9;
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    double sum = 0;
    for (double x : a) sum += x;
    seed = sum;  // keeps the chains
    best = std::min(best, 1e9 * s / double(steps));
  }
  return best;
}

// ns for one hand-off of a cache line between cpu 0 and cpu 1 (half a round trip), best of 3.
double handoff_ns() {
  alignas(64) std::atomic<long> turn{0};
  const long rounds = 20000;
  double best = 1e30;
  for (int burst = 0; burst < 3; ++burst) {
    turn = 0;
    auto player = [&](int me) {
      pin_to(me);
      for (long r = 0; r < rounds; ++r) {
        while (turn.load(std::memory_order_acquire) != 2 * r + me) {
        }
        turn.store(2 * r + me + 1, std::memory_order_release);
      }
    };
    const auto t0 = Clock::now();
    std::thread other(player, 1);
    player(0);
    other.join();
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    best = std::min(best, 1e9 * s / double(2 * rounds));
  }
  return best;
}

}  // namespace

int main() {
  const int cpus = int(std::thread::hardware_concurrency());
  std::vector<double> chain;
  for (int c = 0; c < cpus; ++c) {
    if (!pin_to(c)) {
      std::fprintf(stderr, "agglo_core_speed: cannot run on cpu %d\n", c);
      return 1;
    }
    chain.push_back(chain_ns());
  }
  std::printf("{\"chain_ns\": [");
  for (int c = 0; c < cpus; ++c) std::printf("%s%.4f", c ? ", " : "", chain[size_t(c)]);
  std::printf("]");
  if (cpus >= 2) std::printf(", \"handoff_ns\": %.1f", handoff_ns());
  std::printf("}\n");
  return 0;
}
