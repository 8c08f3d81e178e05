#pragma once
// Clock reads for the drivers (vDSO clock_gettime: no system call on the usual targets).
#include <cstdint>
#include <ctime>

namespace osteon::detail {

[[nodiscard]] inline std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
[[nodiscard]] inline std::int64_t monotonic_ns() noexcept { return clock_ns(CLOCK_MONOTONIC); }
[[nodiscard]] inline std::int64_t realtime_ns() noexcept { return clock_ns(CLOCK_REALTIME); }
[[nodiscard]] inline std::int64_t timespec_ns(const timespec& ts) noexcept {
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The name of an errno value ("EAFNOSUPPORT"), or its number when glibc has no name.
const char* errno_name(int err) noexcept;

}  // namespace osteon::detail
