// UDP pose stream (docs/udp-pose-stream.md).
#include <osteon/outputs/udp.hpp>

#include "le.hpp"
#include "threaded_output.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

namespace osteon {

std::size_t encode_udp_pose_packet(const PoseFrame& frame, std::span<std::byte> out) noexcept {
  using detail::store_le;
  const std::size_t n = frame.bone_count < kMaxBones ? frame.bone_count : kMaxBones;
  const std::size_t size = udp_packet_size(n);
  if (out.size() < size) return 0;
  std::byte* p = out.data();
  std::memset(p, 0, size);
  std::memcpy(p, "OSTP", 4);
  std::uint16_t flags = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (frame.bones[i].flags != 0) flags |= kUdpFlagDegraded;
  store_le<std::uint16_t>(p + 4, kUdpPoseStreamVersion);
  store_le<std::uint16_t>(p + 6, flags);
  store_le<std::uint64_t>(p + 8, frame.seq);
  detail::store_le_i64(p + 16, frame.t_ns);
  detail::store_le_i64(p + 24, frame.wall_ns_first);
  store_le<std::uint32_t>(p + 32, static_cast<std::uint32_t>(n));
  store_le<std::uint16_t>(p + 36, static_cast<std::uint16_t>(kUdpBoneRecordSize));
  // 38..39 reserved (0)
  for (std::size_t i = 0; i < n; ++i) {
    std::byte* b = p + kUdpHeaderSize + i * kUdpBoneRecordSize;
    const PoseFrameBone& bone = frame.bones[i];
    store_le<std::uint16_t>(b, static_cast<std::uint16_t>(i));
    for (std::size_t k = 0; k < 3; ++k) detail::store_le_f64(b + 4 + 8 * k, bone.position[k]);
    for (std::size_t k = 0; k < 4; ++k) detail::store_le_f64(b + 28 + 8 * k, bone.rotation[k]);
    b[60] = static_cast<std::byte>(bone.flags);
  }
  return size;
}

namespace {

class UdpOutput final : public detail::ThreadedOutput {
 public:
  UdpOutput(UdpOptions o, std::vector<std::string> names)
      : ThreadedOutput(std::move(names), o.rate_hz, o.ring_capacity), options_(std::move(o)),
        buffer_(udp_packet_size(kMaxBones)) {}
  ~UdpOutput() override { stop(); }
  std::string_view kind() const noexcept override { return "udp"; }

 protected:
  Result<void> open() override {
    const std::string where = "udp output " + options_.host + ":" + std::to_string(options_.port);
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* res = nullptr;
    if (const int rc = getaddrinfo(options_.host.c_str(), nullptr, &hints, &res); rc != 0 || res == nullptr)
      return fail(ErrorKind::invalid, where + ": cannot resolve the host as IPv4: " + gai_strerror(rc));
    std::memcpy(&dest_, res->ai_addr, sizeof(sockaddr_in));
    freeaddrinfo(res);
    dest_.sin_port = htons(options_.port);
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd_ < 0) return fail(ErrorKind::io, where + ": socket: " + std::strerror(errno));
    return {};
  }
  void handle(const PoseFrame& frame) noexcept override {
    const std::size_t size = encode_udp_pose_packet(frame, buffer_);
    const ssize_t rc = ::sendto(fd_, buffer_.data(), size, MSG_NOSIGNAL, reinterpret_cast<const sockaddr*>(&dest_),
                                sizeof dest_);
    if (rc == static_cast<ssize_t>(size))
      add(sent_);
    else
      add(send_errors_);  // EAGAIN (socket buffer full), ECONNREFUSED (ICMP from a previous packet), ...
  }
  void close() noexcept override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  UdpOptions options_;
  std::vector<std::byte> buffer_;
  sockaddr_in dest_{};
  int fd_ = -1;
};

}  // namespace

Result<std::unique_ptr<Output>> make_udp_output(UdpOptions options, std::vector<std::string> bone_names) {
  if (bone_names.size() > kMaxBones)
    return fail(ErrorKind::invalid, "udp output: more than " + std::to_string(kMaxBones) + " bones");
  if (options.port == 0) return fail(ErrorKind::invalid, "udp output: port 0 (set the receiver's port)");
  return std::unique_ptr<Output>(std::make_unique<UdpOutput>(std::move(options), std::move(bone_names)));
}

}  // namespace osteon
