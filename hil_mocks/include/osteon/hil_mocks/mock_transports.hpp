#pragma once
// In-process mock transports: the same CanTransport / HidTransport / GpioTransport interfaces
// as the real drivers, fed by a producer (the mock mannequin, on any one thread) through a
// lock-free SPSC ring of fixed capacity, with fault injection. Unit tests run the cycle's code
// against these on any machine.
//
// Faults (set from any thread; applied by receive(), in the consumer's thread):
//   drop_next(n)       the next n items are lost (counted in counters().dropped and faults.dropped)
//   delay(ns)          every item is held until now >= t_ns + ns, then delivered with t_ns + ns
//                      (its arrival time); order is kept (the oldest blocks the rest)
//   duplicate_next(n)  the next n items are delivered twice
//   corrupt_next(n, b) the next n items get bit b flipped (CAN/HID: payload bit b mod 8*len, or
//                      an id bit when empty; GPIO: the edge's direction)
//   freeze(true)       CAN/HID: items keep arriving but carry the last delivered value (id,
//                      payload) with their own timestamp; GPIO: edges are swallowed (stuck line)
//   set_state(s)       bus-off / interface down / unplug (down) / closed: nothing is delivered,
//                      pushes and queued items are lost (faults.lost_while_down); back to up
//                      counts a reconnect; entering error_warning / error_passive / bus_off
//                      counts an error
//   glitch (GPIO)      an extra edge pair (faults.glitches)
// Overflow of the ring (push on a full ring) is counted as dropped (faults.overflowed).
#include "osteon/drivers/atomic_counters.hpp"
#include "osteon/drivers/transport.hpp"
#include "osteon/rt_core/spsc_ring.hpp"

#include <atomic>
#include <cstdint>
#include <span>
#include <vector>

namespace osteon {

struct MockFaultCounters {
  std::uint64_t dropped = 0;          // by drop_next
  std::uint64_t delayed = 0;          // items held back at least once by delay()
  std::uint64_t duplicated = 0;
  std::uint64_t corrupted = 0;
  std::uint64_t frozen = 0;           // items replaced (CAN/HID) or swallowed (GPIO) by freeze
  std::uint64_t glitches = 0;         // GPIO edge pairs injected
  std::uint64_t overflowed = 0;       // pushes refused by a full ring
  std::uint64_t lost_while_down = 0;  // pushed or queued while the link did not receive
  std::uint64_t state_changes = 0;
};

// The ring plus the fault engine, shared by the three mocks. T: CanFrame, HidReport, GpioEdge.
template <class T>
class MockLink {
 public:
  explicit MockLink(std::size_t capacity);

  // Producer (one thread). False if refused (full ring, or link not receiving).
  bool push(const T& item) noexcept;
  // Consumer (one thread): noexcept, no allocation, no lock, never blocks.
  std::size_t receive(std::span<T> out) noexcept;

  void drop_next(std::uint32_t n) noexcept { drop_.fetch_add(n, std::memory_order_relaxed); }
  void duplicate_next(std::uint32_t n) noexcept { duplicate_.fetch_add(n, std::memory_order_relaxed); }
  void corrupt_next(std::uint32_t n, std::uint32_t bit = 0) noexcept {
    corrupt_bit_.store(bit, std::memory_order_relaxed);
    corrupt_.fetch_add(n, std::memory_order_relaxed);
  }
  void delay(std::int64_t ns) noexcept { delay_ns_.store(ns, std::memory_order_relaxed); }
  void freeze(bool on) noexcept { frozen_.store(on, std::memory_order_relaxed); }
  void set_state(LinkState s) noexcept;
  // The mock's clock for delay(): a fixed time in ns, or -1 (default) for CLOCK_MONOTONIC.
  void set_now(std::int64_t ns) noexcept { now_ns_.store(ns, std::memory_order_relaxed); }
  void note_glitch() noexcept { AtomicLinkCounters::add(glitches_); }

  [[nodiscard]] LinkState state() const noexcept { return state_.load(std::memory_order_relaxed); }
  [[nodiscard]] LinkCounters counters() const noexcept { return counters_.snapshot(); }
  [[nodiscard]] MockFaultCounters fault_counters() const noexcept;
  [[nodiscard]] std::size_t capacity() const noexcept { return ring_.capacity(); }

