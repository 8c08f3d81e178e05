#pragma once
// The allocation guard of every `Alloc*` test executable: tests/support/alloc_guard.cpp replaces
// the global operator new / delete with counting ones (malloc itself is left alone, so it works
// under ASan too). Only the thread that holds a guard is counted: worker threads may allocate,
// the real-time path under test may not. Link alloc_guard.cpp into the test executable (one
// executable per guard user: it replaces the operators for the whole program).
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
};

}  // namespace osteon::test
