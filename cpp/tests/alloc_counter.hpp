// Test-only allocation counter: while a guard is alive, every malloc, calloc,
// realloc, aligned allocation and operator new in the process is counted.
#pragma once

#include <cstddef>

namespace flexjoint::testing {

/// False in sanitizer builds, whose runtime owns malloc: counting is off there.
bool allocation_counting_available() noexcept;
/// Number of allocations seen since the process started counting.
std::size_t allocation_count() noexcept;
void set_counting(bool on) noexcept;

/// RAII: counts allocations between construction and count().
class AllocationGuard {
 public:
  AllocationGuard() noexcept : start_(allocation_count()) { set_counting(true); }
  ~AllocationGuard() { set_counting(false); }
  AllocationGuard(const AllocationGuard&) = delete;
  AllocationGuard& operator=(const AllocationGuard&) = delete;
  std::size_t count() const noexcept { return allocation_count() - start_; }

 private:
  std::size_t start_;
};

}  // namespace flexjoint::testing
