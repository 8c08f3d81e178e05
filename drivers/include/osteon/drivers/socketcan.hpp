#pragma once
// SocketCAN raw socket (PF_CAN, SOCK_RAW, CAN_RAW) on one interface, set up once at open
// (candump style: filters, error-frame mask, kernel receive timestamps, SO_RXQ_OVFL drop
// counter, non-blocking), then polled from the cycle with recvmmsg into buffers built at open.
//
// States: up -> error_warning / error_passive / bus_off (from error frames, which update state()
// and counters().errors and are never returned as data) -> up again on CAN_ERR_RESTARTED, on
// "back to error active", or on the next data frame after bus-off. ENETDOWN (ip link set down)
// -> down; the socket stays bound (Linux keeps a raw CAN socket bound across down/up and reports
// ENETDOWN once). A link thread of the transport (never the real-time one) then checks the
// interface's IFF_UP flag (ioctl) every `recheck_interval_ns` and returns the link to up when it is
// set again; a frame arriving does the same from receive(). If the interface disappears (ENODEV:
// a USB adapter unplugged) the kernel unbinds the socket and forgets its filters; the link thread
// then re-applies the filters and rebinds (setsockopt + bind, which take the kernel's rtnl lock:
// that is why they are not on the cycle's thread). receive() itself makes only recvmmsg calls and
// reads the clock (vDSO); the hand-over is the link state, an atomic.
//
// Work budget: receive(out) hands out at most out.size() data frames and handles at most
// `max_error_frames` error frames and malformed datagrams (both read from the queue); it asks the
// kernel for at most min(32, frames left, error frames left) datagrams per call, so neither budget
// is exceeded. What is over budget stays in the socket's queue for the next call (counted in
// counters().budget_stops / error_budget_stops); what the kernel dropped because the queue was
// full is counted in counters().dropped (SO_RXQ_OVFL).
//
// Timestamps: the kernel stamps each frame with CLOCK_REALTIME (SO_TIMESTAMPNS). They are
// converted to CLOCK_MONOTONIC by adding (monotonic - realtime) sampled at open and re-sampled
// at most once a second inside receive() (two vDSO clock reads). A step of the wall clock
// (NTP, settimeofday) therefore shifts timestamps for at most one second. Frames without a
// kernel timestamp get the read time.
#include "osteon/drivers/atomic_counters.hpp"
#include "osteon/drivers/transport.hpp"
#include "osteon/rt_core/error.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace osteon {

struct CanFilter {
  std::uint32_t id = 0;    // as can_filter.can_id (may carry CAN_EFF_FLAG / CAN_RTR_FLAG / CAN_INV_FILTER)
  std::uint32_t mask = 0;  // as can_filter.can_mask
};

// CAN_ERR_* classes of linux/can/error.h, repeated here so that users need no kernel header.
inline constexpr std::uint32_t kCanErrCrtl = 0x004;       // controller problems (warning, passive, active)
inline constexpr std::uint32_t kCanErrBusOff = 0x040;     // bus-off
inline constexpr std::uint32_t kCanErrRestarted = 0x100;  // controller restarted

struct SocketCanOptions {
  std::string interface = "can0";        // network interface name ("can0", "vcan0")
  bool fd = false;                       // enable CAN FD frames (CAN_RAW_FD_FRAMES)
  std::vector<CanFilter> filters;        // receive filters, set once; empty: every frame
  std::uint32_t error_mask = kCanErrCrtl | kCanErrBusOff | kCanErrRestarted;  // CAN_RAW_ERR_FILTER
  int receive_buffer_bytes = 0;          // SO_RCVBUF; 0 keeps the kernel default
  std::int64_t recheck_interval_ns = 100'000'000;  // while down: how often to look at the interface
  std::uint32_t max_error_frames = 32;   // per receive(): error frames + malformed datagrams, >= 1
};

class SocketCanTransport final : public CanTransport {
 public:
  struct Impl;
  explicit SocketCanTransport(std::unique_ptr<Impl> impl) noexcept;
  ~SocketCanTransport() override;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  // noexcept, never blocks, no allocation, O(frames read); at most 32 frames per system call;
  // at most out.size() data frames and options.max_error_frames error frames per call.
  std::size_t receive(std::span<CanFrame> out) noexcept override;
  // Non-blocking write of one classic frame (or FD frame when opened with fd and kCanFd is set).
  bool send(const CanFrame& frame) noexcept override;
  // Queued for the link thread, which sends it within 10 ms (no send on the real-time thread).
  bool post(const CanFrame& frame) noexcept override;
  [[nodiscard]] LinkState state() const noexcept override;
  [[nodiscard]] LinkCounters counters() const noexcept override;

  [[nodiscard]] const std::string& interface_name() const noexcept;
  [[nodiscard]] int native_handle() const noexcept;  // the socket, for the caller's poll()

  // Test seam: takes ownership of an already-open datagram socket whose datagrams are
  // struct can_frame (16 bytes) or struct canfd_frame (72 bytes), e.g. one end of a
  // socketpair(AF_UNIX, SOCK_DGRAM). No socket option is set; receive() runs the same code (and
  // the link thread, whose ioctl on such a socket fails: a down link comes back with a frame).
  static std::unique_ptr<SocketCanTransport> adopt(int fd, const SocketCanOptions& options);

 private:
  std::unique_ptr<Impl> impl_;
};

// Opens, configures and binds the socket. Fails with a message naming the interface, e.g.
// "SocketCAN 'vcan0': socket(PF_CAN, SOCK_RAW, CAN_RAW): EAFNOSUPPORT (no CAN support in
// this kernel: ...)". Load time: may allocate.
[[nodiscard]] Result<std::unique_ptr<SocketCanTransport>> open_socketcan(const SocketCanOptions& options);

}  // namespace osteon
