#pragma once
// The threads of the per-step loops: the caller and OMP_NUM_THREADS - 1 workers that wait for
// work by spinning, so that handing out a loop and joining it costs two cache-line hand-offs
// (0.9-1.0 us in all on this machine: build/bench/agglo_team) instead of an OpenMP region's
// fork and join (3.3 us: libgomp ends each one with a futex system call). A step hands out
// work twice (the particle pass and the law; a third time when the closing kick is observed),
// plus a rebuild's phases when one is due; on small scenes these fixed costs weigh
// (docs/performance.md, "Why the small scenes fall short on 2 threads").
// While the machine has more runnable threads than this process has cores, waiting threads
// also yield their cores now and then. Workers that find no work for about a millisecond
// sleep, so an idle team does not hold the cores.
//
// The number of threads follows omp_get_max_threads() at each call (OMP_NUM_THREADS; tests
// switch it with omp_set_num_threads). Work handed out from inside a part runs serially on
// that thread.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <mutex>
#include <string_view>
#include <thread>
#include <vector>

namespace agglo {

class ThreadTeam {
 public:
  static ThreadTeam& instance();
  ~ThreadTeam();

  static constexpr int kMaxThreads = 64;
  // Threads a loop would use now: omp_get_max_threads() (at most kMaxThreads), or 1 inside a
  // part.
  static int threads();
  // The runnable threads in a /proc/loadavg line ("0.80 1.24 1.30 2/115 29755": 2), or -1 if
  // the line is not of that form. Waiting threads yield their cores only while the machine
  // has more runnable threads than this process has cores (looked at every 10 ms).
  static int runnable_threads(std::string_view loadavg);

  // body(part) for every part in [0, parts): part p on thread p % threads(), the caller taking
  // parts 0, threads(), ...; returns when all are done. An exception from a part reaches the
  // caller once every part has finished (the first one, if several threw).
  template <class Body>
  void run(int parts, const Body& body) {
    const int t = threads();
    if (t == 1 || parts <= 1) {
      for (int p = 0; p < parts; ++p) body(p);
      return;
    }
    dispatch(t, parts, [](const void* b, int p) { (*static_cast<const Body*>(b))(p); }, &body);
  }

 private:
  using Fn = void (*)(const void*, int);
  ThreadTeam() = default;
  void dispatch(int threads, int parts, Fn fn, const void* body);
  void work(int index, uint32_t seen);  // a worker's loop, from the generation it has seen
  void run_share(int index);

  // The current job, written by the caller before it bumps generation_, in one cache line
  // with it: a waiting worker's first miss brings the whole job (each further miss in a row
  // costs it a cache-line hand-off, 250 ns here at times).
  alignas(64) std::atomic<uint32_t> generation_{0};
  int parts_ = 0, threads_ = 0;
  std::atomic<bool> stop_{false};
  Fn fn_ = nullptr;
  const void* body_ = nullptr;
  alignas(64) std::atomic<int> pending_{0};  // workers that have not finished the job
  alignas(64) std::atomic<bool> failed_{false};
  std::exception_ptr error_;
  std::mutex busy_;  // held by the caller of the current job
  std::chrono::steady_clock::time_point next_look_{};  // when to look again whether the cores are shared
  std::vector<std::thread> workers_;
};

}  // namespace agglo
