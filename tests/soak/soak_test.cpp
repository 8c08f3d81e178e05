// The soak run (ctest label `soak`, not in the default test command; README: "Soak"): the
// built-in demo mannequin at 1 kHz for OSTEON_SOAK_SECONDS (default 600) with every output and
// the recorder on. Shows: no allocation on the real-time thread after start-up, no growth in
// memory, and no output frame missed without being counted.
#include <osteon/bridge/bridge.hpp>
#include <osteon/hil_mocks/mock_mannequin_transports.hpp>
#include <osteon/bridge/outputs_sink.hpp>
#include "../outputs/udp_reader.hpp"
#include "../anatomy/test_util.hpp"
#include "../support/alloc_guard.hpp"

#include <gtest/gtest.h>

#if OSTEON_SOAK_DDS
#include <osteon/dds/dds.hpp>
#include <dds/dds.h>
#include <net/if.h>
#include <sched.h>
#include <sys/ioctl.h>
#include "tf2_msgs/msg/dds_/TFMessage_.h"
#endif

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <new>
#include <thread>

namespace {
using namespace osteon;

long rss_kib() {
  std::ifstream in("/proc/self/status");
  std::string k;
  while (in >> k) {
    if (k == "VmRSS:") {
      long v = 0;
      in >> v;
      return v;
    }
    in.ignore(4096, '\n');
  }
  return -1;
}

// Starts the allocation guard on the real-time thread once the loop is warm (cycle `after`),
// and keeps the guarded thread's allocation count of the latest cycle.
struct GuardSink final : PoseSink {
  std::uint64_t cycle = 0, after = 1000;
  alignas(osteon::test::AllocGuard) unsigned char guard[sizeof(osteon::test::AllocGuard)];
  std::atomic<std::int64_t> allocations{-1};
  void publish(const CycleSnapshot&) noexcept override {
    if (++cycle == after) new (guard) osteon::test::AllocGuard();  // (lives until the thread ends)
    if (cycle >= after) allocations.store(static_cast<std::int64_t>(osteon::test::AllocGuard::count()));
  }
};

#if OSTEON_SOAK_DDS
// The DDS output only inside a network namespace of this process's own (root), lo up, with the
// loopback-only Cyclone config; false (and the soak runs without DDS) otherwise.
bool enter_loopback_namespace() {
  if (::unshare(CLONE_NEWNET) != 0) return false;
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  const bool ok = fd >= 0 && ::ioctl(fd, SIOCGIFFLAGS, &ifr) == 0 &&
                  (ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP), ::ioctl(fd, SIOCSIFFLAGS, &ifr) == 0);
  if (fd >= 0) ::close(fd);
  ::setenv("CYCLONEDDS_URI", "file://" OSTEON_SOURCE_DIR "/tests/dds/cyclone-lo.xml", 1);
  return ok;
}
#endif

