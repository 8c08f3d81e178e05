#include "osteon/drivers/socketcan.hpp"

#include "clock.hpp"

#include "osteon/rt_core/spsc_ring.hpp"

#include <fmt/format.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#ifndef CAN_ERR_CRTL_ACTIVE
#define CAN_ERR_CRTL_ACTIVE 0x40
#endif

namespace osteon {
namespace {

constexpr std::size_t kBatch = 32;
// Frames the real-time thread may post between two link-thread passes (CiA 406: one NMT command
// per node and event; a mannequin has a few dozen nodes at most).
constexpr std::size_t kOutbox = 64;
constexpr std::int64_t kOffsetRefreshNs = 1'000'000'000;
// One frame's control data: the SO_TIMESTAMPNS timespec and the SO_RXQ_OVFL counter.
constexpr std::size_t kControlBytes = CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t));

}  // namespace

struct SocketCanTransport::Impl {
  int fd = -1;
  SocketCanOptions options;
  ifreq ifr{};  // the interface name, pre-filled for the SIOCGIF* checks while down
  std::vector<can_filter> filters;  // kept for a rebind after ENODEV
  std::atomic<bool> needs_rebind{false};  // receive() -> link thread
  SpscRing<CanFrame> outbox{kOutbox};     // post() (the real-time thread) -> link thread, which sends

  // The link thread: while the link is down, looks at the interface and rebinds (never the cycle).
  std::mutex link_mutex;
  std::condition_variable link_wake;
  bool link_stop = false;
  std::thread link_thread;

  std::atomic<LinkState> state{LinkState::up};
  AtomicLinkCounters counters;

  std::int64_t rt_to_mono_ns = 0;  // add to a CLOCK_REALTIME stamp to get CLOCK_MONOTONIC
  std::int64_t offset_sampled_ns = 0;
  std::uint32_t last_overflow = 0;

  // recvmmsg buffers, built once.
  std::array<canfd_frame, kBatch> frames{};
  std::array<iovec, kBatch> iov{};
  alignas(cmsghdr) std::array<std::array<unsigned char, kControlBytes>, kBatch> control{};
  std::array<mmsghdr, kBatch> msgs{};

  Impl() {
    for (std::size_t i = 0; i < kBatch; ++i) {
      iov[i].iov_base = &frames[i];
      iov[i].iov_len = sizeof(canfd_frame);
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_control = control[i].data();
      msgs[i].msg_hdr.msg_controllen = kControlBytes;
    }
    sample_offset(detail::monotonic_ns());
  }
  ~Impl() {
    stop_link_thread();
    if (fd >= 0) ::close(fd);
  }
  void start_link_thread() {
    link_thread = std::thread([this] { link_loop(); });
  }
  void stop_link_thread() noexcept {
    if (!link_thread.joinable()) return;
    {
      std::lock_guard lk(link_mutex);
      link_stop = true;
    }
    link_wake.notify_all();
    link_thread.join();
  }
  // Sleeps in steps of at most 10 ms (stop is seen at once through the condition variable); each
  // step sends what the real-time thread posted (so a posted frame leaves within one step); while
  // the link is down, checks the interface every recheck interval, the first time at once.
  void link_loop() {
    const auto step = std::chrono::nanoseconds(std::min<std::int64_t>(options.recheck_interval_ns, 10'000'000));
    std::unique_lock lk(link_mutex);
    bool was_down = false;
    std::int64_t next_check = 0;
    while (!link_stop) {
      lk.unlock();
      drain_outbox();
      lk.lock();
      const std::int64_t now = detail::monotonic_ns();
      const bool down = state.load(std::memory_order_relaxed) == LinkState::down;
      if (down && !was_down) next_check = now;
      was_down = down;
      if (down && now >= next_check) {
        next_check = now + options.recheck_interval_ns;
        lk.unlock();
        check_interface();
        lk.lock();
        continue;
      }
      link_wake.wait_for(lk, step, [this] { return link_stop; });
    }
  }

  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void sample_offset(std::int64_t mono_now) noexcept {
    const std::int64_t rt = detail::realtime_ns();
    const std::int64_t mono = detail::monotonic_ns();
    rt_to_mono_ns = mono - rt;
    offset_sampled_ns = mono_now;
  }

