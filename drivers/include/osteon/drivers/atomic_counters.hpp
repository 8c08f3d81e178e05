#pragma once
// LinkCounters as relaxed atomics: the cycle thread writes them, any thread may read a
// snapshot through counters(). Each field is exact on its own; a snapshot is not a
// transaction across fields.
#include "osteon/drivers/transport.hpp"

#include <atomic>
#include <cstdint>

namespace osteon {

struct AtomicLinkCounters {
  std::atomic<std::uint64_t> received{0};
  std::atomic<std::uint64_t> dropped{0};
  std::atomic<std::uint64_t> errors{0};
  std::atomic<std::uint64_t> reconnects{0};
  std::atomic<std::uint64_t> budget_stops{0};
  std::atomic<std::uint64_t> error_budget_stops{0};
  std::atomic<std::uint64_t> misordered{0};
  std::atomic<std::uint64_t> sent{0};
  std::atomic<std::uint64_t> send_failed{0};

  // noexcept, no allocation, lock-free
  static void add(std::atomic<std::uint64_t>& c, std::uint64_t n = 1) noexcept {
    c.fetch_add(n, std::memory_order_relaxed);
  }
  [[nodiscard]] LinkCounters snapshot() const noexcept {
    return {received.load(std::memory_order_relaxed), dropped.load(std::memory_order_relaxed),
            errors.load(std::memory_order_relaxed), reconnects.load(std::memory_order_relaxed),
            budget_stops.load(std::memory_order_relaxed), error_budget_stops.load(std::memory_order_relaxed),
            misordered.load(std::memory_order_relaxed), sent.load(std::memory_order_relaxed),
            send_failed.load(std::memory_order_relaxed)};
  }
};

// True for the states in which frames still arrive (a CAN controller that is error-warning
// or error-passive still receives).
[[nodiscard]] constexpr bool link_receives(LinkState s) noexcept {
  return s == LinkState::up || s == LinkState::error_warning || s == LinkState::error_passive;
}

}  // namespace osteon