TEST(Soak, DemoAtOneKilohertzWithEveryOutput) {
  const char* env = std::getenv("OSTEON_SOAK_SECONDS");
  const double seconds = env ? std::atof(env) : 600.0;
  ASSERT_GT(seconds, 2.0);
  osteon::test::TempDir dir;
  osteon::MockMannequinTransports demo_transports;
  auto m = parse_mannequin(osteon::demo_config_text(), "<built-in demo>", ".", true, &demo_transports);
  ASSERT_TRUE(m) << m.error().message;
  osteon::test::udp::Receiver udp;
  OutputFlags flags;
  flags.udp = "127.0.0.1:" + std::to_string(udp.port);
  flags.shm = "osteon-soak-" + std::to_string(::getpid());
  flags.poses = (dir.path() / "poses.jsonl").string();
  flags.igtl = "127.0.0.1:0";
  auto sink = OutputsSink::create(flags, *m->model);
  ASSERT_TRUE(sink) << sink.error().message;
  RecorderOptions ro;
  ro.dir = dir.path() / "rec";
  ro.max_bytes = 64ull << 20;  // the size limit is reached after about 90 s
  std::vector<RecordedTransport> streams{m->sources[0]->stream()};
  auto rec = Recorder::start(ro, streams);
  ASSERT_TRUE(rec);
  m->sources[0]->attach_recorder(rec->get(), 0);

  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> received{0}, gaps{0};
#if OSTEON_SOAK_DDS
  // The DDS output (its own thread, its own snapshot reader) and a reliable rt/tf reader in
  // process (tf2's QoS) counting what arrives.
  std::unique_ptr<DdsOutput> dds;
  std::atomic<std::uint64_t> dds_received{0};
  dds_entity_t dds_pp = 0;
  std::thread dds_reader;
  if (enter_loopback_namespace()) {
    DdsOptions o;
    o.mannequin_id = "soak";
    o.loop_rate_hz = m->loop.rate_hz;
    o.priority = m->loop.priority > 10 ? m->loop.priority - 10 : 0;
    auto d = DdsOutput::create(o, *m->model, m->add_snapshot_reader());
    ASSERT_TRUE(d) << d.error().message;
    dds = std::move(*d);
    dds_pp = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 100);
    const dds_entity_t topic = dds_create_topic(dds_pp, &tf2_msgs_msg_dds__TFMessage__desc, kDdsTfTopic, q, nullptr);
    const dds_entity_t rd = dds_create_reader(dds_pp, topic, q, nullptr);
    dds_delete_qos(q);
    ASSERT_GT(rd, 0);
    dds_reader = std::thread([&, rd] {
      void* samples[64] = {};
      dds_sample_info_t infos[64];
      for (;;) {
        const dds_return_t n = dds_take(rd, samples, infos, 64, 64);
        if (n > 0) {
          for (int i = 0; i < n; ++i) dds_received.fetch_add(infos[i].valid_data ? 1 : 0);
          dds_return_loan(rd, samples, n);
          continue;
        }
        if (stop.load()) return;
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // (matched in process at once)
    ASSERT_TRUE(dds->start());
  } else {
    std::printf("soak: no DDS output (unshare(CLONE_NEWNET) needs root)\n");
  }
#endif
  std::thread reader([&] {
    timeval tv{0, 200'000};
    ::setsockopt(udp.fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    osteon::test::udp::Packet p;
    std::uint64_t next = 0;
    for (;;) {
      if (!udp.receive(p)) {
        if (stop.load()) return;
        continue;
      }
      if (p.seq != next) gaps.fetch_add(p.seq - next);
      next = p.seq + 1;
      received.fetch_add(1);
    }
  });

  GuardSink guard;
  PoseSink* sinks[] = {sink->get(), &guard};
  auto state = std::make_unique<osteon::PoseState>(*m->model);
  LoopStats stats;
  RtLog log;
  LoopExtras x;
  x.recorder = rec->get();
  x.log = &log;
  const auto cycles = static_cast<std::uint64_t>(seconds * 1000.0);
  std::atomic<bool> never{false};
  std::thread rt([&] { run_loop(*m, *state, m->loop, sinks, stats, never, cycles, x); });
  // RSS after warm-up (10 % of the run), then at the end.
  long rss_warm = -1, rss_peak = 0;
  std::uint64_t logged = 0;
  while (stats.cycles.load() < cycles) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    logged += log.drain([](const RtLogMessage&) {});
    const long r = rss_kib();
    if (rss_warm < 0 && stats.cycles.load() >= cycles / 10) rss_warm = r;
    if (rss_warm >= 0) rss_peak = std::max(rss_peak, r);
  }
  rt.join();
  const long rss_end = rss_kib();
  (*rec)->stop();
  (*sink)->stop();
#if OSTEON_SOAK_DDS
  if (dds) dds->stop();
#endif
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop.store(true);
  reader.join();
#if OSTEON_SOAK_DDS
  if (dds) {
    dds_reader.join();
    dds_delete(dds_pp);
    const auto c = dds->counters();
    // Every cycle accounted for (written, or missed by a late output thread and counted), every
    // written TFMessage received, no write failed.
    EXPECT_EQ(c.published + c.skipped + c.decimated, cycles);
    EXPECT_EQ(c.write_errors, 0u);
    EXPECT_EQ(dds_received.load(), c.published) << "the reliable rt/tf reader missed samples";
    std::printf("soak: output dds published %llu skipped %llu errors %llu deadlines missed %llu; rt/tf received %llu; "
                "thread CPU %.2f%%\n",
                static_cast<unsigned long long>(c.published), static_cast<unsigned long long>(c.skipped),
                static_cast<unsigned long long>(c.write_errors), static_cast<unsigned long long>(c.deadlines_missed),
                static_cast<unsigned long long>(dds_received.load()),
                c.thread_wall_ns > 0 ? 100.0 * static_cast<double>(c.thread_cpu_ns) / static_cast<double>(c.thread_wall_ns) : 0.0);
  }
#endif

  EXPECT_EQ(stats.cycles.load(), cycles);
  EXPECT_EQ(guard.allocations.load(), 0) << "the real-time thread allocated after start-up";
  EXPECT_LE(rss_peak - rss_warm, 1024) << "memory grew by " << (rss_peak - rss_warm) << " KiB after warm-up";
  std::uint64_t pose_lines = 0;
  for (const auto& o : (*sink)->outputs()) {
    const auto c = o->counters();
    // Every frame is accounted for: taken by the output (published) or counted as skipped.
    EXPECT_EQ(c.published + c.decimated + c.dropped, cycles) << o->kind();
    if (o->kind() != "openigtlink") {  // (OpenIGTLink sends to connected clients only: none here)
      EXPECT_EQ(c.sent + c.send_errors, c.published) << o->kind() << ": queued frames left at stop";
    }
    if (o->kind() == "udp") {
      EXPECT_EQ(received.load() + gaps.load(), c.sent + c.dropped);
      EXPECT_EQ(received.load(), c.sent) << "the UDP reader missed packets the output sent";
    }
    if (o->kind() == "pose-lines") pose_lines = c.sent;
    std::printf("soak: output %-12s published %llu sent %llu dropped %llu decimated %llu errors %llu\n",
                std::string(o->kind()).c_str(), static_cast<unsigned long long>(c.published), static_cast<unsigned long long>(c.sent),
                static_cast<unsigned long long>(c.dropped), static_cast<unsigned long long>(c.decimated),
                static_cast<unsigned long long>(c.send_errors));
  }
  {
    std::ifstream in(flags.poses);
    std::uint64_t n = 0;
    std::string line;
    while (std::getline(in, line)) ++n;
    EXPECT_EQ(n, pose_lines);
  }
  const auto rc = (*rec)->counters();
  EXPECT_LE(rc.bytes, ro.max_bytes + 4096);
  std::printf("soak: %.0f s, %llu cycles, %llu overruns, wake-up p99 %lld ns max %lld ns, worst cycle %lld ns\n", seconds,
              static_cast<unsigned long long>(stats.cycles.load()), static_cast<unsigned long long>(stats.overruns.load()),
              static_cast<long long>(stats.latency.percentile(0.99)), static_cast<long long>(stats.worst_latency_ns.load()),
              static_cast<long long>(stats.worst_cycle_ns.load()));
  std::printf("soak: RSS after warm-up %ld KiB, peak %ld KiB, end %ld KiB; RT allocations after warm-up %lld; RT log lines %llu\n",
              rss_warm, rss_peak, rss_end, static_cast<long long>(guard.allocations.load()), static_cast<unsigned long long>(logged));
  std::printf("soak: UDP received %llu (gaps %llu); recording %llu cycles, %.1f MB, truncated %d, lost %llu\n",
              static_cast<unsigned long long>(received.load()), static_cast<unsigned long long>(gaps.load()),
              static_cast<unsigned long long>(rc.cycles), static_cast<double>(rc.bytes) / 1048576.0, rc.truncated ? 1 : 0,
              static_cast<unsigned long long>(rc.lost));
}

}  // namespace
