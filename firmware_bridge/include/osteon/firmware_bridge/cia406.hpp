#pragma once
// CANopen absolute encoders (CiA 406), by configuration only (no SDO, no EDS): the NMT start
// frame, the heartbeat as freshness, and the position from TPDO1 in its default mapping
// (object 0x6004 "position value", 32-bit unsigned little endian, first bytes of the PDO).
// decode(): noexcept, no allocation, O(1).
#include <osteon/drivers/transport.hpp>
#include <osteon/rt_core/step.hpp>

#include <cstdint>
#include <span>

namespace osteon {

// NMT states as the heartbeat carries them (CiA 301).
enum class NmtState : std::uint8_t {
  bootup = 0x00,
  stopped = 0x04,
  operational = 0x05,
  pre_operational = 0x7F,
  unknown = 0xFF,  // no heartbeat seen yet
};

// NMT commands (frame id 0x000, data {command, node}; node 0 = all nodes).
inline constexpr std::uint8_t kNmtStart = 0x01;
inline constexpr std::uint8_t kNmtStop = 0x02;
inline constexpr std::uint8_t kNmtEnterPreOperational = 0x80;
inline constexpr std::uint8_t kNmtResetNode = 0x81;
inline constexpr std::uint8_t kNmtResetCommunication = 0x82;

inline constexpr std::uint32_t kCanOpenTpdo1 = 0x180;
inline constexpr std::uint32_t kCanOpenHeartbeat = 0x700;

struct Cia406Config {
  std::uint8_t node_id = 1;       // 1..127
  std::uint16_t channel = 0;      // Reading::channel of the position
  std::uint8_t position_bytes = 4;  // 1..8 bytes of TPDO1, little endian, unsigned
  double scale = 1.0;             // value = raw * scale + offset (counts by default)
  double offset = 0.0;
  // A position is flagged kReadingFault unless a heartbeat of this node said operational
  // within this time before the PDO (0: do not check the heartbeat).
  std::int64_t heartbeat_timeout_ns = 300'000'000;
};

struct Cia406Counters {
  std::uint64_t pdos = 0;          // TPDO1 frames decoded
  std::uint64_t heartbeats = 0;
  std::uint64_t short_pdos = 0;    // shorter than position_bytes: ignored
  std::uint64_t stale_pdos = 0;    // flagged: no fresh operational heartbeat
  std::uint64_t other_frames = 0;  // not this node's
};

// The NMT "start remote node" frame for node (0: all nodes).
[[nodiscard]] CanFrame nmt_command_frame(std::uint8_t command, std::uint8_t node, std::int64_t t_ns = 0) noexcept;
[[nodiscard]] inline CanFrame nmt_start_frame(std::uint8_t node, std::int64_t t_ns = 0) noexcept {
  return nmt_command_frame(kNmtStart, node, t_ns);
}

class Cia406Decoder {
 public:
  Cia406Decoder() = default;
  explicit Cia406Decoder(const Cia406Config& config) noexcept : cfg_(config) {}

  // Heartbeat: updates the state; TPDO1: one position reading. Returns readings written.
  std::size_t decode(const CanFrame& frame, std::span<Reading> out) noexcept;

  [[nodiscard]] NmtState nmt_state() const noexcept { return state_; }
  [[nodiscard]] std::int64_t last_heartbeat_ns() const noexcept { return last_hb_ns_; }
  // A heartbeat within the timeout, saying operational.
  [[nodiscard]] bool fresh(std::int64_t now_ns) const noexcept;
  [[nodiscard]] std::uint64_t last_raw_position() const noexcept { return last_raw_; }
  [[nodiscard]] const Cia406Counters& counters() const noexcept { return counters_; }
  [[nodiscard]] const Cia406Config& config() const noexcept { return cfg_; }

 private:
  Cia406Config cfg_;
  NmtState state_ = NmtState::unknown;
  std::int64_t last_hb_ns_ = 0;
  bool seen_hb_ = false;
  std::uint64_t last_raw_ = 0;
  Cia406Counters counters_;
};

}  // namespace osteon
