# The two vCPUs' speeds and their cache-line hand-off, right now (compare_lammps.py runs it
# around every round; no dependencies).
add_executable(agglo_core_speed micro/core_speed.cpp)
find_package(Threads REQUIRED)
target_link_libraries(agglo_core_speed PRIVATE Threads::Threads)
# Separate multiplies and adds (no FMA contraction): the variant whose time differed most
# between the two vCPUs when they did.
target_compile_options(agglo_core_speed PRIVATE -ffp-contract=off)

# Micro-benchmarks of the hot parts (Google Benchmark; optional: Debian libbenchmark-dev).
#   build/bench/agglo_micro [--benchmark_filter=...]
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(agglo_micro micro/micro.cpp)
  target_link_libraries(agglo_micro PRIVATE agglo_plugins benchmark::benchmark)
  # What the machine charges for threads, cache-line hand-offs and DRAM (no agglo code).
  add_executable(agglo_machine micro/machine.cpp)
  target_link_libraries(agglo_machine PRIVATE benchmark::benchmark OpenMP::OpenMP_CXX)
  # What one hand-out of work to the thread team costs.
  add_executable(agglo_team micro/team.cpp)
  target_link_libraries(agglo_team PRIVATE agglo_core benchmark::benchmark)
else()
  message(STATUS "bench/: Google Benchmark not found (apt-get install libbenchmark-dev); no micro-benchmarks")
endif()
