#pragma once
// BigVector: the arrays that every step streams through (the particles' fields, the pair table
// and its states). Blocks of 512 KiB and more are mapped in whole 2 MiB huge pages (transparent
// huge pages requested), so that a scene of 10^4 to 10^6 grains needs a few dozen TLB entries a
// step instead of thousands of 4 KiB pages' worth (docs/performance.md, "What made it fast":
// 11 % less time a step at 10^5 grains, 8-9 % at 2 x 25 000, whose arrays are 0.6-1.6 MB).
// The price: a block may hold up to 2 MiB it does not use. Smaller blocks are ordinary
// allocations. Where the kernel grants no huge pages (transparent_hugepage "never"), only the
// alignment and the unused tail of the mapping differ.
#include <sys/mman.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <new>
#include <vector>

namespace agglo {

inline constexpr size_t kHugePage = size_t(2) << 20;

// Bytes in the mappings of large BigVector blocks now (not malloc's, so memory accounting that
// asks malloc adds them).
inline std::atomic<size_t>& big_vector_mapped_bytes() {
  static std::atomic<size_t> bytes{0};
  return bytes;
}

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}

  T* allocate(size_t n) {
    if (n > std::numeric_limits<size_t>::max() / sizeof(T) - kHugePage) throw std::bad_array_new_length();
    const size_t bytes = n * sizeof(T);
    if (bytes < kHugeFrom) return static_cast<T*>(::operator new(bytes, std::align_val_t(alignment)));
    // A mapping one huge page longer, trimmed to start on a huge page, in whole huge pages.
    const size_t length = in_huge_pages(bytes);
    void* raw = mmap(nullptr, length + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const uintptr_t at = (reinterpret_cast<uintptr_t>(raw) + kHugePage - 1) & ~(kHugePage - 1);
    const size_t head = at - reinterpret_cast<uintptr_t>(raw);
    if (head > 0) munmap(raw, head);
    munmap(reinterpret_cast<void*>(at + length), kHugePage - head);
    madvise(reinterpret_cast<void*>(at), length, MADV_HUGEPAGE);  // a request
    big_vector_mapped_bytes() += length;
    return reinterpret_cast<T*>(at);
  }
  void deallocate(T* p, size_t n) noexcept {
    const size_t bytes = n * sizeof(T);
    if (bytes < kHugeFrom) ::operator delete(p, std::align_val_t(alignment));
    else munmap(p, in_huge_pages(bytes)), big_vector_mapped_bytes() -= in_huge_pages(bytes);
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }

 private:
  static constexpr size_t alignment = alignof(T) > alignof(std::max_align_t) ? alignof(T) : alignof(std::max_align_t);
  static constexpr size_t kHugeFrom = size_t(512) << 10;  // (256 KiB measured no better)
  static size_t in_huge_pages(size_t bytes) { return (bytes + kHugePage - 1) / kHugePage * kHugePage; }
};

template <class T>
using BigVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace agglo
