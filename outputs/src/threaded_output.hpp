#pragma once
// The common half of the ring-and-worker outputs (OpenIGTLink, UDP, pose lines): publish()
// decimates and pushes into a lock-free SPSC ring (osteon::SpscRing, osteon/rt_core/spsc_ring.hpp, header
// only); a worker std::thread drains it and calls handle(), polls for housekeeping (accepting
// clients) and sleeps 1 ms when the ring is empty. The real-time side touches only the ring,
// the decimator and relaxed atomic counters: no lock, no allocation, no system call.
#include <osteon/rt_core/spsc_ring.hpp>
#include <osteon/outputs/output.hpp>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

namespace osteon::detail {

class ThreadedOutput : public Output {
 public:
  ThreadedOutput(std::vector<std::string> bone_names, double rate_hz, std::size_t ring_capacity)
      : Output(std::move(bone_names)), decimator_(rate_hz), ring_(ring_capacity) {}
  ~ThreadedOutput() override = default;  // derived classes call stop() in their destructors

  Result<void> start() final;
  void stop() noexcept final;
  bool publish(const PoseFrame& frame) noexcept final;
  OutputCounters counters() const noexcept override;

 protected:
  // In start()'s thread, before the worker starts: open sockets / files.
  virtual Result<void> open() = 0;
  // Worker thread.
  virtual void handle(const PoseFrame& frame) noexcept = 0;
  virtual void poll() noexcept {}
  virtual void idle() noexcept {}   // the ring ran empty
  virtual void close() noexcept {}  // after the last frame, before the worker exits

  static void add(std::atomic<std::uint64_t>& c, std::uint64_t n = 1) noexcept {
    c.fetch_add(n, std::memory_order_relaxed);
  }
  std::atomic<std::uint64_t> sent_{0};
  std::atomic<std::uint64_t> send_errors_{0};
  std::atomic<std::uint64_t> clients_{0};

 private:
  void run() noexcept;

  RateDecimator decimator_;  // real-time thread only
  SpscRing<PoseFrame> ring_;
  std::atomic<std::uint64_t> published_{0};
  std::atomic<std::uint64_t> decimated_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<bool> stopping_{false};
  std::thread worker_;
};

}  // namespace osteon::detail
