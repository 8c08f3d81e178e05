#include <osteon/hil_mocks/cia406_node.hpp>

namespace osteon {

bool MockCia406Node::receive(const CanFrame& frame) noexcept {
  if (!booted_ || frame.id != 0x000 || frame.len < 2) return false;  // not on the bus before boot-up
  const std::uint8_t node = frame.data[1];
  if (node != 0 && node != cfg_.node_id) return false;
  switch (frame.data[0]) {
    case kNmtStart:
      if (state_ != NmtState::operational) next_pdo_ns_ = frame.t_ns;  // first PDO at once
      state_ = NmtState::operational;
      return true;
    case kNmtStop: state_ = NmtState::stopped; return true;
    case kNmtEnterPreOperational: state_ = NmtState::pre_operational; return true;
    case kNmtResetNode:
    case kNmtResetCommunication:
      state_ = NmtState::bootup;
      booted_ = false;
      return true;
    default: return false;
  }
}

std::size_t MockCia406Node::poll(std::int64_t now_ns, std::span<CanFrame> out) noexcept {
  std::size_t n = 0;
  const auto push = [&](std::uint32_t id, std::uint8_t len, const std::uint8_t* bytes) {
    if (n == out.size()) return false;
    CanFrame f;
    f.id = id;
    f.len = len;
    for (std::uint8_t i = 0; i < len; ++i) f.data[i] = bytes[i];
    f.t_ns = now_ns;
    out[n++] = f;
    return true;
  };
  if (!booted_) {  // the boot-up message, then pre-operational (CiA 301)
    const std::uint8_t b = 0x00;
    if (!push(kCanOpenHeartbeat + cfg_.node_id, 1, &b)) return n;
    booted_ = true;
    state_ = NmtState::pre_operational;
    next_hb_ns_ = now_ns + cfg_.heartbeat_period_ns;
  }
  if (now_ns >= next_hb_ns_) {
    const auto b = static_cast<std::uint8_t>(state_);
    if (!push(kCanOpenHeartbeat + cfg_.node_id, 1, &b)) return n;
    next_hb_ns_ = now_ns + cfg_.heartbeat_period_ns;
  }
  if (state_ == NmtState::operational && now_ns >= next_pdo_ns_) {
    std::uint8_t d[8] = {};
    const std::uint8_t len = cfg_.pdo_bytes > 8 ? 8 : cfg_.pdo_bytes;
    for (std::uint8_t i = 0; i < len && i < 4; ++i) d[i] = static_cast<std::uint8_t>(position_ >> (8 * i));
    if (!push(kCanOpenTpdo1 + cfg_.node_id, len, d)) return n;
    next_pdo_ns_ = now_ns + cfg_.pdo_period_ns;
  }
  return n;
}

}  // namespace osteon
