#pragma once
// UDP pose stream: one datagram per kept frame, sendto a configured IPv4 host:port, in the
// versioned binary layout of docs/udp-pose-stream.md (magic "OSTP", version 1, little endian).
#include <osteon/outputs/output.hpp>

#include <cstddef>
#include <span>
#include <string>

namespace osteon {

inline constexpr std::size_t kUdpHeaderSize = 40;
inline constexpr std::size_t kUdpBoneRecordSize = 64;
inline constexpr std::uint16_t kUdpPoseStreamVersion = 1;
inline constexpr std::uint16_t kUdpFlagDegraded = 1;  // some bone is stale, clamped or faulted
[[nodiscard]] constexpr std::size_t udp_packet_size(std::size_t bones) noexcept {
  return kUdpHeaderSize + kUdpBoneRecordSize * bones;
}

struct UdpOptions {
  std::string host = "127.0.0.1";  // IPv4 address or a name resolved (IPv4) at start()
  std::uint16_t port = 18950;
  double rate_hz = 0.0;            // <= 0: every published frame
  std::size_t ring_capacity = 64;
};

// Encodes `frame` into `out` (at least udp_packet_size(frame.bone_count) bytes); returns the
// packet size, 0 if `out` is too small. noexcept, no allocation.
std::size_t encode_udp_pose_packet(const PoseFrame& frame, std::span<std::byte> out) noexcept;

[[nodiscard]] Result<std::unique_ptr<Output>> make_udp_output(UdpOptions options, std::vector<std::string> bone_names);

}  // namespace osteon
