#include "osteon/drivers/gpio.hpp"

#include "clock.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <gpiod.h>
#include <poll.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

namespace osteon {
namespace {

constexpr std::size_t kReadBatch = 16;  // libgpiod 1.6 reads at most 16 events per call
constexpr std::size_t kMaxLines = 64;   // GPIOD_LINE_BULK_MAX_LINES
constexpr std::size_t kMaxEdges = 4096; // the largest work budget (bridge: max_edges)
constexpr std::int64_t kRealtimeThresholdNs = 3600LL * 1'000'000'000;

struct ChipCloser {
  void operator()(gpiod_chip* c) const noexcept { gpiod_chip_close(c); }
};

}  // namespace

// One request of the lines: the chip (which owns the lines and their event fds) or adopted fds.
struct GpioLines {
  std::unique_ptr<gpiod_chip, ChipCloser> chip;
  std::vector<int> owned_fds;  // adopt_event_fds only
  std::vector<pollfd> pfds;    // one per line, in request order
  GpioLines() = default;
  GpioLines(const GpioLines&) = delete;
  GpioLines& operator=(const GpioLines&) = delete;
  ~GpioLines() {
    for (int fd : owned_fds) ::close(fd);
  }
  static std::unique_ptr<GpioLines> adopt(std::vector<int> fds) {
    auto l = std::make_unique<GpioLines>();
    for (int fd : fds) {
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
      l->pfds.push_back(pollfd{fd, POLLIN, 0});
    }
    l->owned_fds = std::move(fds);
    return l;
  }
};

namespace {
Result<std::unique_ptr<GpioLines>> request_lines(const GpioOptions& options);
}  // namespace

struct GpiodTransport::Impl {
  GpioLines* lines = nullptr;                 // the cycle's request; only receive() touches it
  std::unique_ptr<GpioLines> owned;           // ... owned here while the cycle has it
  std::atomic<GpioLines*> handoff{nullptr};   // link thread -> cycle: a freshly opened request
  std::atomic<GpioLines*> lost{nullptr};      // cycle -> link thread: a request to close and replace
  std::function<std::unique_ptr<GpioLines>()> reopen;  // empty: a loss closes the link for good
  std::int64_t reconnect_interval_ns = 100'000'000;
  std::size_t line_count = 0;

  std::array<gpiod_line_event, kReadBatch> events{};
  std::vector<GpioEdge> scratch = std::vector<GpioEdge>(kMaxEdges);  // the lines' runs, before the merge
  std::array<std::size_t, kMaxLines> run_begin{}, run_end{};
  std::array<std::int64_t, kMaxLines> last_t{};  // the last timestamp handed out per line
  std::atomic<LinkState> state{LinkState::up};
  AtomicLinkCounters counters;

  std::mutex mutex;
  std::condition_variable wake;
  bool stop = false;
  std::thread thread;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl() {
    if (thread.joinable()) {
      {
        std::lock_guard lk(mutex);
        stop = true;
      }
      wake.notify_all();
      thread.join();
    }
    delete handoff.exchange(nullptr);
    delete lost.exchange(nullptr);
    // `owned` closes the cycle's request.
  }

  void install(std::unique_ptr<GpioLines> l) noexcept {
    owned = std::move(l);
    lines = owned.get();
    line_count = std::min(lines->pfds.size(), kMaxLines);
  }

  void start_link_thread() {
    if (reopen) thread = std::thread([this] { link_loop(); });
  }

  // The link thread: closes a lost request, then reopens every reconnect interval until it works.
  void link_loop() {
    const auto step = std::chrono::nanoseconds(std::min<std::int64_t>(reconnect_interval_ns, 10'000'000));
    std::unique_lock lk(mutex);
    bool reconnecting = false;
    std::int64_t next = 0;
    while (!stop) {
      if (GpioLines* l = lost.exchange(nullptr, std::memory_order_acquire)) {
        lk.unlock();
        delete l;  // closes the chip (or the adopted fds)
        lk.lock();
        reconnecting = true;
        next = detail::monotonic_ns();
      }
      if (reconnecting && detail::monotonic_ns() >= next) {
        lk.unlock();
        std::unique_ptr<GpioLines> l;
        try {
          l = reopen();  // may block, may allocate: this is not the cycle's thread
        } catch (...) {  // NOLINT(bugprone-empty-catch): a failed reopen is retried
        }
        lk.lock();
        if (l && l->pfds.size() == line_count) {
          handoff.store(l.release(), std::memory_order_release);
          reconnecting = false;
        } else {
          next = detail::monotonic_ns() + reconnect_interval_ns;
        }
        continue;
      }
      wake.wait_for(lk, step, [this] { return stop; });
    }
  }

