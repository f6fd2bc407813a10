// core/thread_team.hpp: every part runs once, on its thread, whatever the number of threads;
// errors reach the caller after the job; nested and concurrent use run serially.
#include <catch2/catch.hpp>

#include <omp.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include "core/parallel.hpp"
#include "core/thread_team.hpp"

using namespace agglo;

namespace {
// Restores the thread count the test run started with.
struct Threads {
  int saved = omp_get_max_threads();
  explicit Threads(int n) { omp_set_num_threads(n); }
  ~Threads() { omp_set_num_threads(saved); }
};
}  // namespace

TEST_CASE("the thread team runs every part once, part p on thread p % threads", "[unit][threads]") {
  auto& team = ThreadTeam::instance();
  for (int threads : {1, 2, 3}) {
    Threads t(threads);
    for (int parts : {1, 2, 5, 64}) {
      INFO(threads << " threads, " << parts << " parts");
      std::vector<std::atomic<int>> runs(static_cast<size_t>(parts));
      std::vector<std::thread::id> who(static_cast<size_t>(parts));
      for (int round = 0; round < 50; ++round)
        team.run(parts, [&](int p) {
          runs[size_t(p)].fetch_add(1);
          who[size_t(p)] = std::this_thread::get_id();
        });
      for (int p = 0; p < parts; ++p) {
        REQUIRE(runs[size_t(p)].load() == 50);
        CHECK(who[size_t(p)] == who[size_t(p % threads)]);
      }
      if (parts >= threads) CHECK(who[0] == std::this_thread::get_id());
    }
  }
}

TEST_CASE("an error in a part reaches the caller once every part has finished", "[unit][threads]") {
  Threads t(2);
  std::atomic<int> done{0};
  auto job = [&](int p) {
    if (p == 1) throw std::runtime_error("part 1 failed");
    done.fetch_add(1);
  };
  CHECK_THROWS_WITH(ThreadTeam::instance().run(4, job), "part 1 failed");
  CHECK(done.load() == 3);
  // The team still works afterwards.
  done = 0;
  ThreadTeam::instance().run(4, [&](int) { done.fetch_add(1); });
  CHECK(done.load() == 4);
}

TEST_CASE("work handed out from a part runs serially on that part's thread", "[unit][threads]") {
  Threads t(2);
  std::atomic<int> inner{0}, elsewhere{0};
  ThreadTeam::instance().run(2, [&](int) {
    const auto me = std::this_thread::get_id();
    CHECK(ThreadTeam::threads() == 1);
    parallel_for(100000, 10, [&](long) {
      inner.fetch_add(1, std::memory_order_relaxed);
      if (std::this_thread::get_id() != me) elsewhere.fetch_add(1);
    });
  });
  CHECK(inner.load() == 200000);
  CHECK(elsewhere.load() == 0);
}

TEST_CASE("two callers at once both get their loops done", "[unit][threads]") {
  Threads t(2);
  std::atomic<long> sum{0};
  auto caller = [&] {
    for (int round = 0; round < 200; ++round)
      parallel_for(5000, 10, [&](long i) { sum.fetch_add(i, std::memory_order_relaxed); });
  };
  std::thread other(caller);
  caller();
  other.join();
  CHECK(sum.load() == 2 * 200 * (5000L * 4999 / 2));
}

TEST_CASE("parallel_pieces covers 0 .. n - 1 in consecutive pieces", "[unit][threads]") {
  for (int threads : {1, 2, 3}) {
    Threads t(threads);
    const long n = 10007;
    std::vector<int> seen(size_t(n), 0);
    long last_end = 0;
    std::vector<std::pair<long, long>> pieces(64);
    const int count = parallel_pieces(n, 100, [&](int p, long b, long e) {
      pieces[size_t(p)] = {b, e};
      for (long i = b; i < e; ++i) ++seen[size_t(i)];
    });
    CHECK(count == threads);
    for (int p = 0; p < count; ++p) {
      CHECK(pieces[size_t(p)].first == last_end);
      last_end = pieces[size_t(p)].second;
    }
    CHECK(last_end == n);
    for (long i = 0; i < n; ++i) REQUIRE(seen[size_t(i)] == 1);
  }
}

TEST_CASE("parallel_pieces starts its pieces at multiples of 8 (given cuts too)", "[unit][threads]") {
  Threads t(2);
  const long n = 6002;  // equal halves would start the second piece at 3001
  auto starts = [&](const std::vector<long>* cuts) {
    std::vector<std::pair<long, long>> pieces(2);
    parallel_pieces(n, 100, [&](int p, long b, long e) { pieces[size_t(p)] = {b, e}; }, cuts);
    return pieces;
  };
  const auto even = starts(nullptr);
  CHECK(even[0] == std::make_pair(0L, 3000L));
  CHECK(even[1] == std::make_pair(3000L, n));
  const std::vector<long> cuts{0, 1237, n};  // as a law publishes them (Scene::particle_cuts)
  const auto given = starts(&cuts);
  CHECK(given[0] == std::make_pair(0L, 1232L));
  CHECK(given[1] == std::make_pair(1232L, n));
  const std::vector<long> stale{0, 1237, n - 1};  // for another particle count: ignored
  CHECK(starts(&stale)[1].first == 3000);
}

TEST_CASE("the runnable thread count is read from a /proc/loadavg line, or refused", "[unit][threads]") {
  CHECK(ThreadTeam::runnable_threads("0.80 1.24 1.30 2/115 29755\n") == 2);
  CHECK(ThreadTeam::runnable_threads("12.00 9.50 3.25 17/2048 1") == 17);
  CHECK(ThreadTeam::runnable_threads("0.80 1.24 1.30 /115 29755") == -1);  // no digits
  CHECK(ThreadTeam::runnable_threads("0.80 1.24 1.30 2 115") == -1);       // no slash
  CHECK(ThreadTeam::runnable_threads("0.80 1.24") == -1);                  // too short
  CHECK(ThreadTeam::runnable_threads("") == -1);
}
