#pragma once
// GPIO edge events through the libgpiod 1.6 C API (the kernel's GPIO character device, uAPI v1).
// open_gpio requests every line for both-edge events with one bias and the consumer name, and
// makes each line's event file descriptor non-blocking. receive() polls those descriptors with
// a zero timeout and reads pending events (gpiod_line_event_read_fd_multiple, at most 16 per
// read) into a buffer allocated at open, then into GpioEdge{line = index in request order}.
// The edges of one receive() are ordered by timestamp.
//
// Timestamps: since Linux 5.7 the v1 line events carry CLOCK_MONOTONIC (before, CLOCK_REALTIME).
// A timestamp more than an hour ahead of CLOCK_MONOTONIC can only be a realtime stamp of an old
// kernel; it is converted with the (monotonic - realtime) offset of the moment it is read.
//
// States: up; a read error other than EAGAIN (the chip went away: ENODEV) -> closed for good
// (counters().errors + 1). GPIO chips are not hot-plugged on the target board; reopening is the
// caller's business (open_gpio again).
#include "osteon/drivers/atomic_counters.hpp"
#include "osteon/drivers/transport.hpp"
#include "osteon/rt_core/error.hpp"

#include <cstdint>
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
};

class GpiodTransport final : public GpioTransport {
 public:
  struct Impl;
  explicit GpiodTransport(std::unique_ptr<Impl> impl) noexcept;
  ~GpiodTransport() override;
  GpiodTransport(const GpiodTransport&) = delete;
  GpiodTransport& operator=(const GpiodTransport&) = delete;

  // noexcept, never blocks, no allocation; one poll() plus one read per ready line.
  std::size_t receive(std::span<GpioEdge> out) noexcept override;
  [[nodiscard]] LinkState state() const noexcept override;
  [[nodiscard]] LinkCounters counters() const noexcept override;

  // Test seam: owns these file descriptors (one per line, in line order), which deliver the
  // kernel's struct gpioevent_data records (e.g. pipes written by a test); receive() runs the
  // same code as on a real request.
  static std::unique_ptr<GpiodTransport> adopt_event_fds(std::vector<int> fds);

 private:
  std::unique_ptr<Impl> impl_;
};

// Fails with a message naming the chip and, where one is at fault, the line:
// "GPIO chip 'gpiochip9': cannot open: ENOENT (No such file or directory)".
[[nodiscard]] Result<std::unique_ptr<GpiodTransport>> open_gpio(const GpioOptions& options);

}  // namespace osteon