  void lose_link() noexcept {
    AtomicLinkCounters::add(counters.errors);
    if (!reopen) {
      state.store(LinkState::closed, std::memory_order_relaxed);
      return;  // kept open (nothing else will read it); closed with the transport
    }
    state.store(LinkState::down, std::memory_order_relaxed);
    lost.store(owned.release(), std::memory_order_release);  // the link thread closes it
    lines = nullptr;
  }

  std::size_t receive(std::span<GpioEdge> out) noexcept {
    if (lines == nullptr) {
      GpioLines* l = handoff.exchange(nullptr, std::memory_order_acquire);
      if (l == nullptr) return 0;  // still reconnecting
      owned.reset(l);
      lines = l;
      state.store(LinkState::up, std::memory_order_relaxed);
      AtomicLinkCounters::add(counters.reconnects);
    }
    if (state.load(std::memory_order_relaxed) == LinkState::closed || out.empty()) return 0;
    std::vector<pollfd>& pfds = lines->pfds;
    for (pollfd& p : pfds) p.revents = 0;
    if (::poll(pfds.data(), pfds.size(), 0) <= 0) return 0;
    const std::size_t budget = std::min(out.size(), scratch.size());
    std::size_t total = 0;
    const std::int64_t mono = detail::monotonic_ns();
    bool failed = false;
    for (std::size_t line = 0; line < line_count; ++line) {
      run_begin[line] = run_end[line] = total;
      if (failed || total >= budget) continue;
      const short rev = pfds[line].revents;
      if ((rev & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (rev & POLLIN) == 0) {
        failed = true;
        continue;
      }
      if ((rev & POLLIN) == 0) continue;
      while (total < budget) {
        const auto want = static_cast<unsigned>(std::min(kReadBatch, budget - total));
        const int got = gpiod_line_event_read_fd_multiple(pfds[line].fd, events.data(), want);
        if (got < 0) {
          if (errno != EAGAIN && errno != EWOULDBLOCK) failed = true;
          break;
        }
        if (got == 0) break;
        for (int i = 0; i < got; ++i) {
          const gpiod_line_event& e = events[static_cast<std::size_t>(i)];
          std::int64_t t = detail::timespec_ns(e.ts);
          if (t > mono + kRealtimeThresholdNs) t += mono - detail::realtime_ns();
          if (t < last_t[line]) {  // older than the last one of its line: the documented rule
            AtomicLinkCounters::add(counters.misordered);
            t = last_t[line];
          }
          last_t[line] = t;
          scratch[total++] = GpioEdge{static_cast<std::uint16_t>(line),
                                      static_cast<std::uint8_t>(e.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? 1 : 0), t};
        }
        if (static_cast<unsigned>(got) < want) break;
      }
      run_end[line] = total;
    }
    merge(out, total);
    if (total == out.size()) AtomicLinkCounters::add(counters.budget_stops);
    AtomicLinkCounters::add(counters.received, total);
    if (failed) lose_link();
    return total;
  }

  // Each line's run is in time order: repeatedly take the earliest head (ties: the lower line).
  void merge(std::span<GpioEdge> out, std::size_t total) noexcept {
    std::array<std::size_t, kMaxLines> head = run_begin;
    std::size_t live = 0;
    std::array<std::uint8_t, kMaxLines> order{};  // the lines that have edges
    for (std::size_t l = 0; l < line_count; ++l)
      if (run_end[l] > run_begin[l]) order[live++] = static_cast<std::uint8_t>(l);
    for (std::size_t k = 0; k < total; ++k) {
      std::size_t best = live;
      for (std::size_t j = 0; j < live; ++j) {
        const std::size_t l = order[j];
        if (head[l] == run_end[l]) continue;
        if (best == live || scratch[head[l]].t_ns < scratch[head[order[best]]].t_ns) best = j;
      }
      const std::size_t l = order[best];
      out[k] = scratch[head[l]++];
      if (head[l] == run_end[l]) order[best] = order[--live];  // this line is done
    }
  }
};

GpiodTransport::GpiodTransport(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
GpiodTransport::~GpiodTransport() = default;
std::size_t GpiodTransport::receive(std::span<GpioEdge> out) noexcept { return impl_->receive(out); }
LinkState GpiodTransport::state() const noexcept { return impl_->state.load(std::memory_order_relaxed); }
LinkCounters GpiodTransport::counters() const noexcept { return impl_->counters.snapshot(); }

std::unique_ptr<GpiodTransport> GpiodTransport::adopt_event_fds(std::vector<int> fds) {
  auto impl = std::make_unique<GpiodTransport::Impl>();
  impl->install(GpioLines::adopt(std::move(fds)));
  return std::make_unique<GpiodTransport>(std::move(impl));
}

std::unique_ptr<GpiodTransport> GpiodTransport::adopt_event_fds(std::vector<int> fds,
                                                                std::function<std::vector<int>()> reopen,
                                                                std::int64_t reconnect_interval_ns) {
  auto impl = std::make_unique<GpiodTransport::Impl>();
  impl->install(GpioLines::adopt(std::move(fds)));
  impl->reconnect_interval_ns = std::max<std::int64_t>(reconnect_interval_ns, 1'000'000);
  if (reopen)
    impl->reopen = [f = std::move(reopen)]() -> std::unique_ptr<GpioLines> {
      std::vector<int> got = f();
      if (got.empty()) return nullptr;
      return GpioLines::adopt(std::move(got));
    };
  impl->start_link_thread();
  return std::make_unique<GpiodTransport>(std::move(impl));
}

namespace {

Result<std::unique_ptr<GpioLines>> request_lines(const GpioOptions& options) {
  const std::string where = fmt::format("GPIO chip '{}'", options.chip);
  auto sys_fail = [&](const std::string& what) {
    const int err = errno;
    return fail(ErrorKind::io, fmt::format("{}: {}: {} ({})", where, what, detail::errno_name(err),
                                           std::strerror(err)));
  };
  auto lines = std::make_unique<GpioLines>();
  errno = 0;
  lines->chip.reset(gpiod_chip_open_lookup(options.chip.c_str()));
  if (!lines->chip) {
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
      line = gpiod_chip_find_line(lines->chip.get(), spec.name.c_str());
    } else if (spec.offset >= 0) {
      line_name = fmt::format("line {}", spec.offset);
      errno = 0;
      line = gpiod_chip_get_line(lines->chip.get(), static_cast<unsigned>(spec.offset));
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
    lines->pfds.push_back(pollfd{fd, POLLIN, 0});
  }
  return lines;
}

}  // namespace

Result<std::unique_ptr<GpiodTransport>> open_gpio(const GpioOptions& options) {
  const std::string where = fmt::format("GPIO chip '{}'", options.chip);
  if (options.chip.empty()) return fail(ErrorKind::invalid, "GPIO: no chip given");
  if (options.lines.empty() || options.lines.size() > GPIOD_LINE_BULK_MAX_LINES)
    return fail(ErrorKind::invalid,
                fmt::format("{}: request 1..{} lines (got {})", where, GPIOD_LINE_BULK_MAX_LINES, options.lines.size()));
  if (options.reconnect_interval_ns <= 0)
    return fail(ErrorKind::invalid, where + ": reconnect_interval_ns must be positive");
  auto lines = request_lines(options);
  if (!lines) return std::unexpected(lines.error());
  auto impl = std::make_unique<GpiodTransport::Impl>();
  impl->install(std::move(*lines));
  impl->reconnect_interval_ns = options.reconnect_interval_ns;
  impl->reopen = [options]() -> std::unique_ptr<GpioLines> {
    auto l = request_lines(options);
    return l ? std::move(*l) : nullptr;
  };
  impl->start_link_thread();
  return std::make_unique<GpiodTransport>(std::move(impl));
}

}  // namespace osteon
