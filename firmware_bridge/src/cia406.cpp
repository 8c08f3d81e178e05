#include <osteon/firmware_bridge/cia406.hpp>

namespace osteon {

CanFrame nmt_command_frame(std::uint8_t command, std::uint8_t node, std::int64_t t_ns) noexcept {
  CanFrame f;
  f.id = 0x000;
  f.len = 2;
  f.data[0] = command;
  f.data[1] = node;
  f.t_ns = t_ns;
  return f;
}

bool Cia406Decoder::fresh(std::int64_t now_ns) const noexcept {
  return seen_hb_ && state_ == NmtState::operational && now_ns - last_hb_ns_ <= cfg_.heartbeat_timeout_ns;
}

std::size_t Cia406Decoder::decode(const CanFrame& frame, std::span<Reading> out) noexcept {
  if ((frame.id & 0xE0000000u) != 0) {  // extended, remote or error frames: not CANopen's
    ++counters_.other_frames;
    return 0;
  }
  const std::uint32_t id = frame.id & 0x7FFu;
  const std::size_t len = frame.len < sizeof(frame.data) ? frame.len : sizeof(frame.data);
  if (id == kCanOpenHeartbeat + cfg_.node_id) {
    if (len < 1) {
      ++counters_.other_frames;
      return 0;
    }
    ++counters_.heartbeats;
    const std::uint8_t s = frame.data[0] & 0x7Fu;  // bit 7: the toggle bit of node guarding
    switch (s) {
      case 0x00: state_ = NmtState::bootup; break;
      case 0x04: state_ = NmtState::stopped; break;
      case 0x05: state_ = NmtState::operational; break;
      case 0x7F: state_ = NmtState::pre_operational; break;
      default: state_ = NmtState::unknown; break;
    }
    last_hb_ns_ = frame.t_ns;
    seen_hb_ = true;
    return 0;
  }
  if (id != kCanOpenTpdo1 + cfg_.node_id) {
    ++counters_.other_frames;
    return 0;
  }
  const std::size_t nbytes = cfg_.position_bytes < 1 ? 1 : (cfg_.position_bytes > 8 ? 8 : cfg_.position_bytes);
  if (len < nbytes) {
    ++counters_.short_pdos;
    return 0;
  }
  std::uint64_t raw = 0;
  for (std::size_t i = 0; i < nbytes; ++i) raw |= static_cast<std::uint64_t>(frame.data[i]) << (8 * i);
  last_raw_ = raw;
  ++counters_.pdos;
  std::uint8_t flags = 0;
  if (cfg_.heartbeat_timeout_ns > 0 && !fresh(frame.t_ns)) {
    flags = kReadingFault;
    ++counters_.stale_pdos;
  }
  if (out.empty()) return 0;
  out[0] = Reading{cfg_.channel, flags, static_cast<double>(raw) * cfg_.scale + cfg_.offset, frame.t_ns};
  return 1;
}

}  // namespace osteon
