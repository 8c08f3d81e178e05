#pragma once
// The embedding API (README, "Embedding osteon"): a mannequin config loaded into one pipeline
// object (the transports from a factory of the caller's choice, the real drivers by default),
// then either its own real-time loop thread (start) with the latest cycle snapshot readable
// from any other thread (latest), or one cycle at a time from the host's own loop (cycle).
// Outputs are added before it runs; stop() ends it cleanly. Errors are values (Result); no
// exception crosses this API. `osteon run`, `osteon demo` and the tests use this very object.
#include <osteon/bridge/bridge.hpp>
#include <osteon/bridge/outputs_sink.hpp>
#include <osteon/bridge/recording.hpp>
#include <osteon/bridge/rt_log.hpp>
#include <osteon/bridge/snapshot.hpp>

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace osteon {

class Pipeline {
 public:
  // Loads and validates the config and opens its transports through `transports` (nullptr:
  // the real drivers). The factory must outlive nothing: the transports it made are owned here.
  [[nodiscard]] static Result<std::unique_ptr<Pipeline>> load(const std::filesystem::path& config,
                                                              TransportFactory* transports = nullptr) noexcept;
  [[nodiscard]] static Result<std::unique_ptr<Pipeline>> parse(std::string_view text, const std::string& source,
                                                               const std::filesystem::path& base_dir,
                                                               TransportFactory* transports = nullptr) noexcept;
  [[nodiscard]] static std::unique_ptr<Pipeline> from(Mannequin m);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // ---- before it runs ----
  // The outputs of `osteon run`'s flags (pose lines, UDP, OpenIGTLink, shared memory).
  [[nodiscard]] Result<void> add_outputs(const OutputFlags& flags) noexcept;
  // A caller's sink, called from the cycle after each step (real-time rules: no blocking, no
  // allocation). Not owned. The optional outputs it names (PoseSink::pose_outputs) are added to
  // the step's selection.
  [[nodiscard]] Result<void> add_sink(PoseSink& sink) noexcept;
  // The step's path and optional per-bone outputs (step.hpp; default: the fast path, the world
  // pose only, which is all the snapshot and every built-in output read). The outputs of the
  // sinks added so far (and later) are always included. Resets the pose state.
  [[nodiscard]] Result<void> set_step_options(StepOptions options) noexcept;
  [[nodiscard]] StepOptions step_options() const noexcept { return state_->options; }
  // Records the raw input traffic (docs/recording.md).
  [[nodiscard]] Result<void> record(RecorderOptions options) noexcept;
  // A snapshot reader of its own for one consumer thread (the DDS output, the operator page):
  // take() the newest snapshot, read front(). Lock-free, never slows the cycle.
  [[nodiscard]] Result<SnapshotChannel*> add_snapshot_reader() noexcept;
  // Called on the loop's own thread once it is set up, before its first cycle, and after its
  // last (the Seccomp tests install a per-thread syscall filter there). Before start() only.
  [[nodiscard]] Result<void> on_loop_thread(std::function<void()> start, std::function<void()> stop = {}) noexcept;

  // ---- its own real-time loop thread ----
  // Starts the loop (the config's [loop]: rate, SCHED_FIFO priority, CPU, mlockall) for
  // `max_cycles` cycles (0: until stop()). Returns the loop's warnings (SCHED_FIFO refused...)
  // once it started; they are also in warnings().
  [[nodiscard]] Result<void> start(std::uint64_t max_cycles = 0) noexcept;
  [[nodiscard]] Result<void> start(const LoopOptions& options, std::uint64_t max_cycles = 0) noexcept;
  [[nodiscard]] bool running() const noexcept { return running_.load(std::memory_order_acquire); }
  // Ends the loop (if started), joins its threads, stops the recorder and the outputs (they send
  // what is queued). Idempotent; the destructor calls it.
  void stop() noexcept;
  // Waits until the loop ended by itself (max_cycles) or was stopped; at most `timeout_ms`
  // (negative: no limit). True if it ended.
  bool wait(int timeout_ms = -1) noexcept;

  // ---- or one cycle at a time, from the host's loop (not while started) ----
  // Polls every source at `wake_ns` (CLOCK_MONOTONIC, or the host's simulated time), steps,
  // publishes to the outputs and the snapshot. noexcept, no allocation. Returns the readings.
  std::size_t cycle(std::int64_t wake_ns) noexcept;
  // Not real-time: waits (at most about 2 s per output) until every queueing output has room
  // for the next cycle's frame, as a replay does. For a host that runs cycles faster than real
  // time (an offline simulation) and wants every frame written; a real-time host never calls it
  // (a full output queue drops the frame and counts it).
  void wait_for_outputs();

  // ---- from any thread ----
  // The newest snapshot into `out`; false when no cycle ran yet. Copies under a reader-side
  // lock only (the cycle never takes it).
  bool latest(CycleSnapshot& out) noexcept;
  // The active model; valid until the next reload_calibration() (which may free it).
  [[nodiscard]] const SkeletonModel& model() const noexcept { return *m_.active.load(std::memory_order_acquire); }
  [[nodiscard]] Mannequin& mannequin() noexcept { return m_; }
  [[nodiscard]] const PoseState& state() const noexcept { return *state_; }  // after stop(), or between cycle() calls
  [[nodiscard]] const LoopStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const std::vector<std::string>& warnings() const noexcept { return warnings_; }
  [[nodiscard]] const std::vector<LinkEvent>& link_events() const noexcept { return link_events_; }  // after stop()
  [[nodiscard]] const OutputsSink* outputs() const noexcept { return outputs_.get(); }
  [[nodiscard]] Recorder* recorder() noexcept { return recorder_.get(); }
  // The real-time log: messages of the loop (overruns, link changes); drain from one thread.
  [[nodiscard]] RtLog& log() noexcept { return log_; }
  // `osteon run --stats`: the sources' counters and link events as JSON.
  [[nodiscard]] std::string stats_json() const;
  // Reloads the calibration file; installed for the next cycle (SIGHUP in `osteon run`).
  [[nodiscard]] Result<void> reload_calibration() noexcept;
  // The zero of every channel with a reading in `snapshot` (a live one, from a snapshot reader)
  // written atomically to the config's [calibration] file, then installed as reload_calibration()
  // does. Returns the number of channels captured. Not real-time.
  [[nodiscard]] Result<std::size_t> capture_zero(const CycleSnapshot& snapshot) noexcept;

 private:
  explicit Pipeline(Mannequin m);
  Result<void> not_running(std::string_view what) const;
  Mannequin m_;
  std::unique_ptr<PoseState> state_;
  LoopStats stats_;
  std::unique_ptr<OutputsSink> outputs_;
  std::vector<PoseSink*> sinks_;
  std::unique_ptr<Recorder> recorder_;
  RtLog log_;
  SnapshotChannel* latest_ = nullptr;
  std::mutex latest_mutex_;
  std::mutex reload_mutex_;  // SIGHUP and the operator page's capture may reload at the same time
  std::vector<std::string> warnings_;
  std::vector<LinkEvent> link_events_;
  std::function<void()> on_thread_start_, on_thread_stop_;
  std::atomic<bool> stop_{false}, running_{false}, started_{false}, ready_{false};
  std::thread loop_, watcher_;
  std::array<Reading, 1024> readings_{};
};

}  // namespace osteon
