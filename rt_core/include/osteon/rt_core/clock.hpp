#pragma once
// The one clock helper of osteon: CLOCK_MONOTONIC (every cycle, reading and hand-off time) and
// CLOCK_REALTIME (wall-clock stamps of outputs and recordings), in nanoseconds. vDSO
// clock_gettime: no system call on the usual targets (x86-64, aarch64, armhf).
#include <cstdint>
#include <ctime>

namespace osteon {

[[nodiscard]] inline std::int64_t timespec_ns(const timespec& ts) noexcept {
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
[[nodiscard]] inline std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return timespec_ns(ts);
}
[[nodiscard]] inline std::int64_t monotonic_ns() noexcept { return clock_ns(CLOCK_MONOTONIC); }
[[nodiscard]] inline std::int64_t realtime_ns() noexcept { return clock_ns(CLOCK_REALTIME); }
[[nodiscard]] inline timespec ns_timespec(std::int64_t ns) noexcept {
  return {static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
}

}  // namespace osteon