  void set_state(LinkState s) noexcept { state.store(s, std::memory_order_relaxed); }

  void link_lost() noexcept { set_state(LinkState::down); }  // the link thread takes it from here

  void link_back() noexcept {
    // Either thread may see the link back (a frame, or IFF_UP): one reconnect is counted.
    LinkState expected = LinkState::down;
    if (state.compare_exchange_strong(expected, LinkState::up, std::memory_order_relaxed) ||
        (expected == LinkState::bus_off &&
         state.compare_exchange_strong(expected, LinkState::up, std::memory_order_relaxed)))
      AtomicLinkCounters::add(counters.reconnects);
  }

  // Link thread, while down: look at the interface (ioctl) and, after ENODEV, rebind.
  void check_interface() noexcept {
    ifreq r = ifr;
    if (::ioctl(fd, SIOCGIFINDEX, &r) != 0) return;  // still gone
    if (needs_rebind.load(std::memory_order_relaxed)) {
      // The kernel dropped our filters with the old device: set them again, then bind.
      if (!filters.empty() &&
          ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                       static_cast<socklen_t>(filters.size() * sizeof(can_filter))) != 0)
        return;
      sockaddr_can addr{};
      addr.can_family = AF_CAN;
      addr.can_ifindex = r.ifr_ifindex;
      if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) return;
      needs_rebind.store(false, std::memory_order_relaxed);
    }
    r = ifr;
    if (::ioctl(fd, SIOCGIFFLAGS, &r) == 0 && (r.ifr_flags & IFF_UP) != 0) link_back();
  }

  void on_error_frame(const canfd_frame& f) noexcept {
    AtomicLinkCounters::add(counters.errors);
    const canid_t cls = f.can_id & CAN_ERR_MASK;
    if ((cls & CAN_ERR_BUSOFF) != 0) {
      set_state(LinkState::bus_off);
      return;
    }
    if ((cls & CAN_ERR_RESTARTED) != 0) {
      set_state(LinkState::up);
      AtomicLinkCounters::add(counters.reconnects);
      return;
    }
    if ((cls & CAN_ERR_CRTL) != 0 && f.len >= 2) {
      const std::uint8_t c = f.data[1];
      if ((c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0)
        set_state(LinkState::error_passive);
      else if ((c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0)
        set_state(LinkState::error_warning);
      else if ((c & CAN_ERR_CRTL_ACTIVE) != 0)
        set_state(LinkState::up);
    }
  }

  // Control messages of one datagram: kernel timestamp (CLOCK_REALTIME) and drop counter.
  std::int64_t read_control(msghdr& h, std::int64_t now) noexcept {
    std::int64_t t = now;
    for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
        t = detail::timespec_ns(ts) + rt_to_mono_ns;
      } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t))) {
        std::uint32_t ovfl = 0;
        std::memcpy(&ovfl, CMSG_DATA(c), sizeof(ovfl));
        // The kernel's counter is cumulative per socket and wraps at 2^32.
        const std::uint32_t delta = ovfl - last_overflow;
        last_overflow = ovfl;
        if (delta != 0) AtomicLinkCounters::add(counters.dropped, delta);
      }
    }
    return t;
  }

  std::size_t receive(std::span<CanFrame> out) noexcept {
    const std::int64_t now = detail::monotonic_ns();
    if (now - offset_sampled_ns >= kOffsetRefreshNs) sample_offset(now);
    std::size_t n = 0;
    const std::size_t max_errors = std::max<std::uint32_t>(options.max_error_frames, 1);
    std::size_t errors = 0;  // error frames and malformed datagrams handled in this call
    while (n < out.size() && errors < max_errors) {
      const std::size_t want = std::min({kBatch, out.size() - n, max_errors - errors});
      for (std::size_t i = 0; i < want; ++i) {
        msgs[i].msg_hdr.msg_controllen = kControlBytes;
        msgs[i].msg_hdr.msg_flags = 0;
        msgs[i].msg_len = 0;
      }
      const int got = ::recvmmsg(fd, msgs.data(), static_cast<unsigned>(want), MSG_DONTWAIT, nullptr);
      if (got < 0) {
        const int err = errno;
        if (err == EAGAIN || err == EWOULDBLOCK || err == EINTR) break;
        AtomicLinkCounters::add(counters.errors);
        if (err == ENETDOWN) {
          link_lost();
        } else if (err == ENODEV) {
          needs_rebind.store(true, std::memory_order_relaxed);
          link_lost();
        }
        break;
      }
      const auto count = static_cast<std::size_t>(got);
      for (std::size_t i = 0; i < count; ++i) {
        msghdr& h = msgs[i].msg_hdr;
        const unsigned bytes = msgs[i].msg_len;
        const bool classic = bytes == CAN_MTU;
        if ((!classic && bytes != CANFD_MTU) || (h.msg_flags & MSG_TRUNC) != 0) {
          AtomicLinkCounters::add(counters.errors);  // not a CAN frame: never parsed
          ++errors;
          continue;
        }
        const std::int64_t t = read_control(h, now);
        const canfd_frame& f = frames[i];
        if ((f.can_id & CAN_ERR_FLAG) != 0) {
          on_error_frame(f);
          ++errors;
          continue;
        }
        const LinkState s = state.load(std::memory_order_relaxed);
        if (s == LinkState::down || s == LinkState::bus_off) link_back();
        CanFrame& o = out[n++];
        o.id = f.can_id;
        o.len = std::min<std::uint8_t>(f.len, classic ? CAN_MAX_DLEN : CANFD_MAX_DLEN);
        o.flags = classic ? std::uint8_t{0}
                          : static_cast<std::uint8_t>(kCanFd | ((f.flags & CANFD_BRS) != 0 ? kCanFdBrs : 0) |
                                                      ((f.flags & CANFD_ESI) != 0 ? kCanFdEsi : 0));
        std::memcpy(o.data, f.data, o.len);
        std::memset(o.data + o.len, 0, sizeof(o.data) - o.len);
        o.t_ns = t;
      }
      if (count < want) break;
    }
    if (n == out.size() && n > 0) AtomicLinkCounters::add(counters.budget_stops);
    if (errors >= max_errors) AtomicLinkCounters::add(counters.error_budget_stops);
    AtomicLinkCounters::add(counters.received, n);
    return n;
  }

  // Link thread: sends the posted frames (a refused one is counted, not retried: a CiA 406 NMT
  // command is posted again on the node's next state change).
  void drain_outbox() noexcept {
    for (std::size_t i = 0; i < kOutbox; ++i) {
      const CanFrame* f = outbox.front();
      if (f == nullptr) break;
      const CanFrame frame = *f;
      outbox.pop();
      if (!send(frame)) AtomicLinkCounters::add(counters.send_failed);
    }
  }
  bool post(const CanFrame& frame) noexcept {
    if (outbox.push(frame)) return true;
    AtomicLinkCounters::add(counters.send_failed);
    return false;
  }

  bool send(const CanFrame& frame) noexcept {
    canfd_frame f{};
    f.can_id = frame.id;
    const bool as_fd = options.fd && (frame.flags & kCanFd) != 0;
    const std::uint8_t max_len = as_fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
    if (frame.len > max_len) return false;
    f.len = frame.len;
    if (as_fd) {
      f.flags = static_cast<std::uint8_t>(((frame.flags & kCanFdBrs) != 0 ? CANFD_BRS : 0) |
                                          ((frame.flags & kCanFdEsi) != 0 ? CANFD_ESI : 0));
    }
    std::memcpy(f.data, frame.data, frame.len);
    const std::size_t mtu = as_fd ? CANFD_MTU : CAN_MTU;
    const ssize_t w = ::send(fd, &f, mtu, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (w == static_cast<ssize_t>(mtu)) {
      AtomicLinkCounters::add(counters.sent);
      return true;
    }
    if (w < 0 && errno == ENETDOWN) link_lost();
    return false;
  }
};

