#pragma once
// The small interfaces between a mannequin's transports and the cycle. Real drivers
// (SocketCAN, hidapi, libgpiod) and the in-process mocks of hil_mocks/ implement the same
// interface, so the cycle code cannot tell them apart.
//
// Contract of every receive(): noexcept, never blocks, no allocation, no exceptions; it fills
// the caller-owned span from the front and returns how many entries it wrote (0 when nothing
// is pending or the link is down). Link problems are reported through state(), never thrown.
//
// advance(now) is called by the cycle once per cycle, before receive(), with the cycle's wake
// time. Real drivers ignore it; a simulated device (osteon::hil_mocks: the mock mannequin
// behind a mock bus) produces there the traffic that is due by `now`, in the cycle's own time
// (simulated time in unit tests, the loop's clock in `osteon demo`). Same contract as receive().
#include <cstddef>
#include <cstdint>
#include <span>

namespace osteon {

// ---- frames and events, each with its receive timestamp (CLOCK_MONOTONIC ns) ----

struct CanFrame {
  std::uint32_t id = 0;      // as Linux can_id: 11- or 29-bit id | CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG
  std::uint8_t len = 0;      // payload bytes: 0..8 classic, 0..64 CAN FD
  std::uint8_t flags = 0;    // kCanFd, kCanFdBrs, kCanFdEsi
  std::uint8_t data[64] = {};
  std::int64_t t_ns = 0;     // kernel receive timestamp when available, else the read time
};
inline constexpr std::uint8_t kCanFd = 1;     // a CAN FD frame
inline constexpr std::uint8_t kCanFdBrs = 2;  // bit-rate switch
inline constexpr std::uint8_t kCanFdEsi = 4;  // error state indicator

struct HidReport {
  std::uint16_t len = 0;      // bytes in data (the first is the report id for numbered reports)
  std::uint8_t data[64] = {};
  std::int64_t t_ns = 0;
};

struct GpioEdge {
  std::uint16_t line = 0;     // index of the line in the transport's request order
  std::uint8_t rising = 0;    // 1 rising, 0 falling
  std::int64_t t_ns = 0;      // the kernel's event timestamp
};

// ---- link state ----

enum class LinkState : std::uint8_t {
  up,              // receiving
  error_warning,   // CAN controller error counters above the warning level
  error_passive,   // CAN controller error passive
  bus_off,         // CAN controller bus-off
  down,            // interface down (ENETDOWN) or device unplugged; reconnecting
  closed,          // never opened, or closed for good
};

struct LinkCounters {
  std::uint64_t received = 0;   // frames / reports / events handed out
  std::uint64_t dropped = 0;    // lost before we read them (kernel overflow, SO_RXQ_OVFL, ...)
  std::uint64_t errors = 0;     // error frames, read errors
  std::uint64_t reconnects = 0; // successful reopen after a loss
  // Work budgets (README, "Work budgets"): receive() calls that ended because `out` was full
  // (the rest stays in the queue for the next cycle), and (CAN) because the receive's budget of
  // error frames and malformed datagrams was used up.
  std::uint64_t budget_stops = 0;
  std::uint64_t error_budget_stops = 0;
  // GPIO: edges older than the last one handed out on their line (README, "GPIO edge order").
  std::uint64_t misordered = 0;
  // Frames sent (CiA 406 NMT commands), and sends refused: the queue to the link thread full, or
  // the kernel refused the frame (README, "Work budgets").
  std::uint64_t sent = 0;
  std::uint64_t send_failed = 0;
};

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  virtual void advance(std::int64_t /*now_ns*/) noexcept {}
  virtual std::size_t receive(std::span<CanFrame> out) noexcept = 0;
  // Sends one frame now, from the calling thread; false if it could not be sent (never blocks).
  virtual bool send(const CanFrame& frame) noexcept = 0;
  // From the real-time thread: queues one frame for another thread to send (a real transport's
  // link thread: no send system call on the cycle); false if the queue is full. Transports
  // without a kernel underneath (the mocks) send at once.
  virtual bool post(const CanFrame& frame) noexcept { return send(frame); }
  [[nodiscard]] virtual LinkState state() const noexcept = 0;
  [[nodiscard]] virtual LinkCounters counters() const noexcept = 0;
};

class HidTransport {
 public:
  virtual ~HidTransport() = default;
  virtual void advance(std::int64_t /*now_ns*/) noexcept {}
  virtual std::size_t receive(std::span<HidReport> out) noexcept = 0;
  [[nodiscard]] virtual LinkState state() const noexcept = 0;
  [[nodiscard]] virtual LinkCounters counters() const noexcept = 0;
};

class GpioTransport {
 public:
  virtual ~GpioTransport() = default;
  virtual void advance(std::int64_t /*now_ns*/) noexcept {}
  virtual std::size_t receive(std::span<GpioEdge> out) noexcept = 0;
  [[nodiscard]] virtual LinkState state() const noexcept = 0;
  [[nodiscard]] virtual LinkCounters counters() const noexcept = 0;
};

}  // namespace osteon
