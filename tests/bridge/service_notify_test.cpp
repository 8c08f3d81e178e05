// ServiceNotifier: the sd_notify datagram protocol against a socket this test binds (what
// systemd does), and the READY / WATCHDOG policy: READY=1 after the first completed cycle,
// WATCHDOG=1 only while the cycle counter advances.
#include <osteon/bridge/service_notify.hpp>

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <poll.h>
#include <string>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace {

constexpr std::int64_t kS = 1'000'000'000;

// A datagram socket bound like systemd's notify socket: a path, or an abstract name ("@...").
class NotifySocket {
 public:
  explicit NotifySocket(std::string name) : name_(std::move(name)) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, name_.data(), name_.size());
    if (name_[0] == '@') addr.sun_path[0] = '\0';
    const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name_.size());
    if (name_[0] == '/') std::filesystem::remove(name_);
    bound_ = ::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), len) == 0;
  }
  ~NotifySocket() {
    ::close(fd_);
    if (name_[0] == '/') std::filesystem::remove(name_);
  }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;
  [[nodiscard]] bool bound() const { return bound_; }
  // The next datagram within `ms`, or nullopt.
  std::optional<std::string> next(int ms = 200) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, ms) != 1) return std::nullopt;
    char buf[512];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n < 0) return std::nullopt;
    return std::string(buf, static_cast<std::size_t>(n));
  }

 private:
  std::string name_;
  int fd_ = -1;
  bool bound_ = false;
};

std::string socket_path(const char* tag) {
  return (std::filesystem::temp_directory_path() / ("osteon-notify-" + std::to_string(getpid()) + "-" + tag)).string();
}

TEST(ServiceNotify, ReadyAfterTheFirstCycleThenWatchdogOnlyWhileTheCounterAdvances) {
  NotifySocket sock(socket_path("policy"));
  ASSERT_TRUE(sock.bound());
  osteon::ServiceNotifier n(socket_path("policy"), 2 * kS);
  ASSERT_TRUE(n.enabled());
  EXPECT_EQ(n.watchdog_ns(), 2 * kS);
  n.tick(0, 1 * kS, "loop running");  // no cycle completed yet: nothing
  EXPECT_FALSE(n.ready());
  EXPECT_FALSE(sock.next(50));
  n.tick(1, 1 * kS, "loop running");
  EXPECT_TRUE(n.ready());
  EXPECT_EQ(sock.next(), "READY=1\nSTATUS=loop running");
  n.tick(5, 1 * kS + kS / 4 - 1, "loop running");  // advanced, but within a quarter period: nothing
  EXPECT_FALSE(sock.next(50));
  n.tick(9, 1 * kS + kS / 2);  // advanced, a quarter period on: a ping (and READY only once)
  EXPECT_EQ(sock.next(), "WATCHDOG=1");
  EXPECT_EQ(n.pings(), 1U);
  // The loop stalls: the counter stands still, whatever the time.
  for (std::int64_t t = 2 * kS; t < 60 * kS; t += kS / 10) n.tick(9, t);
  EXPECT_FALSE(sock.next(50));
  EXPECT_EQ(n.pings(), 1U);
  n.tick(10, 60 * kS);  // it moves again: pinged at once
  EXPECT_EQ(sock.next(), "WATCHDOG=1");
  EXPECT_EQ(n.pings(), 2U);
  EXPECT_TRUE(n.notify("STOPPING=1"));
  EXPECT_EQ(sock.next(), "STOPPING=1");
}

TEST(ServiceNotify, NoWatchdogPeriodMeansReadyButNoPings) {
  NotifySocket sock(socket_path("nowd"));
  ASSERT_TRUE(sock.bound());
  osteon::ServiceNotifier n(socket_path("nowd"), 0);
  n.tick(1, kS);
  EXPECT_EQ(sock.next(), "READY=1");
  for (std::uint64_t c = 2; c < 50; ++c) n.tick(c, static_cast<std::int64_t>(c) * kS);
  EXPECT_FALSE(sock.next(50));
  EXPECT_EQ(n.pings(), 0U);
}

TEST(ServiceNotify, AbstractSocketName) {
  const std::string name = "@osteon-notify-test-" + std::to_string(getpid());
  NotifySocket sock(name);
  ASSERT_TRUE(sock.bound());
  osteon::ServiceNotifier n(name, kS);
  EXPECT_TRUE(n.notify("STATUS=abstract"));
  EXPECT_EQ(sock.next(), "STATUS=abstract");
}

TEST(ServiceNotify, FromTheEnvironmentLikeSystemd) {
  const std::string path = socket_path("env");
  NotifySocket sock(path);
  ASSERT_TRUE(sock.bound());
  ::unsetenv("NOTIFY_SOCKET");
  EXPECT_FALSE(osteon::ServiceNotifier::from_environment().enabled());  // not under a service manager
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "3000000", 1);
  ::unsetenv("WATCHDOG_PID");
  {
    auto n = osteon::ServiceNotifier::from_environment();
    EXPECT_TRUE(n.enabled());
    EXPECT_EQ(n.watchdog_ns(), 3 * kS);
    n.tick(1, kS);
    EXPECT_EQ(sock.next(), "READY=1");
  }
  ::setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
  EXPECT_EQ(osteon::ServiceNotifier::from_environment().watchdog_ns(), 3 * kS);
  ::setenv("WATCHDOG_PID", std::to_string(getpid() + 1).c_str(), 1);  // another process's watchdog
  EXPECT_EQ(osteon::ServiceNotifier::from_environment().watchdog_ns(), 0);
  ::setenv("WATCHDOG_USEC", "nonsense", 1);
  ::unsetenv("WATCHDOG_PID");
  EXPECT_EQ(osteon::ServiceNotifier::from_environment().watchdog_ns(), 0);
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
}

TEST(ServiceNotify, UnreachableOrBadSocketIsAnErrorNotACrash) {
  osteon::ServiceNotifier gone(socket_path("nobody-listens"), kS);
  EXPECT_FALSE(gone.notify("READY=1"));
  EXPECT_NE(gone.error().find("nobody-listens"), std::string::npos) << gone.error();
  gone.tick(1, kS);
  EXPECT_FALSE(gone.ready());  // READY not counted as sent: tried again
  osteon::ServiceNotifier relative("relative/path", kS);
  EXPECT_FALSE(relative.notify("READY=1"));
  EXPECT_FALSE(relative.error().empty());
  osteon::ServiceNotifier none;
  EXPECT_TRUE(none.notify("READY=1"));  // no service manager: a no-op
  EXPECT_FALSE(none.enabled());
}

}  // namespace