SocketCanTransport::SocketCanTransport(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
SocketCanTransport::~SocketCanTransport() = default;

std::size_t SocketCanTransport::receive(std::span<CanFrame> out) noexcept { return impl_->receive(out); }
bool SocketCanTransport::send(const CanFrame& frame) noexcept { return impl_->send(frame); }
bool SocketCanTransport::post(const CanFrame& frame) noexcept { return impl_->post(frame); }
LinkState SocketCanTransport::state() const noexcept { return impl_->state.load(std::memory_order_relaxed); }
LinkCounters SocketCanTransport::counters() const noexcept { return impl_->counters.snapshot(); }
const std::string& SocketCanTransport::interface_name() const noexcept { return impl_->options.interface; }
int SocketCanTransport::native_handle() const noexcept { return impl_->fd; }

std::unique_ptr<SocketCanTransport> SocketCanTransport::adopt(int fd, const SocketCanOptions& options) {
  auto impl = std::make_unique<SocketCanTransport::Impl>();
  impl->fd = fd;
  impl->options = options;
  std::strncpy(impl->ifr.ifr_name, options.interface.c_str(), IFNAMSIZ - 1);
  impl->start_link_thread();
  return std::make_unique<SocketCanTransport>(std::move(impl));
}

Result<std::unique_ptr<SocketCanTransport>> open_socketcan(const SocketCanOptions& options) {
  const std::string where = fmt::format("SocketCAN '{}'", options.interface);
  if (options.interface.empty() || options.interface.size() >= IFNAMSIZ)
    return fail(ErrorKind::invalid, fmt::format("{}: interface name must have 1..{} characters", where,
                                                IFNAMSIZ - 1));
  if (options.recheck_interval_ns <= 0)
    return fail(ErrorKind::invalid, where + ": recheck_interval_ns must be positive");
  auto impl = std::make_unique<SocketCanTransport::Impl>();
  impl->options = options;
  std::strncpy(impl->ifr.ifr_name, options.interface.c_str(), IFNAMSIZ - 1);

  impl->fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (impl->fd < 0) {
    const int err = errno;
    if (err == EAFNOSUPPORT)
      return fail(ErrorKind::io, where + ": socket(PF_CAN, SOCK_RAW, CAN_RAW): EAFNOSUPPORT (no CAN "
                                         "support in this kernel: load the can and can-raw modules)");
    if (err == EPROTONOSUPPORT)
      return fail(ErrorKind::io, where + ": socket(PF_CAN, SOCK_RAW, CAN_RAW): EPROTONOSUPPORT (no "
                                         "raw CAN protocol: load the can-raw module)");
    return fail(ErrorKind::io, fmt::format("{}: socket(PF_CAN, SOCK_RAW, CAN_RAW): {} ({})", where,
                                           detail::errno_name(err), std::strerror(err)));
  }
  const int fd = impl->fd;
  auto sys_fail = [&](const char* what) {
    const int err = errno;
    return fail(ErrorKind::io, fmt::format("{}: {}: {} ({})", where, what, detail::errno_name(err),
                                           std::strerror(err)));
  };

  ifreq r = impl->ifr;
  if (::ioctl(fd, SIOCGIFINDEX, &r) != 0) {
    if (errno == ENODEV) return fail(ErrorKind::io, where + ": no such network interface");
    return sys_fail("SIOCGIFINDEX");
  }
  const int ifindex = r.ifr_ifindex;

  for (const CanFilter& f : options.filters) impl->filters.push_back(can_filter{f.id, f.mask});
  if (!impl->filters.empty() &&
      ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, impl->filters.data(),
                   static_cast<socklen_t>(impl->filters.size() * sizeof(can_filter))) != 0)
    return sys_fail("setsockopt(CAN_RAW_FILTER)");
  const can_err_mask_t err_mask = options.error_mask & CAN_ERR_MASK;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) != 0)
    return sys_fail("setsockopt(CAN_RAW_ERR_FILTER)");
  if (options.fd) {
    const int on = 1;
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) != 0)
      return sys_fail("setsockopt(CAN_RAW_FD_FRAMES) (kernel without CAN FD?)");
  }
  const int on = 1;
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) != 0)
    return sys_fail("setsockopt(SO_TIMESTAMPNS)");
  if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) != 0)
    return sys_fail("setsockopt(SO_RXQ_OVFL)");
  if (options.receive_buffer_bytes > 0 &&
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &options.receive_buffer_bytes, sizeof(int)) != 0)
    return sys_fail("setsockopt(SO_RCVBUF)");

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) return sys_fail("bind");

  r = impl->ifr;
  if (::ioctl(fd, SIOCGIFFLAGS, &r) == 0 && (r.ifr_flags & IFF_UP) == 0) impl->set_state(LinkState::down);
  impl->start_link_thread();
  return std::make_unique<SocketCanTransport>(std::move(impl));
}

}  // namespace osteon
