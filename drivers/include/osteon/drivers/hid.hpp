#pragma once
// USB HID through hidapi's hidraw backend. receive() reads pending input reports with
// hid_read_timeout(dev, buf, len, 0) straight into the caller's HidReport entries. A read error
// (-1: the device was unplugged) moves the link to down; a separate reconnect thread (never the
// real-time one) closes the lost device and reopens it with exponential backoff
// (backoff_min_ns, doubling, capped at backoff_max_ns). The new device is handed to the cycle
// through an atomic pointer: receive() takes no lock and never waits for the thread.
//
// Work budget: at most out.size() reports per receive(); the rest stays in hidraw's queue
// (counters().budget_stops counts the receives that stopped there).
// States: up (device open) -> down (lost; reconnecting) -> up (counters().reconnects + 1).
// Destruction stops and joins the reconnect thread, then closes whatever device is open (it waits
// for an open() in progress to return).
// hidapi 0.13's hidraw hid_read_timeout does a poll() and a read(); on the loss path only, it
// stores its error text (a C malloc inside hidapi, once per unplug, not on the steady path).
#include "osteon/drivers/atomic_counters.hpp"
#include "osteon/drivers/transport.hpp"
#include "osteon/rt_core/error.hpp"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace osteon {

struct HidOptions {
  std::string path;                 // "/dev/hidraw3": when set, vendor/product/serial are ignored
  std::uint16_t vendor_id = 0;      // else the first device with this vendor:product[:serial]
  std::uint16_t product_id = 0;
  std::string serial;               // optional serial number (ASCII)
  std::uint16_t report_bytes = 64;  // bytes read per report, 1..64 (HidReport::data)
  std::int64_t backoff_min_ns = 50'000'000;   // first reconnect delay
  std::int64_t backoff_max_ns = 2'000'000'000;
};

// What the transport does to a device, as a seam for tests. The default (open_hid) is hidapi.
struct HidBackend {
  // Opens the device, or returns nullptr and says why. Called from open_hid and from the
  // reconnect thread only: may block, may allocate.
  std::function<void*(std::string& why)> open;
  // Reads one input report without waiting: bytes read, 0 when none is pending, -1 when the
  // device is gone. Called from receive(): must not block.
  int (*read)(void* device, std::uint8_t* buffer, std::size_t length) noexcept = nullptr;
  // Closes a device (reconnect thread or destructor only).
  void (*close)(void* device) noexcept = nullptr;
};

// The reconnect delay after `failures` consecutive failed opens: min * 2^failures, capped at max.
[[nodiscard]] std::int64_t hid_backoff_delay_ns(unsigned failures, std::int64_t min_ns,
                                                std::int64_t max_ns) noexcept;

class HidapiTransport final : public HidTransport {
 public:
  // Takes an open device (from backend.open) and starts the reconnect thread.
  HidapiTransport(std::string description, const HidOptions& options, HidBackend backend, void* device);
  ~HidapiTransport() override;
  HidapiTransport(const HidapiTransport&) = delete;
  HidapiTransport& operator=(const HidapiTransport&) = delete;

  // noexcept, never blocks, no allocation, no lock.
  std::size_t receive(std::span<HidReport> out) noexcept override;
  [[nodiscard]] LinkState state() const noexcept override;
  [[nodiscard]] LinkCounters counters() const noexcept override;

  [[nodiscard]] const std::string& description() const noexcept { return description_; }
  // Failed opens since start (the reconnect thread's attempts), for monitoring and tests.
  [[nodiscard]] std::uint64_t failed_opens() const noexcept { return failed_opens_.load(); }
  // The last open failure's message (reconnect thread's; takes a lock: not for the cycle).
  [[nodiscard]] std::string last_error() const;

 private:
  void reconnect_loop();

  std::string description_;
  HidOptions options_;
  HidBackend backend_;
  void* device_ = nullptr;                  // the cycle's device; only receive() touches it
  std::atomic<void*> handoff_{nullptr};     // thread -> cycle: a freshly opened device
  std::atomic<void*> lost_{nullptr};        // cycle -> thread: a device to close and replace
  std::atomic<LinkState> state_{LinkState::up};
  AtomicLinkCounters counters_;
  std::atomic<std::uint64_t> failed_opens_{0};

  mutable std::mutex mutex_;  // thread <-> destructor and last_error(); never taken by receive()
  std::condition_variable wake_;
  bool stop_ = false;
  std::string last_error_;
  std::thread thread_;
};

// Opens a hidapi hidraw device (by path, or vendor:product[:serial]) and starts reconnecting
// on loss. Fails with a message naming the device: "HID device 046d:c52b: cannot open: ...".
[[nodiscard]] Result<std::unique_ptr<HidapiTransport>> open_hid(const HidOptions& options);
// The same with any backend (tests).
[[nodiscard]] Result<std::unique_ptr<HidapiTransport>> open_hid(const HidOptions& options, HidBackend backend);

}  // namespace osteon
