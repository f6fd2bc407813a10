// What the machine charges for the things a 2-thread step is made of
// (docs/performance-history.md, fifth pass, "The machine"): opening an OpenMP parallel loop, a
// barrier, handing a cache line from one core to the other, a load from DRAM at a random
// address, and streaming bandwidth on 1 and 2 threads. These bound what a second thread can
// gain on a small scene, whatever the code.
//   build/bench/agglo_machine [--benchmark_filter=...]      (threads: OMP_NUM_THREADS, default all)
#include <benchmark/benchmark.h>
#include <omp.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

// Reports `unit`-seconds per event (e.g. 1e-9: ns) for `events` events per iteration, timed
// here (Google Benchmark's own counters give rates, not latencies).
void per_event(benchmark::State& st, const char* name, double seconds, double events, double unit) {
  st.counters[name] = seconds / (events * double(st.iterations())) / unit;
}

// An empty worksharing loop in a parallel region of its own (what each engine's loop costs
// before any work).
void BM_ParallelFor(benchmark::State& st) {
  double seconds = 0;
  for (auto _ : st) {
    const auto t0 = Clock::now();
#pragma omp parallel for schedule(static)
    for (int i = 0; i < 64; ++i) benchmark::DoNotOptimize(i);
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  per_event(st, "us_per_loop", seconds, 1, 1e-6);
  st.counters["threads"] = omp_get_max_threads();
}

// A barrier inside one long parallel region (what a persistent region would pay per phase).
void BM_Barrier(benchmark::State& st) {
  const int64_t barriers = 10000;
  double seconds = 0;
  for (auto _ : st) {
    const auto t0 = Clock::now();
#pragma omp parallel
    for (int64_t k = 0; k < barriers; ++k) {
#pragma omp barrier
    }
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  per_event(st, "us_per_barrier", seconds, double(barriers), 1e-6);
}

// One cache line passed back and forth between two threads: half the round trip is what a
// write to data the other core just wrote costs.
void BM_CacheLineHandoff(benchmark::State& st) {
  alignas(64) std::atomic<int64_t> turn{0};
  const int64_t rounds = 200000;
  double seconds = 0;
  for (auto _ : st) {
    turn = 0;
    const auto t0 = Clock::now();
#pragma omp parallel num_threads(2)
    {
      const int me = omp_get_thread_num();
      for (int64_t r = 0; r < rounds; ++r) {
        const int64_t want = 2 * r + me;
        while (turn.load(std::memory_order_acquire) != want) {
        }
        turn.store(want + 1, std::memory_order_release);
      }
    }
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  per_event(st, "ns_per_handoff", seconds, double(2 * rounds), 1e-9);
}

// Dependent loads at random addresses of a 128 MiB array (a cycle through all of it): the
// latency a scattered particle access pays when it misses every cache.
void BM_RandomLoad(benchmark::State& st) {
  const size_t n = size_t(1) << 24;
  std::vector<uint64_t> next(n), perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937_64 rng(1);
  for (size_t i = n - 1; i > 0; --i) std::swap(perm[i], perm[rng() % (i + 1)]);
  for (size_t i = 0; i < n; ++i) next[perm[i]] = perm[(i + 1) % n];
  uint64_t at = 0;
  const int64_t loads = 1 << 20;
  double seconds = 0;
  for (auto _ : st) {
    const auto t0 = Clock::now();
    for (int64_t k = 0; k < loads; ++k) at = next[at];
    benchmark::DoNotOptimize(at);
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  per_event(st, "ns_per_load", seconds, double(loads), 1e-9);
}

// a = b + s c over 3 x 128 MiB with st.range(0) threads: bytes moved per second.
void BM_Triad(benchmark::State& st) {
  const long n = long(1) << 24;
  std::vector<double> a(size_t(n), 1.0), b(size_t(n), 2.0), c(size_t(n), 3.0);
  const int threads = int(st.range(0));
  for (auto _ : st) {
#pragma omp parallel for schedule(static) num_threads(threads)
    for (long i = 0; i < n; ++i) a[size_t(i)] = b[size_t(i)] + 0.5 * c[size_t(i)];
    benchmark::DoNotOptimize(a.data());
  }
  st.counters["bytes_per_s"] = benchmark::Counter(24.0 * double(n) * double(st.iterations()),
                                                  benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_ParallelFor)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Barrier)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CacheLineHandoff)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RandomLoad)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Triad)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
