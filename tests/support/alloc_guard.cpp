#include "alloc_guard.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>

// What is counted on a guarded thread: every form of the global operator new / delete (plain,
// array, nothrow, sized, aligned), and the C allocator (malloc, calloc, realloc, free,
// aligned_alloc, posix_memalign, memalign: hidapi and libgpiod allocate in C).
//  - Ordinary builds: the C functions are replaced here (forwarding to glibc's __libc_*), and the
//    operators allocate through glibc directly, so each call is counted once.
//  - Sanitizer builds (OSTEON_SANITIZED): the C allocator belongs to the sanitizer, which must not
//    be replaced; the sanitizer's malloc/free hooks count it, and they also see what the operators
//    allocate (through malloc), so the operators do not count again.
#ifdef OSTEON_SANITIZED
#if __has_include(<sanitizer/allocator_interface.h>)
#include <sanitizer/allocator_interface.h>
#else
// GCC 12 ships no allocator_interface.h, but its sanitizer runtimes export the hook installer
// (sanitizer_common); weak, so that a runtime without it leaves it null (and the guard says so).
extern "C" __attribute__((weak)) int __sanitizer_install_malloc_and_free_hooks(
    void (*malloc_hook)(const volatile void*, std::size_t), void (*free_hook)(const volatile void*));
#define OSTEON_WEAK_SANITIZER_HOOKS 1
#endif
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
void* __libc_memalign(std::size_t, std::size_t);
}
#endif

namespace {
thread_local bool t_guard = false;
std::atomic<std::size_t> g_allocations{0};
void note() noexcept {
  if (t_guard) g_allocations.fetch_add(1, std::memory_order_relaxed);
}

#ifdef OSTEON_SANITIZED
constexpr bool kOperatorsCount = false;  // the hooks see their malloc
void on_malloc(const volatile void*, std::size_t) { note(); }
void on_free(const volatile void* p) {
  if (p != nullptr) note();
}
void* raw_alloc(std::size_t n) noexcept { return std::malloc(n); }
void* raw_aligned(std::size_t a, std::size_t n) noexcept { return std::aligned_alloc(a, (n + a - 1) / a * a); }
void raw_free(void* p) noexcept { std::free(p); }
const bool g_hooks = [] {
#ifdef OSTEON_WEAK_SANITIZER_HOOKS
  const bool ok = __sanitizer_install_malloc_and_free_hooks != nullptr &&
                  __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free) != 0;
#else
  const bool ok = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free) != 0;
#endif
  std::fprintf(stderr, ok ? "allocation guard: sanitizer build: C allocations counted through the sanitizer's "
                            "malloc/free hooks\n"
                          : "allocation guard: sanitizer build without malloc/free hooks: C allocations "
                            "(malloc, calloc, realloc, free) are NOT counted; operator new / delete are\n");
  return ok;
}();
#else
constexpr bool kOperatorsCount = true;
void* raw_alloc(std::size_t n) noexcept { return __libc_malloc(n); }
void* raw_aligned(std::size_t a, std::size_t n) noexcept { return __libc_memalign(a, n); }
void raw_free(void* p) noexcept { __libc_free(p); }
#endif

void note_op() noexcept {
#ifdef OSTEON_SANITIZED
  if (!g_hooks) note();  // no hooks: the operators at least
#else
  if (kOperatorsCount) note();
#endif
}

void* op_new(std::size_t n) {
  note_op();
  if (void* p = raw_alloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* op_new_aligned(std::size_t n, std::align_val_t a) {
  note_op();
  if (void* p = raw_aligned(static_cast<std::size_t>(a), n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void op_delete(void* p) noexcept {
  if (p != nullptr) note_op();
  raw_free(p);
}
}  // namespace

// ---- operator new / delete, every form ----
void* operator new(std::size_t n) { return op_new(n); }
void* operator new[](std::size_t n) { return op_new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  note_op();
  return raw_alloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return ::operator new(n, t); }
void* operator new(std::size_t n, std::align_val_t a) { return op_new_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return op_new_aligned(n, a); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  note_op();
  return raw_aligned(static_cast<std::size_t>(a), n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t& t) noexcept {
  return ::operator new(n, a, t);
}
void operator delete(void* p) noexcept { op_delete(p); }
void operator delete[](void* p) noexcept { op_delete(p); }
void operator delete(void* p, std::size_t) noexcept { op_delete(p); }
void operator delete[](void* p, std::size_t) noexcept { op_delete(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { op_delete(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { op_delete(p); }
void operator delete(void* p, std::align_val_t) noexcept { op_delete(p); }
void operator delete[](void* p, std::align_val_t) noexcept { op_delete(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { op_delete(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { op_delete(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { op_delete(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { op_delete(p); }

#ifndef OSTEON_SANITIZED
// ---- the C allocator (ordinary builds) ----
extern "C" {
void* malloc(std::size_t n) noexcept {
  note();
  return __libc_malloc(n);
}
void* calloc(std::size_t k, std::size_t n) noexcept {
  note();
  return __libc_calloc(k, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  note();
  return __libc_realloc(p, n);
}
void free(void* p) noexcept {
  if (p != nullptr) note();
  __libc_free(p);
}
void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
  note();
  return __libc_memalign(a, n);
}
void* memalign(std::size_t a, std::size_t n) noexcept {
  note();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) noexcept {
  note();
  if (a < sizeof(void*) || (a & (a - 1)) != 0) return 22;  // EINVAL
  void* p = __libc_memalign(a, n);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
#endif

namespace osteon::test {
AllocGuard::AllocGuard() noexcept {
  g_allocations = 0;
  t_guard = true;
}
AllocGuard::~AllocGuard() { t_guard = false; }
std::size_t AllocGuard::count() noexcept { return g_allocations.load(); }
bool AllocGuard::counts_c_allocations() noexcept {
#ifdef OSTEON_SANITIZED
  return g_hooks;
#else
  return true;
#endif
}
}  // namespace osteon::test
