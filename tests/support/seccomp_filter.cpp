#include "seccomp_filter.hpp"

#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <ucontext.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

namespace osteon::test {
namespace {

#if defined(__x86_64__)
constexpr std::uint32_t kAuditArch = AUDIT_ARCH_X86_64;
#elif defined(__aarch64__)
constexpr std::uint32_t kAuditArch = AUDIT_ARCH_AARCH64;
#elif defined(__arm__)
constexpr std::uint32_t kAuditArch = AUDIT_ARCH_ARM;
#else
#error "seccomp_filter: unknown architecture"
#endif

std::atomic<std::size_t> g_trapped{0};
std::array<std::atomic<long>, 64> g_calls{};

extern "C" void on_sigsys(int, siginfo_t* info, void* context) {
  const std::size_t k = g_trapped.fetch_add(1, std::memory_order_relaxed);
  if (k < g_calls.size()) g_calls[k].store(info->si_syscall, std::memory_order_relaxed);
  // The call was not executed: make it return -ENOSYS, as SECCOMP_RET_ERRNO would.
  auto* uc = static_cast<ucontext_t*>(context);
#if defined(__x86_64__)
  uc->uc_mcontext.gregs[REG_RAX] = -ENOSYS;
#elif defined(__aarch64__)
  uc->uc_mcontext.regs[0] = static_cast<unsigned long long>(-ENOSYS);
#elif defined(__arm__)
  uc->uc_mcontext.arm_r0 = static_cast<unsigned long>(-ENOSYS);
#endif
}

void install_handler() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction sa{};
    sa.sa_sigaction = &on_sigsys;
    sa.sa_flags = SA_SIGINFO;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGSYS, &sa, nullptr);
  });
}

bool install(const std::vector<AllowedCall>& allowed) {
  std::vector<sock_filter> prog;
  // Wrong architecture (a 32-bit call from a 64-bit process): kill, never guess numbers.
  prog.push_back(BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, arch)));
  prog.push_back(BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, kAuditArch, 1, 0));
  prog.push_back(BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS));
  prog.push_back(BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, nr)));
  for (const AllowedCall& c : allowed) {
    prog.push_back(BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, static_cast<std::uint32_t>(c.nr), 0, 1));
    prog.push_back(BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW));
  }
  prog.push_back(BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_TRAP));
  sock_fprog fprog{static_cast<unsigned short>(prog.size()), prog.data()};
  if (::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) return false;
  // Without SECCOMP_FILTER_FLAG_TSYNC: this thread only (and threads it would create).
  return ::syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, 0, &fprog) == 0;
}

}  // namespace

std::vector<AllowedCall> realtime_allow_list() {
  std::vector<AllowedCall> v;
#define OSTEON_ALLOW(name) v.push_back({#name, SYS_##name})
  // The clock: the cycle's sleep, and clock_gettime when the vDSO falls back to the kernel.
#ifdef SYS_clock_nanosleep
  OSTEON_ALLOW(clock_nanosleep);
#endif
#ifdef SYS_clock_nanosleep_time64
  OSTEON_ALLOW(clock_nanosleep_time64);
#endif
#ifdef SYS_clock_gettime
  OSTEON_ALLOW(clock_gettime);
#endif
#ifdef SYS_clock_gettime64
  OSTEON_ALLOW(clock_gettime64);
#endif
  // SocketCAN: the batch read.
#ifdef SYS_recvmmsg
  OSTEON_ALLOW(recvmmsg);
#endif
#ifdef SYS_recvmmsg_time64
  OSTEON_ALLOW(recvmmsg_time64);
#endif
  // GPIO (libgpiod) and HID (hidapi's hid_read_timeout): a zero-timeout poll, then read.
#ifdef SYS_poll
  OSTEON_ALLOW(poll);
#endif
#ifdef SYS_ppoll
  OSTEON_ALLOW(ppoll);
#endif
#ifdef SYS_ppoll_time64
  OSTEON_ALLOW(ppoll_time64);
#endif
  OSTEON_ALLOW(read);
  // Returning from a signal handler (the filter's own SIGSYS handler included).
  OSTEON_ALLOW(rt_sigreturn);
#ifdef SYS_sigreturn
  OSTEON_ALLOW(sigreturn);
#endif
  // The thread's end (glibc's start_thread: the unused stack is given back, then exit).
  OSTEON_ALLOW(madvise);
  OSTEON_ALLOW(exit);
#undef OSTEON_ALLOW
  return v;
}

std::string seccomp_unavailable() {
#ifdef OSTEON_SANITIZED
  // ASan/TSan make their own system calls on every thread (shadow memory, thread teardown's
  // munmap, which dies when refused): the allow-list is the library's, proved in the plain builds.
  return "sanitizer build: the sanitizer runtime makes its own system calls on the real-time thread";
#endif
  std::string why;
  std::thread([&] {
    install_handler();
    if (!install(realtime_allow_list()) ) why = std::string("seccomp(SECCOMP_SET_MODE_FILTER): ") + std::strerror(errno);
    // This scratch thread now has the filter; it only returns (madvise, exit are allowed).
  }).join();
  if (!why.empty()) why += " (an emulator such as qemu-user cannot install seccomp filters)";
  return why;
}

bool install_failing_sleep_filter(int error) {
  std::vector<sock_filter> prog;
  prog.push_back(BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, arch)));
  prog.push_back(BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, kAuditArch, 1, 0));
  prog.push_back(BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS));
  prog.push_back(BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, nr)));
  const auto fail = static_cast<std::uint32_t>(SECCOMP_RET_ERRNO | (static_cast<std::uint32_t>(error) & SECCOMP_RET_DATA));
#ifdef SYS_clock_nanosleep
  prog.push_back(BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, static_cast<std::uint32_t>(SYS_clock_nanosleep), 0, 1));
  prog.push_back(BPF_STMT(BPF_RET | BPF_K, fail));
#endif
#ifdef SYS_clock_nanosleep_time64
  prog.push_back(BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, static_cast<std::uint32_t>(SYS_clock_nanosleep_time64), 0, 1));
  prog.push_back(BPF_STMT(BPF_RET | BPF_K, fail));
#endif
  prog.push_back(BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW));
  sock_fprog fprog{static_cast<unsigned short>(prog.size()), prog.data()};
  if (::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) return false;
  return ::syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, 0, &fprog) == 0;
}

bool install_realtime_filter() {
  install_handler();
  return install(realtime_allow_list());
}

std::size_t trapped_count() noexcept { return g_trapped.load(std::memory_order_relaxed); }

std::vector<long> trapped_calls() {
  std::vector<long> v;
  const std::size_t n = std::min(trapped_count(), g_calls.size());
  for (std::size_t i = 0; i < n; ++i) v.push_back(g_calls[i].load(std::memory_order_relaxed));
  return v;
}

std::string describe_trapped() {
  std::string s;
  for (long nr : trapped_calls()) s += (s.empty() ? "" : ", ") + std::to_string(nr);
  return s.empty() ? "none" : "system call numbers " + s + " (see <sys/syscall.h> / ausyscall)";
}

void reset_trapped() noexcept { g_trapped.store(0, std::memory_order_relaxed); }

}  // namespace osteon::test
