#include "alloc_guard.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
thread_local bool t_guard = false;
std::atomic<std::size_t> g_allocations{0};
void note() noexcept {
  if (t_guard) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

void* operator new(std::size_t n) {
  note();
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return ::operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  note();
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return ::operator new(n, t); }
void operator delete(void* p) noexcept {
  if (p != nullptr) note();
  std::free(p);
}
void operator delete[](void* p) noexcept { ::operator delete(p); }
void operator delete(void* p, std::size_t) noexcept { ::operator delete(p); }
void operator delete[](void* p, std::size_t) noexcept { ::operator delete(p); }

namespace osteon::test {
AllocGuard::AllocGuard() noexcept {
  g_allocations = 0;
  t_guard = true;
}
AllocGuard::~AllocGuard() { t_guard = false; }
std::size_t AllocGuard::count() noexcept { return g_allocations.load(); }
}  // namespace osteon::test
