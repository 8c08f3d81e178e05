// The real-time thread's system calls, proved (README, "The real-time thread's system calls"):
// a seccomp filter installed on the loop's own thread only (Pipeline::on_loop_thread: after its
// set-up, before its first cycle) allows the documented set and traps every other call, while the
// library's pipeline runs in real time through faults: link down and up, unplug and replug, a lost
// GPIO chip, storms, SIGHUP reloads, with every output. Once over the mock transports of
// hil_mocks, once over the real drivers' receive paths (SocketCAN recvmmsg, hidapi-style read,
// libgpiod's poll + read) on kernel queues (socketpairs, pipes) that the test floods, unplugs and
// replugs. Skips under an emulator (qemu-user cannot install seccomp filters).
#include "simulated_pipeline.hpp"

#include "../support/seccomp_filter.hpp"

#include <osteon/drivers/gpio.hpp>
#include <osteon/drivers/hid.hpp>
#include <osteon/drivers/socketcan.hpp>
#include <osteon/firmware_bridge/cia406.hpp>
#include <osteon/rt_core/clock.hpp>

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/gpio.h>
#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <csignal>
#include <cstdlib>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

namespace {
using osteon::LinkState;
using osteon::test::Layout;
using osteon::test::SimulatedPipeline;
using namespace std::chrono_literals;
namespace sc = osteon::test;

// SIGHUP as `osteon run` gets it: sent to the process; the handler notes where it ran.
std::atomic<bool> g_hup{false};
std::atomic<int> g_hup_on_rt{0};
std::atomic<pthread_t> g_rt_thread{};
std::atomic<bool> g_rt_known{false};
extern "C" void on_hup(int) {
  g_hup.store(true);
  if (g_rt_known.load() && pthread_equal(pthread_self(), g_rt_thread.load()) != 0) g_hup_on_rt.fetch_add(1);
}

struct Filtered {
  std::atomic<bool> installed{false};
  std::atomic<std::size_t> traps_at_stop{~std::size_t{0}};
  void attach(osteon::Pipeline& p) {
    sc::reset_trapped();
    ASSERT_TRUE(p.on_loop_thread(
        [this] {
          g_rt_thread.store(pthread_self());
          g_rt_known.store(true);
          installed.store(sc::install_realtime_filter());
        },
        [this] { traps_at_stop.store(sc::trapped_count()); }));
  }
};

std::filesystem::path calibration_file() {
  const auto p = std::filesystem::temp_directory_path() / ("osteon-seccomp-" + std::to_string(::getpid()) + ".toml");
  osteon::CalibrationSet set;
  set.entries.push_back({"knee_l", 2048.0});
  EXPECT_TRUE(osteon::save_calibration(set, p));
  return p;
}

// Sends SIGHUP to the process and does what `osteon run`'s main thread does with it.
void sighup(osteon::Pipeline& p) {
  g_hup.store(false);
  ASSERT_EQ(::kill(::getpid(), SIGHUP), 0);
  for (int i = 0; i < 1000 && !g_hup.load(); ++i) std::this_thread::sleep_for(1ms);
  ASSERT_TRUE(g_hup.load());
  ASSERT_TRUE(p.reload_calibration());
}

osteon::LoopOptions loop_options() {
  osteon::LoopOptions lo;
  lo.rate_hz = 1000;
  lo.priority = 0;  // no SCHED_FIFO on a shared machine
  lo.lock_memory = false;
  return lo;
}

TEST(SeccompRealtimeThread, ThePipelineOverMockTransportsMakesOnlyTheAllowedCallsThroughFaults) {
  if (const auto why = sc::seccomp_unavailable(); !why.empty()) GTEST_SKIP() << why;
  std::signal(SIGHUP, on_hup);
  SimulatedPipeline b(Layout::mixed_gpio);
  osteon::Pipeline& p = b.pipeline();
  const auto cal = calibration_file();
  p.mannequin().calibration_file = cal;
  const auto poses = std::filesystem::temp_directory_path() / ("osteon-seccomp-" + std::to_string(::getpid()) + ".poses");
  osteon::OutputFlags outs;
  outs.poses = poses.string();
  outs.udp = "127.0.0.1:9";  // discard port on this machine only
  outs.shm = "osteon-seccomp-" + std::to_string(::getpid());
  ASSERT_TRUE(p.add_outputs(outs));
  Filtered f;
  f.attach(p);
  ASSERT_TRUE(p.start(loop_options()));
  std::this_thread::sleep_for(150ms);
  b.bus().interface_down();  // link down and up
  std::this_thread::sleep_for(60ms);
  b.bus().interface_up();
  b.hid().unplug();  // unplug and replug
  std::this_thread::sleep_for(60ms);
  b.hid().replug();
  b.lines().link().set_state(LinkState::down);  // a lost GPIO chip, back
  std::this_thread::sleep_for(60ms);
  b.lines().link().set_state(LinkState::up);
  b.bus().bus_off();
  std::this_thread::sleep_for(30ms);
  b.bus().restart();
  for (int i = 0; i < 3; ++i) sighup(p);  // SIGHUP reloads
  b.bus().link().duplicate_next(20'000);   // a storm of duplicates
  b.hid().link().corrupt_next(500, 9);     // and of corrupted reports
  std::this_thread::sleep_for(200ms);
  p.stop();
  std::filesystem::remove(cal);
  std::filesystem::remove(poses);
  EXPECT_TRUE(f.installed.load()) << "the filter was not installed on the loop's thread";
  EXPECT_EQ(f.traps_at_stop.load(), 0u) << "the real-time thread made calls outside the allow-list: "
                                        << sc::describe_trapped();
  EXPECT_EQ(sc::trapped_count(), 0u) << "the loop thread's end (after the last cycle) made calls outside the allow-list: "
                                     << sc::describe_trapped();
  EXPECT_EQ(g_hup_on_rt.load(), 0) << "a signal handler ran on the real-time thread";
  EXPECT_GT(p.stats().cycles.load(), 300u);
  EXPECT_GT(p.stats().readings.load(), 1000u);
  EXPECT_GE(b.hid().counters().reconnects, 1u);
  EXPECT_GE(b.bus().counters().reconnects, 2u);
}

// ---- the real drivers' receive paths on kernel queues ----

struct HidPair {
  std::mutex mutex;
  int peer = -1;  // the test's end of the current "device"
  int opens = 0;
};

class KernelQueues final : public osteon::TransportFactory {
 public:
  int can_peer = -1;  // the last CAN transport's peer
  std::vector<int> can_peers;  // every CAN transport's, in the config's order
  HidPair hid_pair;
  std::mutex gpio_mutex;
  std::vector<int> gpio_writes;
  std::size_t gpio_lines = 0;
  int gpio_opens = 0;

  ~KernelQueues() override {
    for (int fd : can_peers) ::close(fd);
    std::lock_guard lk(hid_pair.mutex);
    if (hid_pair.peer >= 0) ::close(hid_pair.peer);
    for (int fd : gpio_writes) ::close(fd);
  }
  osteon::Result<std::unique_ptr<osteon::CanTransport>> can(std::size_t, const osteon::SocketCanOptions& o) override {
    int fds[2];
    if (::socketpair(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, fds) != 0)
      return osteon::fail(osteon::ErrorKind::io, "socketpair");
    can_peer = fds[1];
    can_peers.push_back(fds[1]);
    return std::unique_ptr<osteon::CanTransport>(osteon::SocketCanTransport::adopt(fds[0], o));
  }
  osteon::Result<std::unique_ptr<osteon::HidTransport>> hid(std::size_t, const osteon::HidOptions& o) override {
    osteon::HidBackend be;
    be.open = [this](std::string& why) -> void* {
      int fds[2];
      if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, fds) != 0) {
        why = "socketpair";
        return nullptr;
      }
      std::lock_guard lk(hid_pair.mutex);
      if (hid_pair.peer >= 0) ::close(hid_pair.peer);
      hid_pair.peer = fds[1];
      ++hid_pair.opens;
      return new int(fds[0]);
    };
    // As hidraw: a report, or none pending, or the device gone (the peer closed: EOF).
    be.read = [](void* d, std::uint8_t* buf, std::size_t len) noexcept -> int {
      const ssize_t n = ::read(*static_cast<int*>(d), buf, len);
      if (n > 0) return static_cast<int>(n);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return 0;
      return -1;
    };
    be.close = [](void* d) noexcept {
      ::close(*static_cast<int*>(d));
      delete static_cast<int*>(d);
    };
    osteon::HidOptions ho = o;
    ho.backoff_min_ns = 5'000'000;
    auto t = osteon::open_hid(ho, std::move(be));
    if (!t) return std::unexpected(t.error());
    return std::unique_ptr<osteon::HidTransport>(std::move(*t));
  }
  std::vector<int> open_lines() {
    std::vector<int> reads, writes;
    for (std::size_t i = 0; i < gpio_lines; ++i) {
      int fds[2];
      if (::pipe(fds) != 0) break;
      reads.push_back(fds[0]);
      writes.push_back(fds[1]);
    }
    std::lock_guard lk(gpio_mutex);
    for (int fd : gpio_writes) ::close(fd);
    gpio_writes = writes;
    ++gpio_opens;
    return reads;
  }
  osteon::Result<std::unique_ptr<osteon::GpioTransport>> gpio(std::size_t, const osteon::GpioOptions& o) override {
    gpio_lines = o.lines.size();
    auto t = osteon::GpiodTransport::adopt_event_fds(open_lines(), [this] { return open_lines(); }, 5'000'000);
    return std::unique_ptr<osteon::GpioTransport>(std::move(t));
  }
  // The test's side: floods (non-blocking: a full queue refuses, as a real bus's would drop).
  std::size_t can_storm(std::size_t n, std::uint32_t seed) const {
    std::size_t sent = 0;
    for (std::size_t i = 0; i < n; ++i) {
      canfd_frame f{};
      f.can_id = (i % 3 == 0) ? (CAN_ERR_FLAG | 0x004U) : 0x7F0U;
      f.len = (i % 3 == 0) ? 8 : 64;
      f.data[1] = static_cast<std::uint8_t>(seed + i);
      const std::size_t size = (i % 3 == 0) ? CAN_MTU : CANFD_MTU;
      if (::send(can_peer, &f, size, MSG_DONTWAIT) == static_cast<ssize_t>(size)) ++sent;
    }
    return sent;
  }
  std::size_t hid_flood(std::size_t n) {
    std::lock_guard lk(hid_pair.mutex);
    std::size_t sent = 0;
    std::array<std::uint8_t, 59> r{};
    r[0] = 0xEE;
    for (std::size_t i = 0; i < n && hid_pair.peer >= 0; ++i)
      if (::send(hid_pair.peer, r.data(), r.size(), MSG_DONTWAIT) == static_cast<ssize_t>(r.size())) ++sent;
    return sent;
  }
  void hid_unplug() {
    std::lock_guard lk(hid_pair.mutex);
    if (hid_pair.peer >= 0) ::close(std::exchange(hid_pair.peer, -1));
  }
  std::size_t gpio_burst(std::size_t n) {
    std::lock_guard lk(gpio_mutex);
    std::size_t sent = 0;
    const auto now = static_cast<std::uint64_t>(osteon::monotonic_ns());
    for (std::size_t i = 0; i < n && !gpio_writes.empty(); ++i) {
      gpioevent_data e{};
      e.timestamp = now + i;
      e.id = i % 2 == 0 ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
      if (::write(gpio_writes[i % gpio_writes.size()], &e, sizeof(e)) == static_cast<ssize_t>(sizeof(e))) ++sent;
    }
    return sent;
  }
  void gpio_unplug() {
    std::lock_guard lk(gpio_mutex);
    for (int fd : gpio_writes) ::close(fd);
    gpio_writes.clear();
  }
};

