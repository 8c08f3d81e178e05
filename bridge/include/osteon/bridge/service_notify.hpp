#pragma once
// Telling the service manager the truth (systemd's notification protocol, sd_notify(3)), without
// libsystemd: each message is one datagram of "KEY=VALUE" lines sent to the AF_UNIX socket that
// $NOTIFY_SOCKET names (a path, or "@name" in the abstract namespace). On top of it the policy of
// a real-time daemon: READY=1 once the loop completed its first cycle, and WATCHDOG=1 only while
// the loop's cycle counter advances, so that a stalled loop (a driver blocking in the cycle, a
// lost thread) stops the pings and the service manager restarts the service (WatchdogSec=).
// Used from a non-real-time thread (`osteon run`'s main thread), never from the loop.
#include <cstdint>
#include <string>
#include <string_view>

namespace osteon {

class ServiceNotifier {
 public:
  // Without a socket: every call is a no-op (not started by a service manager).
  ServiceNotifier() noexcept = default;
  // `socket`: a path or "@abstract-name"; `watchdog_ns`: WatchdogSec= (0: no watchdog).
  ServiceNotifier(std::string socket, std::int64_t watchdog_ns) noexcept;
  // From $NOTIFY_SOCKET and $WATCHDOG_USEC; the watchdog only when $WATCHDOG_PID is unset or this
  // process's pid (sd_watchdog_enabled(3)).
  [[nodiscard]] static ServiceNotifier from_environment() noexcept;
  ~ServiceNotifier();
  ServiceNotifier(const ServiceNotifier&) = delete;
  ServiceNotifier& operator=(const ServiceNotifier&) = delete;
  ServiceNotifier(ServiceNotifier&& o) noexcept;
  ServiceNotifier& operator=(ServiceNotifier&& o) noexcept;

  [[nodiscard]] bool enabled() const noexcept { return !socket_.empty(); }
  [[nodiscard]] std::int64_t watchdog_ns() const noexcept { return watchdog_ns_; }
  // One datagram; false (and error() says why) when it could not be sent. True without a socket.
  bool notify(std::string_view message) noexcept;
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

  // Called every few tens of ms with the loop's completed-cycle counter: READY=1 (with `status`
  // as STATUS=) when the first cycle has completed; then WATCHDOG=1 when the counter advanced
  // since the last ping and a quarter of the watchdog period has passed since it. A counter that
  // stands still sends nothing, whatever the time.
  void tick(std::uint64_t cycles, std::int64_t now_ns, std::string_view status = {}) noexcept;
  [[nodiscard]] bool ready() const noexcept { return ready_; }
  [[nodiscard]] std::uint64_t pings() const noexcept { return pings_; }

 private:
  std::string socket_;
  std::int64_t watchdog_ns_ = 0;
  int fd_ = -1;
  std::string error_;
  bool ready_ = false;
  std::uint64_t pings_ = 0;
  std::uint64_t cycles_at_ping_ = 0;
  std::int64_t last_ping_ns_ = 0;
};

}  // namespace osteon
