#pragma once
// Output: where the real-time loop hands each cycle's pose. publish() runs on the real-time
// thread: it never blocks, never allocates, takes no lock and makes no system call; it copies
// the frame into the output's own lock-free SPSC ring (full: the frame is dropped and counted)
// and the output's worker thread does the I/O. start() / stop() are load time.
//
//   std::vector<std::unique_ptr<osteon::Output>> outs;   // or an osteon::OutputSet
//   outs.push_back(*osteon::make_udp_output({.host = "127.0.0.1", .port = 18950}, model.bone_names));
//   for (auto& o : outs) if (auto r = o->start(); !r) die(r.error().message);
//   // every cycle, after step():
//   source.fill(model, state, now_ns, frame);  for (auto& o : outs) o->publish(frame);
//   // shutdown:
//   for (auto& o : outs) o->stop();
#include <osteon/outputs/pose_frame.hpp>
#include <osteon/rt_core/error.hpp>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

// A snapshot; each field is exact on its own (relaxed atomics), not a transaction across fields.
struct OutputCounters {
  std::uint64_t published = 0;    // frames accepted by publish() (after rate decimation)
  std::uint64_t decimated = 0;    // frames skipped by the output's rate
  std::uint64_t dropped = 0;      // frames lost because the ring was full (or the output closed)
  std::uint64_t sent = 0;         // messages handed to the kernel / lines written / poses stored
  std::uint64_t send_errors = 0;  // failed sends or writes (OpenIGTLink: also frames a slow
                                  // client missed while its previous message was pending)
  std::uint64_t clients = 0;      // connected clients (OpenIGTLink), else 0
};

class Output {
 public:
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;
  virtual ~Output() = default;

  // Load time: opens sockets / files / shared memory, starts the worker. Error names the output.
  [[nodiscard]] virtual Result<void> start() = 0;
  // Load time: the worker sends what is queued, closes and is joined. Idempotent.
  virtual void stop() noexcept = 0;
  // Real-time thread (one producer). True when the frame was taken (queued or stored); false
  // when decimated by the output's rate or dropped (ring full, or not started for shm).
  virtual bool publish(const PoseFrame& frame) noexcept = 0;
  [[nodiscard]] virtual OutputCounters counters() const noexcept = 0;
  // "openigtlink", "udp", "shm", "pose-lines"
  [[nodiscard]] virtual std::string_view kind() const noexcept = 0;
  // The local port a network server is bound to (after start(); OpenIGTLink), else 0.
  [[nodiscard]] virtual std::uint16_t local_port() const noexcept { return 0; }
  [[nodiscard]] std::span<const std::string> bone_names() const noexcept { return bone_names_; }

 protected:
  explicit Output(std::vector<std::string> bone_names) : bone_names_(std::move(bone_names)) {}

 private:
  std::vector<std::string> bone_names_;
};

// Keeps frames at most at rate_hz, from the frames' own t_ns (so deterministic for a given
// input): the first frame passes, then one per period on average. rate_hz <= 0: every frame.
class RateDecimator {
 public:
  explicit RateDecimator(double rate_hz) noexcept;
  [[nodiscard]] bool accept(std::int64_t t_ns) noexcept;

 private:
  std::int64_t period_ns_ = 0;
  std::int64_t next_ns_ = 0;
  bool first_ = true;
};

// Several outputs as one: start() starts all (stopping the started ones on failure),
// publish() publishes to each (real-time safe), stop() stops all.
class OutputSet {
 public:
  void add(std::unique_ptr<Output> output) { outputs_.push_back(std::move(output)); }
  [[nodiscard]] Result<void> start();
  void publish(const PoseFrame& frame) noexcept {
    for (auto& o : outputs_) o->publish(frame);
  }
  void stop() noexcept {
    for (auto& o : outputs_) o->stop();
  }
  [[nodiscard]] std::span<const std::unique_ptr<Output>> outputs() const noexcept { return outputs_; }

 private:
  std::vector<std::unique_ptr<Output>> outputs_;
};

}  // namespace osteon