// A config of the source tree, its transports on the kernel queues of q.
osteon::Result<std::unique_ptr<osteon::Pipeline>> parse_over(const char* rel, KernelQueues& q) {
  const auto path = std::filesystem::path(OSTEON_SOURCE_DIR) / rel;
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return osteon::Pipeline::parse(text.str(), path.string(), path.parent_path(), &q);
}

TEST(SeccompRealtimeThread, TheRealDriversReceivePathsMakeOnlyTheAllowedCallsThroughStormsAndUnplugs) {
  if (const auto why = sc::seccomp_unavailable(); !why.empty()) GTEST_SKIP() << why;
  std::signal(SIGHUP, on_hup);
  KernelQueues q;
  auto pl = parse_over("tests/data/mannequins/mixed-gpio.toml", q);
  ASSERT_TRUE(pl) << pl.error().message;
  osteon::Pipeline& p = **pl;
  const auto cal = calibration_file();
  p.mannequin().calibration_file = cal;
  Filtered f;
  f.attach(p);
  ASSERT_TRUE(p.start(loop_options()));
  std::size_t can_sent = 0, hid_sent = 0, edges = 0;
  for (int round = 0; round < 8; ++round) {
    can_sent += q.can_storm(2000, static_cast<std::uint32_t>(round));
    hid_sent += q.hid_flood(200);
    edges += q.gpio_burst(1250);  // 10,000 edges over the run
    std::this_thread::sleep_for(25ms);
    if (round == 2) q.hid_unplug();   // hidraw gone: read fails, the reconnect thread reopens
    if (round == 4) q.gpio_unplug();  // the chip gone: POLLHUP, the link thread reopens
    if (round == 5) sighup(p);
  }
  std::this_thread::sleep_for(100ms);
  p.stop();
  std::filesystem::remove(cal);
  EXPECT_TRUE(f.installed.load());
  EXPECT_EQ(f.traps_at_stop.load(), 0u) << "the real-time thread made calls outside the allow-list: "
                                        << sc::describe_trapped();
  EXPECT_EQ(sc::trapped_count(), 0u) << "the loop thread's end (after the last cycle) made calls outside the allow-list: "
                                     << sc::describe_trapped();
  EXPECT_EQ(g_hup_on_rt.load(), 0);
  const auto& src = p.mannequin().sources;
  EXPECT_GT(can_sent, 1000u);
  EXPECT_GT(hid_sent, 100u);
  EXPECT_GT(edges, 1000u);
  EXPECT_GT(src[0]->counters().errors, 300u);   // the error frames were read (and counted)
  EXPECT_GT(src[0]->counters().received, 600u);  // and the foreign frames
  EXPECT_GE(src[1]->counters().reconnects, 1u);  // HID replugged
  EXPECT_GE(src[2]->counters().reconnects, 1u);  // GPIO chip reopened
  EXPECT_GT(src[2]->counters().received, 1000u);
  EXPECT_EQ(src[2]->state(), LinkState::up);
}

