#include <osteon/bridge/service_notify.hpp>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <fmt/format.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>
#include <utility>

namespace osteon {

ServiceNotifier::ServiceNotifier(std::string socket, std::int64_t watchdog_ns) noexcept
    : socket_(std::move(socket)), watchdog_ns_(watchdog_ns > 0 ? watchdog_ns : 0) {}

ServiceNotifier ServiceNotifier::from_environment() noexcept {
  const char* sock = std::getenv("NOTIFY_SOCKET");  // NOLINT(concurrency-mt-unsafe): read once at start
  if (sock == nullptr || sock[0] == '\0') return {};
  std::int64_t wd = 0;
  if (const char* usec = std::getenv("WATCHDOG_USEC")) {  // NOLINT(concurrency-mt-unsafe)
    char* end = nullptr;
    const long long v = std::strtoll(usec, &end, 10);
    if (end != usec && *end == '\0' && v > 0) wd = v * 1000;
    if (const char* pid = std::getenv("WATCHDOG_PID")) {  // NOLINT(concurrency-mt-unsafe)
      if (std::strtoll(pid, nullptr, 10) != static_cast<long long>(getpid())) wd = 0;  // another process's watchdog
    }
  }
  try {
    return {std::string(sock), wd};
  } catch (...) {  // (allocation)
    return {};
  }
}

ServiceNotifier::~ServiceNotifier() {
  if (fd_ >= 0) ::close(fd_);
}

ServiceNotifier::ServiceNotifier(ServiceNotifier&& o) noexcept
    : socket_(std::move(o.socket_)), watchdog_ns_(o.watchdog_ns_), fd_(std::exchange(o.fd_, -1)),
      error_(std::move(o.error_)), ready_(o.ready_), pings_(o.pings_), cycles_at_ping_(o.cycles_at_ping_),
      last_ping_ns_(o.last_ping_ns_) {}

ServiceNotifier& ServiceNotifier::operator=(ServiceNotifier&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    socket_ = std::move(o.socket_);
    watchdog_ns_ = o.watchdog_ns_;
    fd_ = std::exchange(o.fd_, -1);
    error_ = std::move(o.error_);
    ready_ = o.ready_;
    pings_ = o.pings_;
    cycles_at_ping_ = o.cycles_at_ping_;
    last_ping_ns_ = o.last_ping_ns_;
  }
  return *this;
}

bool ServiceNotifier::notify(std::string_view message) noexcept {
  if (socket_.empty()) return true;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (socket_.size() >= sizeof(addr.sun_path) || (socket_[0] != '/' && socket_[0] != '@')) {
    error_ = "NOTIFY_SOCKET is neither an absolute path nor an abstract name (or too long)";
    return false;
  }
  std::memcpy(addr.sun_path, socket_.data(), socket_.size());
  if (socket_[0] == '@') addr.sun_path[0] = '\0';  // the abstract namespace: not NUL-terminated
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + socket_.size());
  if (fd_ < 0) fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    error_ = fmt::format("socket: {}", std::strerror(errno));
    return false;
  }
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the sockets API
  const ssize_t n = ::sendto(fd_, message.data(), message.size(), MSG_NOSIGNAL | MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&addr), len);
  if (n < 0 || static_cast<std::size_t>(n) != message.size()) {
    error_ = fmt::format("sendto {}: {}", socket_, n < 0 ? std::strerror(errno) : "short datagram");
    return false;
  }
  return true;
}

void ServiceNotifier::tick(std::uint64_t cycles, std::int64_t now_ns, std::string_view status) noexcept {
  if (socket_.empty() || cycles == 0) return;
  if (!ready_) {
    bool sent = false;
    try {
      sent = notify(status.empty() ? std::string("READY=1") : fmt::format("READY=1\nSTATUS={}", status));
    } catch (...) {  // NOLINT(bugprone-empty-catch): (allocation) tried again at the next tick
    }
    if (!sent) return;
    ready_ = true;
    cycles_at_ping_ = cycles;
    last_ping_ns_ = now_ns;
    return;
  }
  if (watchdog_ns_ == 0 || cycles <= cycles_at_ping_ || now_ns - last_ping_ns_ < watchdog_ns_ / 4) return;
  if (!notify("WATCHDOG=1")) return;
  ++pings_;
  cycles_at_ping_ = cycles;
  last_ping_ns_ = now_ns;
}

}  // namespace osteon
