#pragma once
// Whether a loop should start threads. Entering an OpenMP region costs a system call here
// even when the team has one thread (libgomp wakes its barrier's waiters unconditionally:
// about 1.3 us on this machine, bench/micro/machine.cpp), which is several per cent of a step
// of a small scene; so loops too short to gain, or run with one thread, skip the region.
#include <omp.h>

namespace agglo {

inline bool worth_threads(long items, long min_items) {
  return items > min_items && omp_get_max_threads() > 1;
}

}  // namespace agglo
