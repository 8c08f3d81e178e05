// OpenIGTLink output (see openigtlink.hpp). The TCP server is plain POSIX (so that it can bind
// to a given address and port 0); libOpenIGTLink builds and packs the TDATA messages.
#include <osteon/outputs/openigtlink.hpp>

#if OSTEON_HAVE_OPENIGTLINK

#include "threaded_output.hpp"

#include <igtlMath.h>
#include <igtlTimeStamp.h>
#include <igtlTrackingDataMessage.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace osteon {
namespace {

constexpr std::size_t kTdataNameBytes = 20;  // IGTL_TDATA_LEN_NAME

struct Client {
  int fd = -1;
  std::vector<unsigned char> pending;  // the rest of a message the kernel did not take at once
  std::size_t offset = 0;
};

class OpenIGTLinkOutput final : public detail::ThreadedOutput {
 public:
  OpenIGTLinkOutput(OpenIGTLinkOptions o, std::vector<std::string> names)
      : ThreadedOutput(std::move(names), o.rate_hz, o.ring_capacity), options_(std::move(o)) {}
  ~OpenIGTLinkOutput() override { stop(); }
  std::string_view kind() const noexcept override { return "openigtlink"; }
  std::uint16_t local_port() const noexcept override { return port_.load(std::memory_order_relaxed); }

