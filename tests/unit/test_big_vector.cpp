// BigVector (core/big_vector.hpp): large blocks start on a huge page and carry the kernel's
// "huge pages wanted" flag; small ones are ordinary allocations with their type's alignment;
// contents survive growth, copies and swaps between the two kinds.
#include <catch2/catch.hpp>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/stat.h>

#include "core/big_vector.hpp"
#include "core/vec.hpp"

using namespace agglo;

namespace {

// The VmFlags line of the mapping that holds `p` (/proc/self/smaps), or "" if none is found.
std::string vm_flags(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  const auto at = reinterpret_cast<uintptr_t>(p);
  bool inside = false;
  for (std::string line; std::getline(smaps, line);) {
    unsigned long lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') inside = lo <= at && at < hi;
    else if (inside && line.rfind("VmFlags:", 0) == 0) return line;
  }
  return "";
}

bool huge_pages_configurable() {
  struct stat s;
  return stat("/sys/kernel/mm/transparent_hugepage/enabled", &s) == 0;
}

}  // namespace

TEST_CASE("a large BigVector starts on a huge page and asks for huge pages", "[unit][memory]") {
  BigVector<Vec3> v(200000);  // 4.8 MB
  REQUIRE(reinterpret_cast<uintptr_t>(v.data()) % kHugePage == 0);
  if (huge_pages_configurable()) CHECK(vm_flags(v.data()).find(" hg") != std::string::npos);
  for (size_t i = 0; i < v.size(); ++i) v[i] = Vec3(double(i), -double(i), 0.5);
  v.resize(500000, Vec3(1, 2, 3));  // grows into a new block
  REQUIRE(reinterpret_cast<uintptr_t>(v.data()) % kHugePage == 0);
  CHECK(v[199999] == Vec3(199999, -199999, 0.5));
  CHECK(v[200000] == Vec3(1, 2, 3));
  BigVector<Vec3> small(10, Vec3(4, 5, 6));
  small.swap(v);
  CHECK(small.size() == 500000);
  CHECK(small[123] == Vec3(123, -123, 0.5));
  CHECK(v.size() == 10);
  const BigVector<Vec3> copy = small;
  CHECK(copy == small);
}

TEST_CASE("a middle-sized BigVector and a large one's tail are on huge pages too", "[unit][memory]") {
  // 1.2 MB, less than a huge page: small pages only before the twentieth pass (8 % slower at
  // 2 x 25 000 grains, whose particle arrays are this size).
  BigVector<Vec3> middle(50000, Vec3(1, 2, 3));
  REQUIRE(reinterpret_cast<uintptr_t>(middle.data()) % kHugePage == 0);
  // 2.4 MB: one whole huge page and a tail of 0.4 MB, which had small pages.
  BigVector<Vec3> large(100000, Vec3(4, 5, 6));
  REQUIRE(reinterpret_cast<uintptr_t>(large.data()) % kHugePage == 0);
  if (huge_pages_configurable()) {
    CHECK(vm_flags(middle.data()).find(" hg") != std::string::npos);
    CHECK(vm_flags(&middle.back()).find(" hg") != std::string::npos);
    CHECK(vm_flags(&large.back()).find(" hg") != std::string::npos);
  }
  CHECK(middle.back() == Vec3(1, 2, 3));
  CHECK(large.back() == Vec3(4, 5, 6));
}

TEST_CASE("a small BigVector is an ordinary allocation with its type's alignment", "[unit][memory]") {
  BigVector<Quat> q(7, Quat::Identity());
  BigVector<double> below(60000, 1.0);  // 480 KB: still the heap's
  CHECK(vm_flags(below.data()).find(" hg") == std::string::npos);
  CHECK(reinterpret_cast<uintptr_t>(q.data()) % alignof(Quat) == 0);
  CHECK(vm_flags(q.data()).find(" hg") == std::string::npos);  // the heap: no huge pages asked
  q.push_back(Quat(0, 1, 0, 0));
  CHECK(q.back().x() == 1);
  CHECK(q.front().w() == 1);
}
