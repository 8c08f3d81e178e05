#pragma once
// Logging from the real-time thread: messages are formatted into fixed-size slots of a
// lock-free SPSC ring (no allocation, no lock, no system call); an ordinary thread drains them
// and prints. A full ring drops the message and counts it.
#include <osteon/rt_core/spsc_ring.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <string_view>

namespace osteon {

struct RtLogMessage {
  std::int64_t t_ns = 0;
  std::uint16_t len = 0;
  char text[182] = {};
  [[nodiscard]] std::string_view view() const noexcept { return {text, len}; }
};

class RtLog {
 public:
  explicit RtLog(std::size_t capacity = 256) : ring_(capacity) {}
  // Real-time thread (one producer). Formats with fmt into the slot; longer text is cut.
  template <class... Args>
  // bugprone-exception-escape: fmt does not throw here (the format string is checked at
  // compile time; format_to_n writes into the fixed slot, no allocation); were it to throw all
  // the same, terminating is the right end on the real-time thread.
  // NOLINTNEXTLINE(bugprone-exception-escape)
  void log(std::int64_t t_ns, fmt::format_string<Args...> f, Args&&... args) noexcept {
    RtLogMessage m;
    m.t_ns = t_ns;
    const auto r = fmt::format_to_n(m.text, sizeof(m.text), f, std::forward<Args>(args)...);
    m.len = static_cast<std::uint16_t>(std::min<std::size_t>(r.size, sizeof(m.text)));
    if (!ring_.push(m)) dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  // The draining thread (one consumer): calls fn(message) for each queued message.
  template <class Fn>
  std::size_t drain(Fn&& fn) {
    std::size_t n = 0;
    while (RtLogMessage* m = ring_.front()) {
      fn(*m);
      ring_.pop();
      ++n;
    }
    return n;
  }
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  SpscRing<RtLogMessage> ring_;
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace osteon
