#pragma once
// The pair table: every pair (i < j) that may interact, as found by the collider, plus the
// per-pair state that contact laws attach to it. The table is rebuilt only when the collider
// says so; rebuild() carries each surviving pair's state over, so a law's contact history
// (contact pointers, bonded flag, ...) persists. Pairs that are bonded are never dropped by a
// rebuild: only the law that bonded them may break them (and book the energy).
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <typeinfo>
#include <vector>

#include "core/big_vector.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"

namespace boost::archive {
class binary_oarchive;
}

namespace agglo {

// Checkpoints save a per-pair state type T
//  - byte for byte when T is trivially copyable, or trivially destructible with standard
//    layout (plain structs of numbers and Eigen fixed-size vectors/quaternions, whose copy
//    constructors are user-provided but which own no memory);
//  - otherwise through T's Boost.Serialization member `template <class Ar> void serialize(Ar&,
//    unsigned)`; the file that defines T must then include core/checkpoint.hpp;
//  - any other type makes writing a checkpoint fail with a message naming the state's key.
template <class T>
inline constexpr bool pair_state_bytewise =
    std::is_trivially_copyable_v<T> ||
    (std::is_trivially_destructible_v<T> && std::is_standard_layout_v<T> &&
     std::is_default_constructible_v<T>);
template <class T>
concept pair_state_serializable =
    requires(T& t, boost::archive::binary_oarchive& ar) { t.serialize(ar, 0u); };
namespace detail {
// Defined in core/checkpoint.hpp (Boost.Serialization of a whole state array).
template <class T>
void save_pair_states(const BigVector<T>& v, std::string& out);
template <class T>
void load_pair_states(BigVector<T>& v, const std::string& in);
}  // namespace detail

// Type-erased per-pair array, so that PairList can reorder states it does not know.
class PairStateBase {
 public:
  virtual ~PairStateBase() = default;
  // New index k takes old index from[k]; from[k] < 0 means a new pair (default state).
  // flipped[k] != 0 (if given) means the pair's two particles swapped roles (first <-> second).
  virtual void remap(const std::vector<int64_t>& from, const std::vector<uint8_t>* flipped) = 0;
  // The same for a `from` whose entries >= 0 increase strictly (a rebuild: pairs kept in
  // their order, some dropped, some new), done in place.
  virtual void remap_ascending(const std::vector<int64_t>& from) = 0;
  // remap() in parts that may run in parallel: size the new array for m pairs,
  // fill new indices [begin, end) (reading only the old array), then make it the array.
  virtual void remap_prepare(size_t m) = 0;
  virtual void remap_part(const std::vector<int64_t>& from, const std::vector<uint8_t>* flipped,
                          size_t begin, size_t end) = 0;
  virtual void remap_commit() = 0;
  virtual const std::type_info& type() const = 0;
  // Checkpoints: "bytes", "boost" or "" (cannot be saved); element size; the array as bytes,
  // and back (load() throws agglo::Error if the bytes do not fit).
  virtual const char* codec() const { return ""; }
  virtual size_t element_size() const { return 0; }
  virtual size_t count() const { return 0; }
  virtual void save(std::string& out) const {}
  virtual void load(const std::string& in, size_t n) {}
};

template <class T>
class PairState final : public PairStateBase {
 public:
  BigVector<T> data;
  // A state type with a flip() member is told when its pair's particles swap roles.
  void remap(const std::vector<int64_t>& from, const std::vector<uint8_t>* flipped) override {
    remap_prepare(from.size());
    // In parallel for large tables (a pure copy: the same result on any number of threads).
    parallel_pieces(long(from.size()), 4096, [&](int, long b, long e) { fill(from, flipped, size_t(b), size_t(e)); });
    remap_commit();
  }
  void remap_prepare(size_t m) override {
    // Into the spare array of the last remap (no allocation, no fresh pages once sizes settle:
    // it is reserved with room for the table to grow).
    if (spare_.capacity() < m) spare_.reserve(m + m / 8);
    spare_.resize(m);
  }
  void remap_part(const std::vector<int64_t>& from, const std::vector<uint8_t>* flipped, size_t begin,
                  size_t end) override {
    fill(from, flipped, begin, end);
  }
  void remap_commit() override { data.swap(spare_); }
  void remap_ascending(const std::vector<int64_t>& from) override {
    // In place, so a rebuild moves each state once within one array (no second array to
    // write, which costs a read of every line first). Two passes, so that no state is
    // overwritten before it is read: those moving toward the front (from[k] > k) in ascending
    // order, then those moving toward the back and the new ones in descending order. A state
    // with from[k] == k stays where it is.
    const long m = long(from.size());
    long last = m - 1;  // the largest source is the last one
    while (last >= 0 && from[size_t(last)] < 0) --last;
    const size_t need = std::max(size_t(m), last >= 0 ? size_t(from[size_t(last)]) + 1 : 0);
    if (need > data.size()) data.resize(need);
    for (long k = 0; k < m; ++k)
      if (from[size_t(k)] > k) data[size_t(k)] = std::move(data[size_t(from[size_t(k)])]);
    for (long k = m - 1; k >= 0; --k) {
      const int64_t f = from[size_t(k)];
      if (f < 0) data[size_t(k)] = T{};
      else if (f < k) data[size_t(k)] = std::move(data[size_t(f)]);
    }
    data.resize(size_t(m));
  }
  const std::type_info& type() const override { return typeid(T); }