// CiA 406: the NMT "start remote node" commands (when the bus comes up, and when a node reboots)
// are posted by the cycle and sent by the SocketCAN link thread: with the filter on the loop's
// thread (which allows no send), they still reach the bus, and nothing is trapped.
std::vector<std::array<std::uint8_t, 2>> nmt_commands_from(int peer, std::size_t want, std::chrono::milliseconds limit) {
  std::vector<std::array<std::uint8_t, 2>> got;
  const auto end = std::chrono::steady_clock::now() + limit;
  while (got.size() < want && std::chrono::steady_clock::now() < end) {
    can_frame f{};
    const ssize_t n = ::recv(peer, &f, sizeof(f), MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(CAN_MTU)) {
      if (f.can_id == 0x000 && f.len == 2) got.push_back({f.data[0], f.data[1]});
      continue;
    }
    std::this_thread::sleep_for(2ms);
  }
  return got;
}

TEST(SeccompRealtimeThread, CiA406NmtCommandsLeaveThroughTheLinkThreadNotTheCycle) {
  if (const auto why = sc::seccomp_unavailable(); !why.empty()) GTEST_SKIP() << why;
  KernelQueues q;
  auto pl = parse_over("examples/cia406-mannequin.toml", q);
  ASSERT_TRUE(pl) << pl.error().message;
  osteon::Pipeline& p = **pl;
  const auto cal = calibration_file();
  p.mannequin().calibration_file = cal;
  Filtered f;
  f.attach(p);
  ASSERT_TRUE(p.start(loop_options()));
  ASSERT_EQ(q.can_peers.size(), 2u);  // can0 (reference protocol), can1 (the CiA 406 nodes 5 and 6)
  const int bus = q.can_peers[1];
  // The bus is up at the first cycle: one start command per node.
  const auto at_start = nmt_commands_from(bus, 2, 3000ms);
  // Node 5 reboots: its boot-up heartbeat (0x705, state 0x00) makes the cycle post a start for it.
  can_frame boot{};
  boot.can_id = 0x705;
  boot.len = 1;
  boot.data[0] = 0x00;
  ASSERT_EQ(::send(bus, &boot, CAN_MTU, MSG_DONTWAIT), static_cast<ssize_t>(CAN_MTU));
  const auto after_boot = nmt_commands_from(bus, 1, 3000ms);
  const auto stats = p.mannequin().sources[1]->stats_json();
  p.stop();
  std::filesystem::remove(cal);
  EXPECT_TRUE(f.installed.load());
  EXPECT_EQ(f.traps_at_stop.load(), 0u) << "the real-time thread made calls outside the allow-list: "
                                        << sc::describe_trapped();
  EXPECT_EQ(sc::trapped_count(), 0u) << "the loop thread's end (after the last cycle) made calls outside the allow-list: "
                                     << sc::describe_trapped();
  ASSERT_EQ(at_start.size(), 2u) << "no NMT start reached the bus when it came up";
  EXPECT_EQ(at_start[0], (std::array<std::uint8_t, 2>{osteon::kNmtStart, 5}));
  EXPECT_EQ(at_start[1], (std::array<std::uint8_t, 2>{osteon::kNmtStart, 6}));
  ASSERT_EQ(after_boot.size(), 1u) << "no NMT start for the rebooted node";
  EXPECT_EQ(after_boot[0], (std::array<std::uint8_t, 2>{osteon::kNmtStart, 5}));
  EXPECT_GE(p.mannequin().sources[1]->counters().sent, 3u);
  EXPECT_EQ(p.mannequin().sources[1]->counters().send_failed, 0u);
  EXPECT_NE(stats.find("\"sent\":"), std::string::npos) << stats;
}

