#include "core/pairs.hpp"

namespace agglo {

namespace {
uint64_t key(uint32_t i, uint32_t j) { return (uint64_t(i) << 32) | j; }
using PairVec = std::vector<std::pair<uint32_t, uint32_t>>;

// The merge of the new pairs [nb, ne) (sorted) with the old table's [ob, oe): the union of the
// new pairs and the bonded old ones (bonded pairs always survive, whatever the collider saw),
// each with its old index (-1: new), in order: keep(i, j, from, bonded) for each.
template <class Keep>
void merge(const PairVec& pairs, size_t nb, size_t ne, const PairList& old, size_t ob, size_t oe,
           const Keep& keep) {
  const uint32_t *first = old.first.data(), *second = old.second.data();
  const uint8_t* bonded = old.bonded.data();
  size_t o = ob;
  for (size_t k = nb; k < ne; ++k) {
    const uint64_t want = key(pairs[k].first, pairs[k].second);
    if (k > 0 && want == key(pairs[k - 1].first, pairs[k - 1].second)) continue;  // duplicate
    for (; o < oe && key(first[o], second[o]) < want; ++o)
      if (bonded[o]) keep(first[o], second[o], int64_t(o), uint8_t(1));
    if (o < oe && key(first[o], second[o]) == want) {
      keep(pairs[k].first, pairs[k].second, int64_t(o), bonded[o]);
      ++o;
    } else {
      keep(pairs[k].first, pairs[k].second, int64_t(-1), uint8_t(0));
    }
  }
  for (; o < oe; ++o)
    if (bonded[o]) keep(first[o], second[o], int64_t(o), uint8_t(1));
}
}  // namespace

void PairList::rebuild(std::vector<std::pair<uint32_t, uint32_t>> pairs, size_t n_particles) {
  rebuild_from(pairs, n_particles);
}

void PairList::rebuild_from(std::vector<std::pair<uint32_t, uint32_t>>& pairs, size_t n_particles,
                            const std::vector<long>* parts) {
  if (parts && parts->size() > 2 && merge_in_parts(pairs, *parts)) {
    pairs.clear();
    invalidate_index(n_particles);
    return;
  }
  // A collider that hands its pairs sorted (both of ours do) costs one linear merge here.
  if (!std::is_sorted(pairs.begin(), pairs.end())) std::sort(pairs.begin(), pairs.end());
  new_first_.clear(), new_second_.clear(), from_.clear(), bonded_scratch_.clear();
  merge(pairs, 0, pairs.size(), *this, 0, size(), [&](uint32_t i, uint32_t j, int64_t from, uint8_t b) {
    new_first_.push_back(i), new_second_.push_back(j), from_.push_back(from);
    bonded_scratch_.push_back(b);
  });
  pairs.clear();
  first.swap(new_first_), second.swap(new_second_), bonded.swap(bonded_scratch_);
  for (auto& [name, s] : states_) s->remap_ascending(from_);  // the merge keeps the old order
  invalidate_index(n_particles);
}

// rebuild_from's merge with part q taking the new and old pairs whose first particle lies in
// [parts[q], parts[q + 1]): each part counts its pairs, then writes them and moves their
// states (into a new array: in place, a part could overwrite a state the next one has yet to
// read) after the parts before it. False, with nothing changed, if the pairs are not sorted.
bool PairList::merge_in_parts(const PairVec& pairs, const std::vector<long>& parts) {
  const int np = int(parts.size()) - 1;
  if (np > ThreadTeam::kMaxThreads || !std::is_sorted(parts.begin(), parts.end())) return false;
  struct Part {
    size_t nb, ne, ob, oe;  // its new and old pairs
    size_t at, count;       // where its merged pairs go, and how many
    bool sorted;
  } part[ThreadTeam::kMaxThreads];
  auto& team = ThreadTeam::instance();
  team.run(np, [&](int q) {
    Part& t = part[q];
    auto new_at = [&](long c) {
      return size_t(std::lower_bound(pairs.begin(), pairs.end(), c, [](const auto& pr, long v) { return long(pr.first) < v; }) -
                    pairs.begin());
    };
    auto old_at = [&](long c) {
      return size_t(std::lower_bound(first.begin(), first.end(), c, [](uint32_t f, long v) { return long(f) < v; }) -
                    first.begin());
    };
    t.nb = q == 0 ? 0 : new_at(parts[size_t(q)]);
    t.ne = q == np - 1 ? pairs.size() : new_at(parts[size_t(q) + 1]);
    t.ob = q == 0 ? 0 : old_at(parts[size_t(q)]);
    t.oe = q == np - 1 ? size() : old_at(parts[size_t(q) + 1]);
    // Sorted within the part and up to the next part's first pair: all parts so means all
    // sorted.
    t.sorted = t.nb <= t.ne && std::is_sorted(pairs.begin() + long(t.nb), pairs.begin() + long(std::min(t.ne + 1, pairs.size())));
    t.count = 0;
    if (t.sorted) merge(pairs, t.nb, t.ne, *this, t.ob, t.oe, [&](uint32_t, uint32_t, int64_t, uint8_t) { ++t.count; });
  });
  size_t m = 0;
  for (int q = 0; q < np; ++q) {
    if (!part[q].sorted) return false;
    part[q].at = m, m += part[q].count;
  }
  new_first_.resize(m), new_second_.resize(m), from_.resize(m), bonded_scratch_.resize(m);
  for (auto& [name, s] : states_) s->remap_prepare(m);
  team.run(np, [&](int q) {
    const Part& t = part[q];
    size_t at = t.at;
    merge(pairs, t.nb, t.ne, *this, t.ob, t.oe, [&](uint32_t i, uint32_t j, int64_t from, uint8_t b) {
      new_first_[at] = i, new_second_[at] = j, from_[at] = from, bonded_scratch_[at] = b;
      ++at;
    });
    for (auto& [name, s] : states_) s->remap_part(from_, nullptr, t.at, t.at + t.count);
  });
  first.swap(new_first_), second.swap(new_second_), bonded.swap(bonded_scratch_);
  for (auto& [name, s] : states_) s->remap_commit();
  return true;
}

void PairList::invalidate_index(size_t n_particles) {
  index_particles_ = n_particles;
  index_valid_ = false;
  ++generation_;
}

void PairList::reindex() const {
  const size_t n = index_particles_;
  offsets_.assign(n + 1, 0);
  for (size_t k = 0; k < size(); ++k) ++offsets_[first[k] + 1], ++offsets_[second[k] + 1];
  for (size_t i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
  incident_.resize(2 * size());
  fill_.assign(offsets_.begin(), offsets_.end() - 1);
  for (size_t k = 0; k < size(); ++k) {  // k ascending, so each particle's list is sorted
    incident_[fill_[first[k]]++] = uint32_t(k);
    incident_[fill_[second[k]]++] = uint32_t(k);
  }
  index_valid_ = true;
}

size_t PairList::bonded_count() const {
  size_t c = 0;
  for (auto b : bonded) c += b;
  return c;
}

void PairList::renumber(const std::vector<uint32_t>& order, size_t n, const std::vector<long>* parts) {
  // (All scratch is kept between calls: a run that renumbers often touches no fresh pages.)
  new_index_.resize(order.size());
  parallel_for(long(order.size()), 4096, [&](long k) { new_index_[order[size_t(k)]] = uint32_t(k); }, parts);
  if (parts && parts->size() > 2 && parts->size() <= size_t(ThreadTeam::kMaxThreads) + 1 &&
      parts->front() == 0 && parts->back() == long(n) && std::is_sorted(parts->begin(), parts->end()))
    return renumber_in_parts(n, *parts);
  const size_t m = size();
  renamed_.resize(m), swapped_.resize(m);
  start_.assign(n + 1, 0);
  for (size_t k = 0; k < m; ++k) {
    const uint32_t a = new_index_[first[k]], b = new_index_[second[k]];
    swapped_[k] = a > b;
    renamed_[k] = a < b ? std::make_pair(a, b) : std::make_pair(b, a);
    ++start_[renamed_[k].first + 1];
  }
  // The new order of the pairs: counting sort by first, then insertion sort of each (short)
  // run by second; O(M) where a comparison sort was most of a renumbering.
  for (size_t i = 0; i < n; ++i) start_[i + 1] += start_[i];
  order_.resize(m);
  for (size_t k = 0; k < m; ++k) order_[start_[renamed_[k].first]++] = uint32_t(k);
  for (size_t i = 0, b = 0; i < n; b = start_[i], ++i)  // start_[i] is now the end of run i
    for (size_t k = b + 1; k < start_[i]; ++k)
      for (size_t q = k; q > b && renamed_[order_[q]].second < renamed_[order_[q - 1]].second; --q)
        std::swap(order_[q], order_[q - 1]);
  from_.resize(m), bonded_scratch_.resize(m), flipped_.resize(m);
  for (size_t k = 0; k < m; ++k) {
    const uint32_t o = order_[k];
    from_[k] = int64_t(o);
    first[k] = renamed_[o].first;
    second[k] = renamed_[o].second;
    bonded_scratch_[k] = bonded[o];
    flipped_[k] = swapped_[o];
  }
  bonded.swap(bonded_scratch_);
  for (auto& [name, s] : states_) s->remap(from_, &flipped_);
  invalidate_index(n);
}

// renumber() with part q ordering the pairs whose new first particle lies in [parts[q],
// parts[q + 1]): first each part renames the old pairs whose first particle lies there (those
// it gave its particles, mostly) and groups them by the part of their new first particle; then
// each part counting-sorts the pairs it was given, as the serial code does, after those of the
// parts before it.
void PairList::renumber_in_parts(size_t n, const std::vector<long>& parts) {
  const int np = int(parts.size()) - 1;
  const size_t m = size();
  auto owner = [&](uint32_t i) {
    int q = 0;
    while (q + 1 < np && long(i) >= parts[size_t(q) + 1]) ++q;
    return q;
  };
  renamed_.resize(m), swapped_.resize(m), order_.resize(m);
  grouped_.resize(size_t(np));
  size_t group_at[ThreadTeam::kMaxThreads][ThreadTeam::kMaxThreads + 1];  // [q][r]: start
  auto& team = ThreadTeam::instance();
  team.run(np, [&](int q) {
    auto old_at = [&](long c) {
      return size_t(std::lower_bound(first.begin(), first.end(), c, [](uint32_t f, long v) { return long(f) < v; }) -
                    first.begin());
    };
    const size_t k0 = q == 0 ? 0 : old_at(parts[size_t(q)]), k1 = q == np - 1 ? m : old_at(parts[size_t(q) + 1]);
    size_t* const at = group_at[q];
    std::fill(at, at + np + 1, 0);
    for (size_t k = k0; k < k1; ++k) {
      const uint32_t a = new_index_[first[k]], b = new_index_[second[k]];
      swapped_[k] = a > b;
      renamed_[k] = a < b ? std::make_pair(a, b) : std::make_pair(b, a);
      ++at[owner(renamed_[k].first) + 1];
    }
    for (int r = 0; r < np; ++r) at[r + 1] += at[r];
    auto& mine = grouped_[size_t(q)];
    // (With room to spare, half an equal share: the parts follow the threads' measured times,
    // and an exact fit would allocate each time one grows.)
    if (mine.capacity() < k1 - k0) mine.reserve(k1 - k0 + m / (2 * size_t(np)));
    mine.resize(k1 - k0);
    size_t fill[ThreadTeam::kMaxThreads];
    std::copy(at, at + np, fill);
    for (size_t k = k0; k < k1; ++k) mine[fill[owner(renamed_[k].first)]++] = uint32_t(k);
  });
  size_t pairs_of[ThreadTeam::kMaxThreads + 1];
  pairs_of[0] = 0;
  for (int r = 0; r < np; ++r) {
    size_t c = 0;
    for (int q = 0; q < np; ++q) c += group_at[q][r + 1] - group_at[q][r];
    pairs_of[r + 1] = pairs_of[r] + c;
  }
  from_.resize(m), bonded_scratch_.resize(m), flipped_.resize(m);
  start_.resize(n + size_t(np));  // part r's counts in [parts[r] + r, parts[r + 1] + r]
  for (auto& [name, s] : states_) s->remap_prepare(m);
  team.run(np, [&](int r) {
    const size_t b = size_t(parts[size_t(r)]), e = size_t(parts[size_t(r) + 1]);
    uint32_t* const start = start_.data() + b + size_t(r);  // start[i - b]: particle i's next slot
    std::fill(start, start + (e - b) + 1, 0u);
    for (int q = 0; q < np; ++q)
      for (size_t g = group_at[q][r]; g < group_at[q][r + 1]; ++g) ++start[renamed_[grouped_[size_t(q)][g]].first - b + 1];
    start[0] = uint32_t(pairs_of[r]);
    for (size_t i = 0; i < e - b; ++i) start[i + 1] += start[i];
    for (int q = 0; q < np; ++q)
      for (size_t g = group_at[q][r]; g < group_at[q][r + 1]; ++g) {
        const uint32_t k = grouped_[size_t(q)][g];
        order_[start[renamed_[k].first - b]++] = k;
      }
    // start[i - b] is now the end of particle i's run.
    for (size_t i = 0, r0 = pairs_of[r]; i < e - b; r0 = start[i], ++i)
      for (size_t k = r0 + 1; k < start[i]; ++k)
        for (size_t w = k; w > r0 && renamed_[order_[w]].second < renamed_[order_[w - 1]].second; --w)
          std::swap(order_[w], order_[w - 1]);
    for (size_t k = pairs_of[r]; k < pairs_of[r + 1]; ++k) {
      const uint32_t o = order_[k];
      from_[k] = int64_t(o);
      first[k] = renamed_[o].first;  // (no part reads first[] any more)
      second[k] = renamed_[o].second;
      bonded_scratch_[k] = bonded[o];
      flipped_[k] = swapped_[o];
    }
    for (auto& [name, s] : states_) s->remap_part(from_, &flipped_, pairs_of[r], pairs_of[r + 1]);
  });
  bonded.swap(bonded_scratch_);
  for (auto& [name, s] : states_) s->remap_commit();
  invalidate_index(n);
}

void PairList::restore(std::vector<uint32_t> f, std::vector<uint32_t> s, std::vector<uint8_t> b,
                       size_t n_particles) {
  if (f.size() != s.size() || f.size() != b.size())
    throw Error("pair arrays of different lengths", "PairList.restore");
  for (size_t k = 0; k < f.size(); ++k)
    if (f[k] >= s[k] || s[k] >= n_particles)
      throw Error("pair " + std::to_string(k) + " is not (i < j < n)", "PairList.restore");
  first.assign(f.begin(), f.end()), second.assign(s.begin(), s.end()), bonded.assign(b.begin(), b.end());
  const std::vector<int64_t> fresh(first.size(), -1);
  for (auto& [name, st] : states_) st->remap(fresh, nullptr);
  invalidate_index(n_particles);
}

void PairList::clear() {
  first.clear(), second.clear(), bonded.clear();
  for (auto& [name, s] : states_) s->remap({}, nullptr);
  invalidate_index(0);
}

}  // namespace agglo
