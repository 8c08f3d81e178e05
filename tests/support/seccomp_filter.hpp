#pragma once
// A per-thread seccomp filter for the Seccomp test suites (README, "The real-time thread's
// system calls"): install() on the real-time thread only (no TSYNC: the other threads are not
// filtered) allows the documented set of system calls and traps every other one: the SIGSYS
// handler records the call's number, makes it fail with ENOSYS (it is not executed) and returns,
// so a test sees every stray call at once, not only the first. Raw classic BPF (linux/filter.h,
// linux/seccomp.h): no library, and the same code on x86-64, aarch64 and armhf, where the
// numbers of <sys/syscall.h> differ and some calls do not exist (aarch64 has ppoll, not poll;
// armhf glibc calls the _time64 variants).
#include <cstddef>
#include <string>
#include <vector>

namespace osteon::test {

// The documented allow-list of the real-time thread on this architecture (names as in the README).
struct AllowedCall {
  const char* name;
  long nr;
};
[[nodiscard]] std::vector<AllowedCall> realtime_allow_list();

// Empty when a filter can be installed on this machine; else why not (qemu-user refuses
// seccomp: the test skips with this message). Tries it on a scratch thread.
[[nodiscard]] std::string seccomp_unavailable();

// Installs the filter on the calling thread; false (with errno) when the kernel refused it.
// The SIGSYS handler is installed process-wide once.
bool install_realtime_filter();

// Installs, on the calling thread, a filter that allows every call but makes clock_nanosleep
// (and clock_nanosleep_time64) fail with `error` (SECCOMP_RET_ERRNO: not executed).
bool install_failing_sleep_filter(int error);

// Calls the filter trapped since the process started, and their numbers (the first 64).
[[nodiscard]] std::size_t trapped_count() noexcept;
[[nodiscard]] std::vector<long> trapped_calls();
// "ioctl (16), 2 times" etc. for a failure message.
[[nodiscard]] std::string describe_trapped();
void reset_trapped() noexcept;

}  // namespace osteon::test
