#pragma once
// A mock CiA 406 absolute encoder node: boots (boot-up message), sends its heartbeat
// (0x700 + node) every heartbeat period, and TPDO1 (0x180 + node, the 32-bit position little
// endian) every PDO period, but only once an NMT "start remote node" addressed to it (or to all
// nodes) has made it operational, like a real node. Stop / pre-operational / reset commands
// are obeyed too. Every member: noexcept, no allocation.
#include <osteon/drivers/transport.hpp>
#include <osteon/firmware_bridge/cia406.hpp>

#include <cstdint>
#include <span>

namespace osteon {

struct MockCia406Config {
  std::uint8_t node_id = 1;
  std::int64_t heartbeat_period_ns = 100'000'000;  // object 0x1017 (producer heartbeat time)
  std::int64_t pdo_period_ns = 1'000'000;          // event timer of TPDO1
  std::uint8_t pdo_bytes = 4;                      // bytes of TPDO1 (the position, little endian)
};

class MockCia406Node {
 public:
  explicit MockCia406Node(const MockCia406Config& config) noexcept : cfg_(config) {}

  void set_position(std::uint32_t position) noexcept { position_ = position; }
  // A frame from the bus (NMT commands are id 0x000). Returns true if the node acted on it;
  // before its boot-up message (the first poll) the node is not on the bus and ignores it.
  bool receive(const CanFrame& frame) noexcept;
  // Frames due at now_ns (boot-up first, then heartbeats and PDOs), into out; returns how many.
  std::size_t poll(std::int64_t now_ns, std::span<CanFrame> out) noexcept;

  [[nodiscard]] NmtState state() const noexcept { return state_; }

 private:
  MockCia406Config cfg_;
  NmtState state_ = NmtState::bootup;
  bool booted_ = false;
  std::uint32_t position_ = 0;
  std::int64_t next_hb_ns_ = 0;
  std::int64_t next_pdo_ns_ = 0;
};

}  // namespace osteon
