#include "osteon/bridge/seccomp.hpp"

#include <fmt/format.h>
#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <ucontext.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <mutex>

namespace osteon {
namespace {

#if defined(__x86_64__)
constexpr std::uint32_t kAuditArch = AUDIT_ARCH_X86_64;
#elif defined(__aarch64__)
constexpr std::uint32_t kAuditArch = AUDIT_ARCH_AARCH64;
#elif defined(__arm__)
constexpr std::uint32_t kAuditArch = AUDIT_ARCH_ARM;
#else
#error "seccomp: unknown architecture"
#endif

std::atomic<std::size_t> g_trapped{0};
std::array<std::atomic<long>, 64> g_calls{};

// si_code of a SIGSYS that a seccomp filter raised (SYS_SECCOMP, asm-generic/siginfo.h).
constexpr int kSysSeccomp = 1;
// The most BPF instructions the program takes: 5 fixed, 2 per allowed call.
constexpr std::size_t kMaxProgram = 96;

// Async-signal-safe: two relaxed atomics and the register that carries the call's result. Only a
// SIGSYS from the filter: one sent with kill() or sigqueue() is left alone (no register touched).
extern "C" void osteon_on_sigsys(int /*sig*/, siginfo_t* info, void* context) {
  if (info == nullptr || info->si_code != kSysSeccomp) return;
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
    sa.sa_sigaction = &osteon_on_sigsys;
    sa.sa_flags = SA_SIGINFO;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGSYS, &sa, nullptr);
  });
}

}  // namespace

std::uint32_t seccomp_audit_arch() noexcept { return kAuditArch; }

const char* seccomp_mode_name(SeccompMode m) noexcept {
  switch (m) {
    case SeccompMode::off: return "off";
    case SeccompMode::trap: return "trap";
    case SeccompMode::kill: return "kill";
  }
  return "off";
}

std::optional<SeccompMode> parse_seccomp_mode(std::string_view s) noexcept {
  if (s == "off") return SeccompMode::off;
  if (s == "trap") return SeccompMode::trap;
  if (s == "kill") return SeccompMode::kill;
  return std::nullopt;
}

std::vector<AllowedSyscall> realtime_allow_list() {
  std::vector<AllowedSyscall> v;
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
  // The thread's end (glibc 2.36's start_thread: all signals blocked before the thread's resources
  // go, the unused stack is given back, then exit). Freeing the thread's state may wait on
  // glibc's own locks (the malloc arena, the stack list) when another thread holds them: futex.
  // The cycle itself takes no lock (an uncontended lock would make no call anyway).
  OSTEON_ALLOW(rt_sigprocmask);
#ifdef SYS_futex
  OSTEON_ALLOW(futex);
#endif
#ifdef SYS_futex_time64
  OSTEON_ALLOW(futex_time64);
#endif
  OSTEON_ALLOW(madvise);
  OSTEON_ALLOW(exit);
#undef OSTEON_ALLOW
  return v;
}

Result<void> install_realtime_seccomp(SeccompMode mode) {
  if (mode == SeccompMode::off) return {};
  // The program on this thread's stack: nothing is freed on the thread once the filter is on.
  std::array<sock_filter, kMaxProgram> prog{};
  std::size_t n = 0;
  try {
    const auto allowed = realtime_allow_list();  // (freed before the filter is installed)
    if (allowed.size() * 2 + 5 > prog.size())
      return fail(ErrorKind::internal, fmt::format("seccomp: {} calls do not fit the program", allowed.size()));
    // Wrong architecture (a 32-bit call from a 64-bit process): kill, never guess numbers.
    prog[n++] = BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, arch));
    prog[n++] = BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, kAuditArch, 1, 0);
    prog[n++] = BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS);
    prog[n++] = BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, nr));
    for (const AllowedSyscall& c : allowed) {
      prog[n++] = BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, static_cast<std::uint32_t>(c.nr), 0, 1);
      prog[n++] = BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW);
    }
    prog[n++] = BPF_STMT(BPF_RET | BPF_K, mode == SeccompMode::kill ? SECCOMP_RET_KILL_PROCESS : SECCOMP_RET_TRAP);
  } catch (const std::exception& e) {
    return fail(ErrorKind::internal, fmt::format("seccomp: {}", e.what()));
  }
  if (mode == SeccompMode::trap) install_handler();
  sock_fprog fprog{static_cast<unsigned short>(n), prog.data()};
  if (::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0)
    return fail(ErrorKind::io, fmt::format("seccomp: prctl(PR_SET_NO_NEW_PRIVS): {}", std::strerror(errno)));
  // Without SECCOMP_FILTER_FLAG_TSYNC: this thread only (and threads it would create).
  if (::syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, 0, &fprog) != 0)
    return fail(ErrorKind::io, fmt::format("seccomp(SECCOMP_SET_MODE_FILTER): {}", std::strerror(errno)));
  return {};
}

std::size_t seccomp_trapped_count() noexcept { return g_trapped.load(std::memory_order_relaxed); }

std::vector<long> seccomp_trapped_calls() {
  std::vector<long> v;
  const std::size_t n = std::min(seccomp_trapped_count(), g_calls.size());
  v.reserve(n);
  for (std::size_t i = 0; i < n; ++i) v.push_back(g_calls[i].load(std::memory_order_relaxed));
  return v;
}

std::string describe_seccomp_trapped() {
  std::string s;
  for (long nr : seccomp_trapped_calls()) s += (s.empty() ? "" : ", ") + std::to_string(nr);
  return s.empty() ? "none" : "system call numbers " + s + " (see <sys/syscall.h> / ausyscall)";
}

void reset_seccomp_trapped() noexcept { g_trapped.store(0, std::memory_order_relaxed); }

}  // namespace osteon
