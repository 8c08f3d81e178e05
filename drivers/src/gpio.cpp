#include "osteon/drivers/gpio.hpp"

#include "clock.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <gpiod.h>
#include <poll.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>

namespace osteon {
namespace {

constexpr std::size_t kReadBatch = 16;  // libgpiod 1.6 reads at most 16 events per call
constexpr std::int64_t kRealtimeThresholdNs = 3600LL * 1'000'000'000;

struct ChipCloser {
  void operator()(gpiod_chip* c) const noexcept { gpiod_chip_close(c); }
};

}  // namespace

struct GpiodTransport::Impl {
  std::unique_ptr<gpiod_chip, ChipCloser> chip;  // owns the lines and their event fds
  std::vector<int> owned_fds;                    // adopt_event_fds only
  std::vector<pollfd> pfds;                      // one per line, in request order
  std::array<gpiod_line_event, kReadBatch> events{};
  std::atomic<LinkState> state{LinkState::up};
  AtomicLinkCounters counters;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl() {
    for (int fd : owned_fds) ::close(fd);
  }

  std::size_t receive(std::span<GpioEdge> out) noexcept {
    if (state.load(std::memory_order_relaxed) == LinkState::closed || out.empty()) return 0;
    for (pollfd& p : pfds) p.revents = 0;
    if (::poll(pfds.data(), pfds.size(), 0) <= 0) return 0;
    std::size_t n = 0;
    const std::int64_t mono = detail::monotonic_ns();
    for (std::size_t line = 0; line < pfds.size() && n < out.size(); ++line) {
      const short rev = pfds[line].revents;
      if ((rev & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (rev & POLLIN) == 0) {
        fail_link();
        return finish(out, n);
      }
      if ((rev & POLLIN) == 0) continue;
      while (n < out.size()) {
        const auto want = static_cast<unsigned>(std::min(kReadBatch, out.size() - n));
        const int got = gpiod_line_event_read_fd_multiple(pfds[line].fd, events.data(), want);
        if (got < 0) {
          if (errno != EAGAIN && errno != EWOULDBLOCK) fail_link();
          break;
        }
        if (got == 0) break;
        for (int i = 0; i < got; ++i) {
          const gpiod_line_event& e = events[static_cast<std::size_t>(i)];
          std::int64_t t = detail::timespec_ns(e.ts);
          if (t > mono + kRealtimeThresholdNs) t += mono - detail::realtime_ns();
          out[n++] = GpioEdge{static_cast<std::uint16_t>(line),
                              static_cast<std::uint8_t>(e.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? 1 : 0), t};
        }
        if (static_cast<unsigned>(got) < want) break;
      }
    }
    return finish(out, n);
  }

  void fail_link() noexcept {
    AtomicLinkCounters::add(counters.errors);
    state.store(LinkState::closed, std::memory_order_relaxed);
  }

  std::size_t finish(std::span<GpioEdge> out, std::size_t n) noexcept {
    // Stable insertion sort by time: the lines were read one after the other.
    for (std::size_t i = 1; i < n; ++i) {
      const GpioEdge e = out[i];
      std::size_t j = i;
      for (; j > 0 && out[j - 1].t_ns > e.t_ns; --j) out[j] = out[j - 1];
      out[j] = e;
    }
    AtomicLinkCounters::add(counters.received, n);
    return n;
  }
};

GpiodTransport::GpiodTransport(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
GpiodTransport::~GpiodTransport() = default;
std::size_t GpiodTransport::receive(std::span<GpioEdge> out) noexcept { return impl_->receive(out); }
LinkState GpiodTransport::state() const noexcept { return impl_->state.load(std::memory_order_relaxed); }
LinkCounters GpiodTransport::counters() const noexcept { return impl_->counters.snapshot(); }

std::unique_ptr<GpiodTransport> GpiodTransport::adopt_event_fds(std::vector<int> fds) {
  auto impl = std::make_unique<GpiodTransport::Impl>();
  for (int fd : fds) {
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
    impl->pfds.push_back(pollfd{fd, POLLIN, 0});
  }
  impl->owned_fds = std::move(fds);
  return std::make_unique<GpiodTransport>(std::move(impl));
}

Result<std::unique_ptr<GpiodTransport>> open_gpio(const GpioOptions& options) {
  const std::string where = fmt::format("GPIO chip '{}'", options.chip);
  auto sys_fail = [&](const std::string& what) {
    const int err = errno;
    return fail(ErrorKind::io, fmt::format("{}: {}: {} ({})", where, what, detail::errno_name(err),
                                           std::strerror(err)));
  };
  if (options.chip.empty()) return fail(ErrorKind::invalid, "GPIO: no chip given");
  if (options.lines.empty() || options.lines.size() > GPIOD_LINE_BULK_MAX_LINES)
    return fail(ErrorKind::invalid,
                fmt::format("{}: request 1..{} lines (got {})", where, GPIOD_LINE_BULK_MAX_LINES, options.lines.size()));

  auto impl = std::make_unique<GpiodTransport::Impl>();
  errno = 0;
  impl->chip.reset(gpiod_chip_open_lookup(options.chip.c_str()));
  if (!impl->chip) {
    if (errno == 0) errno = ENOENT;  // no chip of that name, path, label or number
    return sys_fail("cannot open");
  }

  gpiod_line_bulk bulk;
  gpiod_line_bulk_init(&bulk);
  for (std::size_t i = 0; i < options.lines.size(); ++i) {
    const GpioLineSpec& spec = options.lines[i];
    gpiod_line* line = nullptr;
    std::string line_name;
    if (!spec.name.empty()) {
      line_name = fmt::format("line '{}'", spec.name);
      errno = 0;
      line = gpiod_chip_find_line(impl->chip.get(), spec.name.c_str());
    } else if (spec.offset >= 0) {
      line_name = fmt::format("line {}", spec.offset);
      errno = 0;
      line = gpiod_chip_get_line(impl->chip.get(), static_cast<unsigned>(spec.offset));
    } else {
      return fail(ErrorKind::invalid, fmt::format("{}: line #{} has neither a name nor an offset", where, i));
    }
    if (line == nullptr) {
      if (errno == 0) errno = ENOENT;
      return sys_fail(line_name + ": not found");
    }
    gpiod_line_bulk_add(&bulk, line);
  }

  int flags = options.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  switch (options.bias) {
    case GpioBias::as_is: break;
    case GpioBias::disable: flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE; break;
    case GpioBias::pull_up: flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP; break;
    case GpioBias::pull_down: flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN; break;
  }
  if (gpiod_line_request_bulk_both_edges_events_flags(&bulk, options.consumer.c_str(), flags) != 0)
    return sys_fail("cannot request the lines for both-edge events (busy, or bias unsupported)");

  for (std::size_t i = 0; i < options.lines.size(); ++i) {
    const int fd = gpiod_line_event_get_fd(gpiod_line_bulk_get_line(&bulk, static_cast<unsigned>(i)));
    if (fd < 0) return sys_fail(fmt::format("line #{}: no event file descriptor", i));
    if (::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK) != 0)
      return sys_fail(fmt::format("line #{}: fcntl(O_NONBLOCK)", i));
    impl->pfds.push_back(pollfd{fd, POLLIN, 0});
  }
  return std::make_unique<GpiodTransport>(std::move(impl));
}

}  // namespace osteon
