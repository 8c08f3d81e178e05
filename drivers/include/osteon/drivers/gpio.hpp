#pragma once
// GPIO edge events through the libgpiod 1.6 C API (the kernel's GPIO character device, uAPI v1).
// open_gpio requests every line for both-edge events with one bias and the consumer name, and
// makes each line's event file descriptor non-blocking. receive() polls those descriptors with
// a zero timeout and reads pending events (gpiod_line_event_read_fd_multiple, at most 16 per
// read) into a buffer allocated at open, then merges the lines into GpioEdge{line = index in
// request order} by timestamp in linear time (each line's events are in kernel order: a merge of
// the lines' runs, O(edges x lines with edges)).
//
// Work budget: at most out.size() edges per receive(); the rest stays in the lines' kernel queues
// (counters().budget_stops counts the receives that stopped there).
//
// Misordered edges: an edge whose timestamp is older than the last one handed out on its line
// (gpio-sim and the v1 uAPI can misorder them, see the README) is counted in
// counters().misordered and handed out with that line's last timestamp, in the order the kernel
// queued it on its line: an edge is never dropped (a quadrature decoder would lose a count) and a
// line's time never runs back.
//
// Timestamps: since Linux 5.7 the v1 line events carry CLOCK_MONOTONIC (before, CLOCK_REALTIME).
// A timestamp more than an hour ahead of CLOCK_MONOTONIC can only be a realtime stamp of an old
// kernel; it is converted with the (monotonic - realtime) offset of the moment it is read.
//
// States: up; a read error other than EAGAIN, or POLLHUP/POLLERR (the chip went away: ENODEV)
// -> down (counters().errors + 1): the lost request goes to the transport's link thread (never
// the real-time one), which closes it and reopens the chip and its lines every
// `reconnect_interval_ns` until it succeeds, then hands the new request to receive() through an
// atomic pointer (counters().reconnects + 1, state up). While down, receive() returns nothing, so
// the encoders' channels go stale per the rig's policy. A transport that cannot reopen (adopted
// descriptors without a reopen function) goes to closed instead.
#include "osteon/drivers/atomic_counters.hpp"
#include "osteon/drivers/transport.hpp"
#include "osteon/rt_core/error.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace osteon {

enum class GpioBias : std::uint8_t { as_is, disable, pull_up, pull_down };

struct GpioLineSpec {
  std::string name;  // line name (gpiod_chip_find_line); when empty, `offset` is used
  int offset = -1;   // line offset on the chip
};

struct GpioOptions {
  std::string chip;                 // "gpiochip0", "/dev/gpiochip0", a chip label, or a number
  std::vector<GpioLineSpec> lines;  // request order = GpioEdge::line; 1..64 lines
  GpioBias bias = GpioBias::as_is;
  bool active_low = false;
  std::string consumer = "osteon";
  std::int64_t reconnect_interval_ns = 100'000'000;  // after a loss: how often to try to reopen
};

class GpiodTransport final : public GpioTransport {
 public:
  struct Impl;
  explicit GpiodTransport(std::unique_ptr<Impl> impl) noexcept;
  ~GpiodTransport() override;
  GpiodTransport(const GpiodTransport&) = delete;
  GpiodTransport& operator=(const GpiodTransport&) = delete;

  // noexcept, never blocks, no allocation; one poll() plus one read per ready line; at most
  // out.size() edges.
  std::size_t receive(std::span<GpioEdge> out) noexcept override;
  [[nodiscard]] LinkState state() const noexcept override;
  [[nodiscard]] LinkCounters counters() const noexcept override;

  // Test seam: owns these file descriptors (one per line, in line order), which deliver the
  // kernel's struct gpioevent_data records (e.g. pipes written by a test); receive() runs the
  // same code as on a real request.
  static std::unique_ptr<GpiodTransport> adopt_event_fds(std::vector<int> fds);
  // The same, reconnecting after a loss: the link thread calls `reopen` (which returns the new
  // descriptors, one per line, or none when it failed) every `reconnect_interval_ns`.
  static std::unique_ptr<GpiodTransport> adopt_event_fds(std::vector<int> fds, std::function<std::vector<int>()> reopen,
                                                         std::int64_t reconnect_interval_ns = 10'000'000);

 private:
  std::unique_ptr<Impl> impl_;
};

// Fails with a message naming the chip and, where one is at fault, the line:
// "GPIO chip 'gpiochip9': cannot open: ENOENT (No such file or directory)".
[[nodiscard]] Result<std::unique_ptr<GpiodTransport>> open_gpio(const GpioOptions& options);

}  // namespace osteon
