#pragma once
// The real-time thread's system-call allow-list (README, "The real-time thread does only reads
// and the clock"), as a seccomp filter the loop installs on its own thread only, after its
// set-up and before its first cycle (`[loop] seccomp`, `osteon run --seccomp-rt MODE`,
// LoopOptions::seccomp). Raw classic BPF (linux/filter.h, linux/seccomp.h): no library, the same
// code on x86-64, aarch64 and armhf, where the numbers differ and some calls do not exist
// (aarch64 has ppoll, not poll; armhf glibc calls the _time64 variants). Filters are per thread:
// no other thread of the process is filtered.
//   trap: a call outside the list is not executed and fails with ENOSYS; the SIGSYS handler
//         counts it and keeps its number (seccomp_trapped_*): the loop goes on and the daemon
//         reports it (stderr, --stats). For test benches and a first deployment.
//   kill: a call outside the list kills the process (SECCOMP_RET_KILL_PROCESS): the service
//         manager restarts it. For a board whose allow-list has been proved.
#include <osteon/rt_core/error.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

enum class SeccompMode { off, trap, kill };

[[nodiscard]] const char* seccomp_mode_name(SeccompMode m) noexcept;
// This build's AUDIT_ARCH_* (seccomp_data.arch), for another filter on the same architecture.
[[nodiscard]] std::uint32_t seccomp_audit_arch() noexcept;
[[nodiscard]] std::optional<SeccompMode> parse_seccomp_mode(std::string_view s) noexcept;

struct AllowedSyscall {
  const char* name;
  long nr;
};
// The documented allow-list on this architecture (names as in the README).
[[nodiscard]] std::vector<AllowedSyscall> realtime_allow_list();

// Installs the filter on the calling thread (trap: also the process-wide SIGSYS handler, once).
// An error (with errno's text) when the kernel refuses: an emulator such as qemu-user, or a
// kernel without seccomp.
[[nodiscard]] Result<void> install_realtime_seccomp(SeccompMode mode);

// Calls trapped (mode trap) since the process started or the last reset, and the first 64 numbers.
[[nodiscard]] std::size_t seccomp_trapped_count() noexcept;
[[nodiscard]] std::vector<long> seccomp_trapped_calls();
// "none", or "system call numbers 16, 44 (see <sys/syscall.h> / ausyscall)".
[[nodiscard]] std::string describe_seccomp_trapped();
void reset_seccomp_trapped() noexcept;

}  // namespace osteon