 protected:
  Result<void> open() override {
    const std::string where =
        "openigtlink output " + options_.bind_address + ":" + std::to_string(options_.port);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(options_.port);
    if (::inet_pton(AF_INET, options_.bind_address.c_str(), &addr.sin_addr) != 1)
      return fail(ErrorKind::invalid, where + ": not an IPv4 address");
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (listen_fd_ < 0) return fail(ErrorKind::io, where + ": socket: " + std::strerror(errno));
    const int one = 1;
    ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0 ||
        ::listen(listen_fd_, 16) != 0) {
      const int e = errno;
      ::close(listen_fd_);
      listen_fd_ = -1;
      return fail(ErrorKind::io, where + ": cannot listen: " + std::strerror(e));
    }
    sockaddr_in bound{};
    socklen_t len = sizeof bound;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&bound), &len);
    port_.store(ntohs(bound.sin_port), std::memory_order_relaxed);

    message_ = igtl::TrackingDataMessage::New();
    message_->SetDeviceName(options_.device_name.c_str());
    elements_.clear();
    for (const auto& name : bone_names()) {
      igtl::TrackingDataElement::Pointer e = igtl::TrackingDataElement::New();
      e->SetName(name.c_str());
      e->SetType(igtl::TrackingDataElement::TYPE_6D);
      message_->AddTrackingDataElement(e);
      elements_.push_back(e);
    }
    timestamp_ = igtl::TimeStamp::New();
    return {};
  }

  void poll() noexcept override {
    for (;;) {  // accept every waiting client
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) break;
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      try {
        clients_list_.push_back(Client{fd, {}, 0});
      } catch (...) {
        ::close(fd);
      }
    }
    // Read and ignore what clients send (GET_/STT_TDATA...); EOF or an error: the client left.
    for (auto& c : clients_list_) {
      unsigned char sink[512];
      for (;;) {
        const ssize_t r = ::recv(c.fd, sink, sizeof sink, MSG_DONTWAIT);
        if (r > 0) continue;
        if (r == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) drop(c);
        break;
      }
    }
    flush_pending();
    prune();
  }

  void handle(const PoseFrame& frame) noexcept override {
    if (clients_list_.empty()) return;
    try {
      pack(frame);
    } catch (...) {
      add(send_errors_);
      return;
    }
    const auto* data = static_cast<const unsigned char*>(message_->GetPackPointer());
    const auto size = static_cast<std::size_t>(message_->GetPackSize());
    flush_pending();
    for (auto& c : clients_list_) {
      if (c.fd < 0) continue;
      if (!c.pending.empty()) {  // still busy with an older message: this client misses one
        add(send_errors_);
        continue;
      }
      const ssize_t r = ::send(c.fd, data, size, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (r == static_cast<ssize_t>(size)) {
        add(sent_);
      } else if (r >= 0 || errno == EAGAIN || errno == EWOULDBLOCK) {
        const std::size_t done = r > 0 ? static_cast<std::size_t>(r) : 0;
        try {
          c.pending.assign(data + done, data + size);
          c.offset = 0;
        } catch (...) {
          drop(c);  // a half-sent message cannot be finished: the stream would be corrupt
        }
      } else {
        add(send_errors_);
        drop(c);
      }
    }
    prune();
  }

  void close() noexcept override {
    for (auto& c : clients_list_) drop(c);
    prune();
    if (listen_fd_ >= 0) ::close(listen_fd_);
    listen_fd_ = -1;
  }

 private:
  void pack(const PoseFrame& frame) {
    const std::size_t n = elements_.size() < frame.bone_count ? elements_.size() : frame.bone_count;
    const bool convert = options_.conversion != FrameConversion::none;
    const double s = options_.millimetres_per_unit;
    for (std::size_t i = 0; i < n; ++i) {
      const PoseFrameBone& b = frame.bones[i];
      const double w = b.rotation[0], x = b.rotation[1], y = b.rotation[2], z = b.rotation[3];
      double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                        {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                        {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
      double p[3] = {b.position[0] * s, b.position[1] * s, b.position[2] * s};
      if (convert) {  // R' = D R D, p' = D p, D = diag(-1, -1, 1): flips the signs of r[i][2], r[2][j] for i, j < 2
        for (int row = 0; row < 3; ++row)
          for (int col = 0; col < 3; ++col)
            if ((row < 2) != (col < 2)) r[row][col] = -r[row][col];
        p[0] = -p[0];
        p[1] = -p[1];
      }
      igtl::Matrix4x4 m;
      for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 3; ++col) m[row][col] = static_cast<float>(r[row][col]);
        m[row][3] = static_cast<float>(p[row]);
      }
      m[3][0] = m[3][1] = m[3][2] = 0.0f;
      m[3][3] = 1.0f;
      elements_[i]->SetMatrix(m);
    }
    const std::int64_t wall = frame.wall_ns();
    timestamp_->SetTime(static_cast<igtlUint32>(wall / 1'000'000'000), static_cast<igtlUint32>(wall % 1'000'000'000));
    message_->SetTimeStamp(timestamp_);
    message_->Pack();
  }

  void flush_pending() noexcept {
    for (auto& c : clients_list_) {
      if (c.fd < 0 || c.pending.empty()) continue;
      const std::size_t left = c.pending.size() - c.offset;
      const ssize_t r = ::send(c.fd, c.pending.data() + c.offset, left, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (r > 0) {
        c.offset += static_cast<std::size_t>(r);
        if (c.offset == c.pending.size()) {
          c.pending.clear();
          c.offset = 0;
          add(sent_);
        }
      } else if (r < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        add(send_errors_);
        drop(c);
      }
    }
  }

  static void drop(Client& c) noexcept {
    if (c.fd >= 0) ::close(c.fd);
    c.fd = -1;
  }
  void prune() noexcept {
    std::erase_if(clients_list_, [](const Client& c) { return c.fd < 0; });
    clients_.store(clients_list_.size(), std::memory_order_relaxed);
  }

  OpenIGTLinkOptions options_;
  std::atomic<std::uint16_t> port_{0};
  int listen_fd_ = -1;
  std::vector<Client> clients_list_;  // worker thread only
  igtl::TrackingDataMessage::Pointer message_;
  std::vector<igtl::TrackingDataElement::Pointer> elements_;
  igtl::TimeStamp::Pointer timestamp_;
};

}  // namespace

Result<std::unique_ptr<Output>> make_openigtlink_output(OpenIGTLinkOptions options,
                                                        std::vector<std::string> bone_names) {
  if (bone_names.size() > kMaxBones)
    return fail(ErrorKind::invalid, "openigtlink output: more than " + std::to_string(kMaxBones) + " bones");
  for (const auto& n : bone_names)
    if (n.empty() || n.size() > kTdataNameBytes)
      return fail(ErrorKind::invalid, "openigtlink output: bone name '" + n +
                                          "' does not fit TDATA's 20-byte name field");
  if (options.device_name.size() > 20)
    return fail(ErrorKind::invalid, "openigtlink output: device name longer than 20 bytes");
  return std::unique_ptr<Output>(std::make_unique<OpenIGTLinkOutput>(std::move(options), std::move(bone_names)));
}

}  // namespace osteon

#else  // built without OpenIGTLink

namespace osteon {

Result<std::unique_ptr<Output>> make_openigtlink_output(OpenIGTLinkOptions, std::vector<std::string>) {
  return fail(ErrorKind::invalid,
              "openigtlink output: this build has no OpenIGTLink (configured with OSTEON_WITH_OPENIGTLINK=OFF)");
}

}  // namespace osteon

#endif