// clock_nanosleep failing with something other than EINTR (a filter on the loop's thread makes
// every sleep return EINVAL without sleeping): each failure is counted in sleep_errors, the
// schedule re-anchors on the clock (so no overrun storm follows), and the loop goes on cycling.
TEST(SeccompClockFault, AFailingClockNanosleepIsCountedReAnchoredAndTheLoopGoesOn) {
  if (const auto why = sc::seccomp_unavailable(); !why.empty()) GTEST_SKIP() << why;
  SimulatedPipeline b(Layout::can);
  osteon::Pipeline& p = b.pipeline();
  std::atomic<bool> installed{false};
  ASSERT_TRUE(p.on_loop_thread([&] { installed.store(sc::install_failing_sleep_filter(EINVAL)); }));
  constexpr std::uint64_t kCycles = 300;
  ASSERT_TRUE(p.start(loop_options(), kCycles));
  ASSERT_TRUE(p.wait(10'000));
  p.stop();
  ASSERT_TRUE(installed.load());
  EXPECT_EQ(p.stats().cycles.load(), kCycles);
  EXPECT_EQ(p.stats().sleep_errors.load(), kCycles) << "a failed sleep was not counted";
  EXPECT_LE(p.stats().overruns.load(), 5u) << "an overrun storm after the failed sleeps";
  // Re-anchored: each wake-up is measured from the clock after the failure (a latency of a few
  // nanoseconds). Without it the schedule runs ahead of the clock, every latency is negative and
  // all land in the histogram's first bucket.
  EXPECT_LT(p.stats().latency.buckets[0].load(), kCycles) << "the schedule was not re-anchored after the failed sleeps";
  EXPECT_GT(p.stats().readings.load(), 0u);
}

// LoopOptions::seccomp ([loop] seccomp, --seccomp-rt): the loop installs the library's filter on
// its own thread. A sink that makes one stray system call on the loop's thread (as a driver bug
// would) is refused and reported in trap mode, and kills the process in kill mode.
struct StraySyscallSink final : osteon::PoseSink {
  std::atomic<int> published{0};
  void publish(const osteon::CycleSnapshot& /*snapshot*/) noexcept override {
    if (published.fetch_add(1) == 10) (void)::syscall(SYS_getppid);  // once, on the loop's thread
  }
};

TEST(SeccompLoopOption, TrapModeIsInstalledByTheLoopAndReportsTheStrayCall) {
  if (const auto why = sc::seccomp_unavailable(); !why.empty()) GTEST_SKIP() << why;
  SimulatedPipeline b(Layout::can);
  osteon::Pipeline& p = b.pipeline();
  StraySyscallSink stray;
  ASSERT_TRUE(p.add_sink(stray));
  sc::reset_trapped();
  osteon::LoopOptions lo = loop_options();
  lo.seccomp = osteon::SeccompMode::trap;
  ASSERT_TRUE(p.start(lo, 100));
  ASSERT_TRUE(p.wait(10'000));
  p.stop();
  EXPECT_TRUE(p.stats().seccomp_installed.load());
  EXPECT_EQ(p.stats().cycles.load(), 100u);  // refused with ENOSYS, the loop went on
  ASSERT_EQ(sc::trapped_count(), 1u) << sc::describe_trapped();
  EXPECT_EQ(sc::trapped_calls().at(0), static_cast<long>(SYS_getppid));
  const auto j = nlohmann::json::parse(p.stats_json());
  EXPECT_EQ(j.at("seccomp").at("mode"), "trap");
  EXPECT_EQ(j["seccomp"].at("installed"), true);
  EXPECT_EQ(j["seccomp"].at("traps"), 1);
  EXPECT_EQ(j["seccomp"].at("trapped_calls"), nlohmann::json::array({static_cast<long>(SYS_getppid)}));
}

TEST(SeccompLoopOption, KillModeKillsTheProcessOnTheStrayCall) {
  if (const auto why = sc::seccomp_unavailable(); !why.empty()) GTEST_SKIP() << why;
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  auto child = [] {
    const rlimit no_core{0, 0};
    (void)::setrlimit(RLIMIT_CORE, &no_core);  // the expected death leaves no core file
    SimulatedPipeline b(Layout::can);
    osteon::Pipeline& p = b.pipeline();
    StraySyscallSink stray;
    if (!p.add_sink(stray)) std::_Exit(2);
    osteon::LoopOptions lo = loop_options();
    lo.seccomp = osteon::SeccompMode::kill;
    if (!p.start(lo, 100)) std::_Exit(3);
    (void)p.wait(10'000);
    std::_Exit(0);  // not reached: the stray call killed the process
  };
  EXPECT_EXIT(child(), ::testing::KilledBySignal(SIGSYS), "");
}

}  // namespace

