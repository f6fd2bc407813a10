#include "core/thread_team.hpp"

#include <fcntl.h>
#include <omp.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>

namespace agglo {

namespace {
thread_local bool in_part = false;  // this thread is running a part: nested work runs serially
// Spins before a waiting worker sleeps (1.3 ms of pauses here, plus the yields while the cores
// are shared): longer than any gap between the loops of a step, shorter than anything a user
// would notice on an idle machine.
constexpr int kSpins = 1 << 16;

// Whether the machine has more runnable threads than this process has cores (then the cores
// are shared, with another job or with more threads than cores). A spinning thread would then
// keep the thread it waits for off its core for a whole time slice, so waits yield. Alone,
// they do not: a yield costs 2-13 us here when it returns at once (a system call, and the TLB
// flushed on its way out), and a lone 2-thread run of 2 x 10^3 grains made 0.6 of them per
// step, 4 % of its time (docs/performance-history.md, fifteenth pass). Starts shared, and stays
// so where /proc/loadavg cannot be read.
alignas(64) std::atomic<bool> cores_shared{true};

// The runnable threads of the whole machine (which counts the reader) against the cores this
// process may run on. (open and read, not stdio: no allocation.)
bool machine_oversubscribed() {
  static const int cores = [] {
    cpu_set_t set;
    return sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : 1;
  }();
  const int fd = open("/proc/loadavg", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return true;
  char text[128];
  const ssize_t n = read(fd, text, sizeof text - 1);
  close(fd);
  if (n <= 0) return true;
  const int runnable = ThreadTeam::runnable_threads(std::string_view(text, size_t(n)));
  return runnable < 0 || runnable > cores;
}

// One turn of a wait loop: a pause, and every 256th turn, if the cores are shared, a yield of
// the core to whoever can use it. Two 2-thread runs sharing the two cores took 1.2 to 14
// times as long when the yields came later or less often.
void relax(int turn) {
  if ((turn & 255) == 255 && cores_shared.load(std::memory_order_relaxed)) std::this_thread::yield();
  else __builtin_ia32_pause();
}

// Worker `index` on the place OpenMP would give thread `index` under OMP_PROC_BIND (libgomp
// has already bound the calling thread to its place, and a new thread inherits that): the
// place `index` after the caller's. Without binding, workers are left to the kernel.
void bind_like_openmp(int index) {
  const int places = omp_get_num_places();
  if (omp_get_proc_bind() == omp_proc_bind_false || places <= 0) return;
  const int place = (std::max(omp_get_place_num(), 0) + index) % places;
  std::vector<int> ids(size_t(omp_get_place_num_procs(place)));
  omp_get_place_proc_ids(place, ids.data());
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int id : ids) CPU_SET(id, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}
}  // namespace

ThreadTeam& ThreadTeam::instance() {
  static ThreadTeam team;
  return team;
}

ThreadTeam::~ThreadTeam() {
  stop_.store(true);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  for (auto& w : workers_) w.join();
}

int ThreadTeam::runnable_threads(std::string_view loadavg) {
  size_t at = 0;
  for (int spaces = 0; at < loadavg.size() && spaces < 3; ++at) spaces += loadavg[at] == ' ';
  const size_t digits = at;
  int runnable = 0;
  for (; at < loadavg.size() && loadavg[at] >= '0' && loadavg[at] <= '9' && runnable < 1000000; ++at)
    runnable = 10 * runnable + (loadavg[at] - '0');
  return at > digits && at < loadavg.size() && loadavg[at] == '/' ? runnable : -1;
}

int ThreadTeam::threads() { return in_part ? 1 : std::min(omp_get_max_threads(), kMaxThreads); }

void ThreadTeam::run_share(int index) {
  in_part = true;
  for (int p = index; p < parts_; p += threads_) {
    try {
      fn_(body_, p);
    } catch (...) {
      if (!failed_.exchange(true)) error_ = std::current_exception();
    }
  }
  in_part = false;
}

void ThreadTeam::work(int index, uint32_t seen) {
  bind_like_openmp(index);
  for (;;) {
    uint32_t now = generation_.load(std::memory_order_acquire);
    for (int spin = 0; now == seen && spin < kSpins; ++spin) {
      relax(spin);
      now = generation_.load(std::memory_order_acquire);
    }
    if (now == seen) {
      generation_.wait(seen, std::memory_order_acquire);
      continue;
    }
    seen = now;
    if (stop_.load()) return;
    // Every worker answers every job, so that no one still reads it when the next is set up.
    if (index < threads_) run_share(index);
    pending_.fetch_sub(1, std::memory_order_release);
  }
}

void ThreadTeam::dispatch(int threads, int parts, Fn fn, const void* body) {
  // One job at a time: a second caller (another simulation on another thread) runs its parts
  // itself.
  std::unique_lock<std::mutex> lock(busy_, std::try_to_lock);
  if (!lock.owns_lock()) {
    struct Serial {
      Serial() { in_part = true; }
      ~Serial() { in_part = false; }
    } serial;
    for (int p = 0; p < parts; ++p) fn(body, p);
    return;
  }
  // Workers are started on first need and kept (worker k is thread index k + 1).
  while (int(workers_.size()) < threads - 1) {
    // (It starts from the generation before this job's, so it takes this job too.)
    const int index = int(workers_.size()) + 1;
    const uint32_t seen = generation_.load(std::memory_order_relaxed);
    workers_.emplace_back([this, index, seen] { work(index, seen); });
  }
  // Whether the cores are shared, looked at every 10 ms of handing out work.
  const auto now = std::chrono::steady_clock::now();
  if (now >= next_look_) {
    next_look_ = now + std::chrono::milliseconds(10);
    cores_shared.store(machine_oversubscribed(), std::memory_order_relaxed);
  }
  fn_ = fn, body_ = body, parts_ = parts, threads_ = threads;
  failed_.store(false), error_ = nullptr;
  pending_.store(int(workers_.size()), std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();  // (no system call unless a worker sleeps)
  run_share(0);
  for (int spin = 0; pending_.load(std::memory_order_acquire) != 0; ++spin) relax(spin);
  if (failed_.load()) std::rethrow_exception(error_);
}

}  // namespace agglo
