#include "seccomp_filter.hpp"

#include <osteon/bridge/seccomp.hpp>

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

std::vector<AllowedCall> realtime_allow_list() {
  std::vector<AllowedCall> v;
  for (const auto& c : osteon::realtime_allow_list()) v.push_back({c.name, c.nr});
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
    if (auto ok = osteon::install_realtime_seccomp(osteon::SeccompMode::trap); !ok) why = ok.error().message;
    // This scratch thread now has the filter; it only returns (madvise, exit are allowed).
  }).join();
  if (!why.empty()) why += " (an emulator such as qemu-user cannot install seccomp filters)";
  return why;
}

bool install_failing_sleep_filter(int error) {
  std::vector<sock_filter> prog;
  prog.push_back(BPF_STMT(BPF_LD | BPF_W | BPF_ABS, offsetof(seccomp_data, arch)));
  prog.push_back(BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, osteon::seccomp_audit_arch(), 1, 0));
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

bool install_realtime_filter() { return osteon::install_realtime_seccomp(osteon::SeccompMode::trap).has_value(); }

std::size_t trapped_count() noexcept { return osteon::seccomp_trapped_count(); }
std::vector<long> trapped_calls() { return osteon::seccomp_trapped_calls(); }
std::string describe_trapped() { return osteon::describe_seccomp_trapped(); }
void reset_trapped() noexcept { osteon::reset_seccomp_trapped(); }

}  // namespace osteon::test