 private:
  static bool take(std::atomic<std::uint32_t>& budget) noexcept;
  [[nodiscard]] std::int64_t now() const noexcept;
  void lose_queued() noexcept;

  SpscRing<T> ring_;
  std::atomic<LinkState> state_{LinkState::up};
  AtomicLinkCounters counters_;
  std::atomic<std::uint32_t> drop_{0}, duplicate_{0}, corrupt_{0}, corrupt_bit_{0};
  std::atomic<std::int64_t> delay_ns_{0}, now_ns_{-1};
  std::atomic<bool> frozen_{false};
  std::atomic<std::uint64_t> f_dropped_{0}, f_delayed_{0}, f_duplicated_{0}, f_corrupted_{0}, f_frozen_{0},
      glitches_{0}, f_overflowed_{0}, f_lost_{0}, f_states_{0};
  // consumer-only
  T last_{};
  bool have_last_ = false;
  T pending_{};  // a duplicate that did not fit in the caller's span
  bool have_pending_ = false;
  std::uint64_t popped_ = 0;
  std::uint64_t held_mark_ = ~std::uint64_t{0};
};

extern template class MockLink<CanFrame>;
extern template class MockLink<HidReport>;
extern template class MockLink<GpioEdge>;

class MockCanBus final : public CanTransport {
 public:
  explicit MockCanBus(std::size_t capacity = 1024);
  // Mannequin side (one producer thread).
  bool push(const CanFrame& frame) noexcept { return rx_.push(frame); }
  // Mannequin side: the next frame the cycle sent, if any.
  bool pop_sent(CanFrame& frame) noexcept;
  // Faults and state changes.
  [[nodiscard]] MockLink<CanFrame>& link() noexcept { return rx_; }
  void bus_off() noexcept { rx_.set_state(LinkState::bus_off); }
  void restart() noexcept { rx_.set_state(LinkState::up); }
  void interface_down() noexcept { rx_.set_state(LinkState::down); }
  void interface_up() noexcept { rx_.set_state(LinkState::up); }

  std::size_t receive(std::span<CanFrame> out) noexcept override { return rx_.receive(out); }
  // Queued for the mannequin; false when the link is not up or the send ring is full.
  bool send(const CanFrame& frame) noexcept override;
  [[nodiscard]] LinkState state() const noexcept override { return rx_.state(); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return rx_.counters(); }

 private:
  MockLink<CanFrame> rx_;
  SpscRing<CanFrame> tx_;
};

class MockHidDevice final : public HidTransport {
 public:
  explicit MockHidDevice(std::size_t capacity = 256);
  bool push(const HidReport& report) noexcept { return rx_.push(report); }
  [[nodiscard]] MockLink<HidReport>& link() noexcept { return rx_; }
  void unplug() noexcept { rx_.set_state(LinkState::down); }
  void replug() noexcept { rx_.set_state(LinkState::up); }

  std::size_t receive(std::span<HidReport> out) noexcept override { return rx_.receive(out); }
  [[nodiscard]] LinkState state() const noexcept override { return rx_.state(); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return rx_.counters(); }

 private:
  MockLink<HidReport> rx_;
};

class MockGpioLines final : public GpioTransport {
 public:
  MockGpioLines(std::size_t lines, std::size_t capacity = 1024);
  // Producer side: drive a line; an edge is queued only when the level changes.
  bool set_level(std::uint16_t line, bool high, std::int64_t t_ns) noexcept;
  // Producer side: an extra edge pair (away from the current level at t_ns, back at t_ns + width).
  bool glitch(std::uint16_t line, std::int64_t t_ns, std::int64_t width_ns = 1000) noexcept;
  [[nodiscard]] bool level(std::uint16_t line) const noexcept;  // producer's view
  [[nodiscard]] MockLink<GpioEdge>& link() noexcept { return rx_; }

  std::size_t receive(std::span<GpioEdge> out) noexcept override { return rx_.receive(out); }
  [[nodiscard]] LinkState state() const noexcept override { return rx_.state(); }
  [[nodiscard]] LinkCounters counters() const noexcept override { return rx_.counters(); }

 private:
  MockLink<GpioEdge> rx_;
  std::vector<std::uint8_t> levels_;  // producer-only
};

}  // namespace osteon
