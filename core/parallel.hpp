#pragma once
// Whether a loop should start threads. Entering an OpenMP region costs a system call here
// even when the team has one thread (libgomp wakes its barrier's waiters unconditionally:
// about 1.3 us on this machine, bench/micro/machine.cpp), which is several per cent of a step
// of a small scene; so loops too short to gain, or run with one thread, skip the region
// (an `if` clause would not: a region with if(false) still ends with that call).
#include <omp.h>

namespace agglo {

inline bool worth_threads(long items, long min_items) {
  return items > min_items && omp_get_max_threads() > 1;
}

// body(i) for i in [0, n): split statically over the threads when worth_threads(n, min_items),
// else a plain loop. For bodies whose iterations are independent (the result does not depend
// on the split).
template <class Body>
void parallel_for(long n, long min_items, const Body& body) {
  if (worth_threads(n, min_items)) {
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; ++i) body(i);
  } else {
    for (long i = 0; i < n; ++i) body(i);
  }
}

}  // namespace agglo
