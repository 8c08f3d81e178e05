#pragma once
// The allocation guard of every `Alloc*` test executable: tests/support/alloc_guard.cpp replaces
// every form of the global operator new / delete (plain, array, nothrow, sized, aligned) and, in
// ordinary builds, the C allocator (malloc, calloc, realloc, free, aligned_alloc, posix_memalign,
// memalign) with counting ones; in sanitizer builds it counts the C allocator through the
// sanitizer's malloc/free hooks instead (and says so on stderr). Only the thread that holds a
// guard is counted: worker threads may allocate, the real-time path under test may not. Link
// alloc_guard.cpp into the test executable (one executable per guard user: it replaces the
// allocator for the whole program).
#include <cstddef>

namespace osteon::test {

class AllocGuard {
 public:
  AllocGuard() noexcept;   // resets the count, starts counting this thread
  ~AllocGuard();           // stops counting
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;
  // Allocations and deallocations by guarded threads since the last guard started.
  static std::size_t count() noexcept;
  // False only in a sanitizer build whose runtime has no malloc/free hooks.
  static bool counts_c_allocations() noexcept;
};

}  // namespace osteon::test