  const char* codec() const override {
    if constexpr (pair_state_bytewise<T>) return "bytes";
    else if constexpr (pair_state_serializable<T>) return "boost";
    else return "";
  }
  size_t element_size() const override { return sizeof(T); }
  size_t count() const override { return data.size(); }
  void save(std::string& out) const override {
    if constexpr (pair_state_bytewise<T>) {
      out.assign(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T));
    } else if constexpr (pair_state_serializable<T>) {
      detail::save_pair_states(data, out);
    }
  }
  void load(const std::string& in, size_t n) override {
    if constexpr (pair_state_bytewise<T>) {
      if (in.size() != n * sizeof(T)) throw Error("pair state has the wrong size", "PairState");
      data.assign(n, T{});
      if (n) std::memcpy(static_cast<void*>(data.data()), in.data(), in.size());
    } else if constexpr (pair_state_serializable<T>) {
      detail::load_pair_states(data, in);
      if (data.size() != n) throw Error("pair state has the wrong length", "PairState");
    }
  }

 private:
  void fill(const std::vector<int64_t>& from, const std::vector<uint8_t>* flipped, size_t begin, size_t end) {
    for (size_t k = begin; k < end; ++k) {
      if (from[k] < 0) {
        spare_[k] = T{};
        continue;
      }
      spare_[k] = std::move(data[size_t(from[k])]);
      if constexpr (requires(T& t) { t.flip(); })
        if (flipped && (*flipped)[k]) spare_[k].flip();
    }
  }
  BigVector<T> spare_;
};

class PairList {
 public:
  BigVector<uint32_t> first, second;  // first[k] < second[k]
  BigVector<uint8_t> bonded;          // 1 while the law holds the pair in contact

  size_t size() const { return first.size(); }
  uint64_t generation() const { return generation_; }

  // Replaces the pairs by `pairs` (each (i, j) with i < j, sorted, unique) merged with every
  // currently bonded pair; states follow their pair. Marks the per-particle index stale (it is
  // rebuilt on its next use).
  void rebuild(std::vector<std::pair<uint32_t, uint32_t>> pairs, size_t n_particles);
  // The same, working in the caller's array (its contents are used up, its capacity is kept
  // for the next build: a collider that rebuilds often then does not allocate). With `parts`
  // (ascending particle indices from 0 to n_particles, one part per thread), each part merges
  // the pairs whose first particle lies in it, in parallel; the result is the same.
  void rebuild_from(std::vector<std::pair<uint32_t, uint32_t>>& pairs, size_t n_particles,
                    const std::vector<long>* parts = nullptr);

  // Per-pair state of type T under `key`, created on first use, sized like the table. (A
  // law asks for its state every step: looking it up allocates nothing.)
  template <class T>
  BigVector<T>& state(std::string_view key) {
    auto it = states_.find(key);
    if (it == states_.end()) it = states_.emplace(std::string(key), std::make_unique<PairState<T>>()).first;
    auto& slot = it->second;
    if (slot->type() != typeid(T))
      throw Error("pair state '" + std::string(key) + "' requested with a different type", "PairList");
    auto& v = static_cast<PairState<T>&>(*slot).data;
    if (v.size() != size()) v.resize(size());
    return v;
  }

  // Pairs of particle i: pair indices in incident[offsets[i] .. offsets[i+1]), ascending.
  // Built on the first call after a change of the table (not thread-safe: call it outside
  // parallel regions).
  const std::vector<uint32_t>& offsets() const {
    if (!index_valid_) reindex();
    return offsets_;
  }
  const std::vector<uint32_t>& incident() const {
    if (!index_valid_) reindex();
    return incident_;
  }

  size_t bonded_count() const;

  // Checkpoints (core/checkpoint.cpp): every state array by key, and replacing the whole table
  // by a saved one. restore() resets existing state arrays to default values of the new size
  // (load them afterwards) and marks the per-particle index stale.
  using States = std::map<std::string, std::unique_ptr<PairStateBase>, std::less<>>;
  const States& states() const { return states_; }
  void restore(std::vector<uint32_t> first, std::vector<uint32_t> second,
               std::vector<uint8_t> bonded, size_t n_particles);
  // Renumbers particles after Particles::permute(order) (new k = old order[k]). With `parts`
  // (as for rebuild_from, in new indices), each part orders the pairs whose new first
  // particle lies in it, in parallel; the result is the same.
  void renumber(const std::vector<uint32_t>& order, size_t n_particles,
                const std::vector<long>* parts = nullptr);
  void clear();

 private:
  void invalidate_index(size_t n_particles);  // the table changed: new generation, index stale
  bool merge_in_parts(const std::vector<std::pair<uint32_t, uint32_t>>& pairs, const std::vector<long>& parts);
  void renumber_in_parts(size_t n_particles, const std::vector<long>& parts);
  void reindex() const;
  States states_;
  // The per-particle index, built on demand (for per-particle gathers; no engine uses it now).
  mutable std::vector<uint32_t> offsets_, incident_, fill_;
  mutable bool index_valid_ = false;
  size_t index_particles_ = 0;
  // Scratch of rebuild() and renumber(), kept so that they do not allocate (those swapped with
  // the table's own arrays have their type).
  std::vector<int64_t> from_;
  BigVector<uint8_t> bonded_scratch_;
  std::vector<uint8_t> swapped_, flipped_;
  BigVector<uint32_t> new_first_, new_second_;
  std::vector<uint32_t> new_index_, start_, order_;
  std::vector<std::pair<uint32_t, uint32_t>> renamed_;
  std::vector<std::vector<uint32_t>> grouped_;  // renumber_in_parts: each part's pairs by destination
  uint64_t generation_ = 0;
};

}  // namespace agglo
