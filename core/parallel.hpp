#pragma once
// The per-step loops over particles and pairs, split into equal consecutive pieces over the
// threads of core/thread_team.hpp. Whether a loop should use threads at all: handing out
// work costs about 1 us here (build/bench/agglo_team), more than a short loop gains.
#include <algorithm>
#include <vector>

#include "core/thread_team.hpp"

namespace agglo {

inline bool worth_threads(long items, long min_items) {
  return items > min_items && ThreadTeam::threads() > 1;
}

// Pieces start at multiples of kPieceAlign (but the first at 0, and the end at n): a
// vectorised loop then takes every element in the same vector lanes as a serial loop over
// [0, n) would. Its scalar remainder may round differently (the compiler contracts a * b + c
// into one FMA in one and not the other), so a piece ending elsewhere would make the result
// depend on the thread count.
constexpr long kPieceAlign = 8;
inline long aligned_start(long at, long n) { return at >= n ? n : at - at % kPieceAlign; }

// The start of piece `part` of `parts` equal pieces of [0, n) (piece p is [at(p), at(p + 1))).
inline long piece_start(long n, int parts, int part) {
  return aligned_start(long((__int128)n * part / parts), n);
}

// body(begin, end) for consecutive pieces of [0, n), one per thread when worth_threads(n,
// min_items), else once for all of it. Returns the number of pieces: piece p is the one
// body saw as the p-th (bodies that reduce keep a partial result per piece).
// With `cuts` (parts + 1 ascending starts from 0 to n, one piece per thread), the pieces are
// those (aligned as above) instead of equal ones; cuts of another size or for another n are
// ignored.
template <class Body>
int parallel_pieces(long n, long min_items, const Body& body, const std::vector<long>* cuts = nullptr) {
  if (!worth_threads(n, min_items)) {
    body(0, 0L, n);
    return 1;
  }
  const int parts = ThreadTeam::threads();
  const bool given = cuts && int(cuts->size()) == parts + 1 && cuts->front() == 0 && cuts->back() == n;
  const long* at = given ? cuts->data() : nullptr;
  ThreadTeam::instance().run(parts, [&](int p) {
    body(p, at ? aligned_start(at[p], n) : piece_start(n, parts, p),
         at ? aligned_start(at[p + 1], n) : piece_start(n, parts, p + 1));
  });
  return parts;
}

// body(i) for i in [0, n), in pieces as above. For bodies whose iterations are independent
// (the result does not depend on the split).
template <class Body>
void parallel_for(long n, long min_items, const Body& body, const std::vector<long>* cuts = nullptr) {
  parallel_pieces(n, min_items, [&](int, long begin, long end) {
    for (long i = begin; i < end; ++i) body(i);
  }, cuts);
}

}  // namespace agglo
