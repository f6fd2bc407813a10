// What one hand-out of work to core/thread_team.hpp costs: ThreadTeam::run with parts that do
// nothing but read `lines` cache lines the caller wrote just before (as a loop body reads the
// caller's locals it captured, and the data the caller's last part wrote). Threads:
// OMP_NUM_THREADS (2 here).
//   build/bench/agglo_team
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdint>

#include "core/thread_team.hpp"

namespace {

struct alignas(64) Line {
  int64_t v[8];
};

void BM_TeamRun(benchmark::State& st) {
  const int lines = int(st.range(0));
  static Line data[256];
  auto& team = agglo::ThreadTeam::instance();
  int64_t sink[agglo::ThreadTeam::kMaxThreads] = {};
  double seconds = 0;
  for (auto _ : st) {
    for (int k = 0; k < lines; ++k) data[k].v[0] += 1;  // the caller's writes
    const auto t0 = std::chrono::steady_clock::now();
    team.run(agglo::ThreadTeam::threads(), [&](int part) {
      int64_t s = 0;
      for (int k = 0; k < lines; ++k) s += data[k].v[0];
      sink[part] = s;
    });
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  benchmark::DoNotOptimize(sink);
  st.counters["us_per_run"] = seconds / double(st.iterations()) * 1e6;
  st.counters["threads"] = agglo::ThreadTeam::threads();
}

}  // namespace

BENCHMARK(BM_TeamRun)->Arg(0)->Arg(4)->Arg(16)->Arg(64)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
