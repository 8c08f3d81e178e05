#pragma once
// One snapshot per cycle: everything a consumer of the cycle needs (the poses, the joint angles
// per degree of freedom, each channel's raw and calibrated value and state, each transport's
// link state and counters, the loop's statistics), in fixed arrays (no allocation), filled by
// the cycle once and handed off through one lock-free triple buffer (SnapshotChannel): a reader
// on any other thread takes the latest one and never blocks or slows the cycle. The names
// (bones, channels, DOFs, transports) are not copied per cycle: they are the model's and the
// mannequin's, fixed at load time (Pipeline::model(), Pipeline::transport_names()).
#include <osteon/drivers/transport.hpp>
#include <osteon/firmware_bridge/integrity.hpp>
#include <osteon/rt_core/limits.hpp>
#include <osteon/rt_core/step.hpp>
#include <osteon/rt_core/triple_buffer.hpp>

#include <array>
#include <cstdint>

namespace osteon {

inline constexpr std::size_t kMaxTransports = 16;

enum class ChannelHealth : std::uint8_t {
  unseen,   // no reading since start
  fresh,    // read within its stale timeout
  stale,    // no reading for longer than its stale timeout (the joint's stale policy applies)
  faulted,  // the last reading carried a fault (device flag, non-finite, overflowing calibration)
};

struct BoneSample {
  std::array<double, 3> position{};           // world, the anatomy's units
  std::array<double, 4> orientation{1, 0, 0, 0};  // world, unit quaternion [w, x, y, z], w >= 0
  std::uint8_t flags = 0;                     // kBoneStale | kBoneClamped | kBoneFaulted
};

struct ChannelSample {
  double raw = 0.0;       // last raw value: counts (absolute / incremental) or radians (angle)
  double angle = 0.0;     // calibrated, unfiltered (rad)
  double filtered = 0.0;  // after its filter: what the joints use (rad)
  std::int64_t last_ns = 0;  // CLOCK_MONOTONIC of its last reading (0: never)
  ChannelHealth health = ChannelHealth::unseen;
  double unwrapped = 0.0;  // continuous counts (absolute / incremental) or radians: what a zero captures
};

struct TransportSample {
  LinkState state = LinkState::closed;
  LinkCounters link;     // received, dropped, errors, reconnects
  std::uint32_t readings = 0;  // readings this source produced in this cycle
  IntegrityCounters integrity;  // its decoders': corrupted (CRC), repeated and skipped (counter)
};

struct LoopSample {
  std::uint64_t cycles = 0;          // cycles run so far (this one included)
  std::uint64_t overruns = 0;
  std::uint64_t readings = 0;        // readings so far
  std::int64_t latency_ns = 0;       // this cycle's wake-up latency (0 when not run by the loop)
  std::int64_t worst_latency_ns = 0;
  std::int64_t worst_cycle_ns = 0;
  double rate_hz = 0.0;              // the configured rate
  std::array<std::uint64_t, 40> latency_histogram{};  // bucket k: [2^k, 2^(k+1)) ns
};

struct CycleSnapshot {
  std::uint64_t seq = 0;        // cycle number, from 1
  std::int64_t t_ns = 0;        // the cycle's wake time, CLOCK_MONOTONIC
  std::int64_t wall_ns = 0;     // CLOCK_REALTIME when the snapshot was taken
  std::uint8_t status = 0;      // StepStatus of the cycle
  std::uint32_t bone_count = 0, dof_count = 0, channel_count = 0, transport_count = 0;
  std::uint32_t stale_channels = 0, faulted_channels = 0, clamped_dofs = 0;
  std::array<BoneSample, kMaxBones> bones{};
  std::array<double, kMaxDofs> dof{};  // rad, after stale policy and limits (model order)
  std::array<ChannelSample, kMaxChannels> channels{};
  std::array<TransportSample, kMaxTransports> transports{};
  LoopSample loop;
};

using SnapshotChannel = TripleBuffer<CycleSnapshot>;

// Fills the pose, DOF and channel parts of `out` from a cycle's state. noexcept, no allocation.
void fill_snapshot(const SkeletonModel& model, const PoseState& state, std::int64_t t_ns, CycleSnapshot& out) noexcept;

}  // namespace osteon
