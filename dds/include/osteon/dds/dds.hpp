#pragma once
// osteon on DDS (Eclipse Cyclone DDS's C API; README, "DDS"): the output and the watcher.
//
// The output publishes, for one mannequin (keyed by its id, in an optional partition):
//   osteon/skeleton     every published cycle: seq, CLOCK_MONOTONIC and wall-clock stamps, every
//                       bone's world pose and flags, the joint angles. Best effort, KEEP_LAST 1,
//                       deadline two periods, automatic liveliness (lease 500 ms by default).
//   osteon/description  bone names, parents, rest frames. Reliable, transient-local, KEEP_LAST 1.
//   rt/tf               ROS 2's /tf (tf2_msgs::msg::dds_::TFMessage_): every bone in its parent
//                       (the root in world_frame). Reliable, volatile, KEEP_LAST 100.
//   rt/tf_static        the rest transforms. Reliable, transient-local, KEEP_LAST 1.
// dds_write serialises, allocates and sends in its caller: it runs only on the output's own
// thread, which takes the cycle's snapshot from its own lock-free triple buffer
// (Pipeline::add_snapshot_reader) right after each cycle; the real-time thread never calls DDS.
#include <osteon/bridge/bridge.hpp>
#include <osteon/bridge/snapshot.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

namespace osteon {

inline constexpr const char* kDdsSkeletonTopic = "osteon/skeleton";
inline constexpr const char* kDdsDescriptionTopic = "osteon/description";
inline constexpr const char* kDdsTfTopic = "rt/tf";
inline constexpr const char* kDdsTfStaticTopic = "rt/tf_static";
inline constexpr int kDdsTfDepth = 100;

struct DdsOptions {
  std::uint32_t domain = 0;
  std::string partition;  // empty: the default partition (the one ROS 2 uses)
  std::string mannequin_id = "osteon";
  std::string world_frame = "world";
  double rate_hz = 0.0;          // <= 0: every cycle
  double liveliness_ms = 500.0;  // automatic liveliness lease of osteon/skeleton
  double loop_rate_hz = 1000.0;  // the cycle's rate (the output thread wakes after each cycle)
  // SCHED_FIFO priority of the output thread, below the loop's (0: normal scheduling). Refused
  // (no CAP_SYS_NICE): normal scheduling, and warning() says so.
  int priority = 0;
};

// The flags / [outputs.dds] with their defaults filled in.
// The thread's SCHED_FIFO priority: 10 below the loop's (none when the loop has none).
[[nodiscard]] DdsOptions dds_options(const DdsFlags& flags, const std::string& default_id, double loop_rate_hz,
                                     int loop_priority = 0);

struct DdsCounters {
  std::uint64_t published = 0;      // cycles written (one skeleton and one TFMessage each)
  std::uint64_t skipped = 0;        // cycles the output thread never saw (it was late)
  std::uint64_t decimated = 0;      // cycles left out by rate_hz
  std::uint64_t write_errors = 0;   // failed dds_write calls
  std::uint64_t deadlines_missed = 0;  // osteon/skeleton's offered-deadline misses
  std::int64_t thread_cpu_ns = 0;   // the output thread's CPU time (after stop())
  std::int64_t thread_wall_ns = 0;  // how long the thread ran (after stop())
};

class DdsOutput {
 public:
  // Load time: the participant, topics and writers; the description and tf_static written.
  // `model` and `reader` must outlive the output.
  [[nodiscard]] static Result<std::unique_ptr<DdsOutput>> create(DdsOptions options, const SkeletonModel& model,
                                                                 SnapshotChannel& reader);
  ~DdsOutput();
  DdsOutput(const DdsOutput&) = delete;
  DdsOutput& operator=(const DdsOutput&) = delete;
  // Starts the output thread. Idempotent.
  [[nodiscard]] Result<void> start();
  // Publishes what the reader holds, waits up to 1 s for the reliable readers' acks, joins the
  // thread and deletes the participant. Idempotent.
  void stop() noexcept;
  [[nodiscard]] DdsCounters counters() const noexcept;
  [[nodiscard]] const DdsOptions& options() const noexcept;
  // Empty, or why the thread runs at normal priority (after start()).
  [[nodiscard]] std::string warning() const;

  struct Impl;

 private:
  explicit DdsOutput(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// `osteon watch`: every mannequin on the domain (in `partition`, or every partition), one line
// each (or one JSON object per mannequin per refresh), every `refresh_s`, for `seconds` (<= 0:
// until `stop`). Returns an error if the participant cannot be created.
struct WatchOptions {
  std::uint32_t domain = 0;
  std::string partition;  // empty: every partition (the default one included)
  double seconds = 0.0;
  double refresh_s = 0.5;
  bool json = false;
};
[[nodiscard]] Result<void> run_watch(const WatchOptions& options, const std::atomic<bool>& stop);

}  // namespace osteon
