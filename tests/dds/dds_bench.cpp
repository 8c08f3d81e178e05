// The DDS output against the UDP output in the same run (README, "DDS: measured"): 13 and 64
// bones at 1 kHz; one-way latency from the cycle's stamp to the subscriber (p50, p99, max),
// samples lost, and the DDS output thread's CPU. Not a test (timings on a shared machine are
// noise for a pass/fail): a documented command, run as root (its own network namespace):
//   cmake --build build/dev --target osteon_dds_bench osteon_dds_tf_probe
//   build/dev/tests/dds/osteon_dds_bench [SECONDS]          (default 10 per model)
// The cycle runs on a SCHED_FIFO 80 thread (step() on the model, the cycle's snapshot into the
// DDS output's triple buffer, the PoseFrame into the UDP output's ring), the DDS output thread at
// SCHED_FIFO 70 as `osteon run` sets it. Receivers: rt/tf by tf_probe (another process, ROS 2's
// IDL only, reliable depth 100), UDP by a thread of this process; both stamp arrival with
// CLOCK_REALTIME. DDS's stamp is the cycle's wall clock at its snapshot (after step); UDP's is
// wall_ns_first + (t_ns - t_first), the cycle's wake time, a few us earlier.
#include <osteon/dds/dds.hpp>
#include <osteon/outputs/udp.hpp>
#include <osteon/rt_core/clock.hpp>

#include "../outputs/udp_reader.hpp"
#include "../rt_core/model64.hpp"
#include "../rt_core/test_model.hpp"

#include <fcntl.h>
#include <net/if.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace osteon;

struct Stats {
  std::size_t n = 0;
  double p50 = 0, p99 = 0, max = 0;  // us
};
Stats stats_of(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.p50 = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  s.max = v.back();
  return s;
}

void run_model(const SkeletonModel& model, double seconds) {
  const std::string file = "/tmp/osteon-dds-bench-" + std::to_string(::getpid()) + ".txt";
  // The subscriber (another process): ready before the publisher starts.
  int pipefd[2];
  if (::pipe(pipefd) != 0) return;
  const pid_t probe = ::fork();
  if (probe == 0) {
    ::dup2(pipefd[1], 1);
    const std::string secs = std::to_string(seconds + 10);
    ::execl(TF_PROBE, TF_PROBE, "rt/tf", secs.c_str(), "2", file.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(pipefd[1]);
  char ready[8] = {};
  if (::read(pipefd[0], ready, 6) <= 0) return;
  ::close(pipefd[0]);

  auto chan = std::make_unique<SnapshotChannel>();
  DdsOptions o;
  o.mannequin_id = "bench";
  o.loop_rate_hz = 1000.0;
  o.priority = 70;
  auto dds = DdsOutput::create(o, model, *chan);
  if (!dds) {
    std::fprintf(stderr, "%s\n", dds.error().message.c_str());
    return;
  }
  test::udp::Receiver rx;
  auto udp = make_udp_output({.host = "127.0.0.1", .port = rx.port}, model.bone_names);
  if (!udp || !(*udp)->start() || !(*dds)->start()) return;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // discovery

  std::atomic<bool> stop{false};
  std::vector<double> udp_lat;
  udp_lat.reserve(static_cast<std::size_t>(seconds * 1000) + 16);
  std::thread udp_reader([&] {
    timeval tv{0, 200'000};
    ::setsockopt(rx.fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    test::udp::Packet p;
    std::int64_t t_first = 0;
    for (;;) {
      if (!rx.receive(p)) {
        if (stop.load()) return;
        continue;
      }
      const std::int64_t now = realtime_ns();
      if (p.seq == 0) t_first = p.t_ns;
      if (t_first != 0) udp_lat.push_back(static_cast<double>(now - (p.wall_ns_first + p.t_ns - t_first)) * 1e-3);
    }
  });

  const auto cycles = static_cast<std::uint64_t>(seconds * 1000);
  std::thread cycle([&] {
    sched_param sp{};
    sp.sched_priority = 80;
    pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    auto st = std::make_unique<PoseState>(model);
    auto snap = std::make_unique<CycleSnapshot>();
    auto frame = std::make_unique<PoseFrame>();
    PoseFrameSource source;
    std::vector<std::vector<Reading>> script(1000, std::vector<Reading>(model.channel_count));
    for (std::size_t k = 0; k < script.size(); ++k)
      for (std::size_t c = 0; c < model.channel_count; ++c)
        script[k][c] = {static_cast<std::uint16_t>(c), 0,
                        test::raw_for(model.channels[c], 0.5 * std::sin(static_cast<double>(k) * 2e-2 * M_PI + static_cast<double>(c))), 0};
    std::int64_t wake = monotonic_ns();
    for (std::uint64_t k = 0; k < cycles; ++k) {
      wake += 1'000'000;
      timespec ts{static_cast<time_t>(wake / 1'000'000'000), static_cast<long>(wake % 1'000'000'000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      auto& r = script[k % script.size()];
      for (auto& x : r) x.t_ns = wake;
      step(model, *st, r, wake);
      fill_snapshot(model, *st, wake, *snap);
      snap->seq = k + 1;
      snap->wall_ns = realtime_ns();
      chan->back() = *snap;
      chan->publish();
      source.fill(model, *st, wake, *frame);
      (*udp)->publish(*frame);
    }
  });
  cycle.join();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  (*dds)->stop();
  (*udp)->stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop.store(true);
  udp_reader.join();
  int status = 0;
  ::waitpid(probe, &status, 0);

  std::vector<double> dds_lat;
  std::ifstream in(file);
  std::string kind;
  std::int64_t recv = 0;
  bool want_stamp = false;
  while (in >> kind) {
    if (kind == "S") {
      std::size_t n = 0;
      in >> recv >> n;
      want_stamp = true;
    } else {
      std::int64_t sec = 0, nsec = 0;
      std::string rest;
      in >> sec >> nsec;
      std::getline(in, rest);
      if (want_stamp) dds_lat.push_back(static_cast<double>(recv - (sec * 1'000'000'000 + nsec)) * 1e-3);
      want_stamp = false;
    }
  }
  std::remove(file.c_str());
  const auto c = (*dds)->counters();
  const auto u = (*udp)->counters();
  const Stats d = stats_of(dds_lat), us = stats_of(udp_lat);
  const double cpu = c.thread_wall_ns > 0 ? 100.0 * static_cast<double>(c.thread_cpu_ns) / static_cast<double>(c.thread_wall_ns) : 0;
  std::printf("| %zu | DDS rt/tf (reliable) | %llu | %llu | %zu | %lld | %.0f / %.0f / %.0f | %.1f%% |\n", model.bone_count,
              static_cast<unsigned long long>(cycles), static_cast<unsigned long long>(c.published), d.n,
              static_cast<long long>(c.published) - static_cast<long long>(d.n), d.p50, d.p99, d.max, cpu);
  std::printf("| %zu | UDP (same run) | %llu | %llu | %zu | %lld | %.0f / %.0f / %.0f | - |\n", model.bone_count,
              static_cast<unsigned long long>(cycles), static_cast<unsigned long long>(u.sent), us.n,
              static_cast<long long>(u.sent) - static_cast<long long>(us.n), us.p50, us.p99, us.max);
  std::printf("|   | ratio DDS / UDP | | | | | %.2f / %.2f / %.2f | |\n", us.p50 > 0 ? d.p50 / us.p50 : 0.0,
              us.p99 > 0 ? d.p99 / us.p99 : 0.0, us.max > 0 ? d.max / us.max : 0.0);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  if (::unshare(CLONE_NEWNET) != 0) {
    std::fprintf(stderr, "osteon_dds_bench: unshare(CLONE_NEWNET): %s (run as root)\n", std::strerror(errno));
    return 1;
  }
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  if (fd < 0 || ::ioctl(fd, SIOCGIFFLAGS, &ifr) != 0) return 1;
  ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP);
  if (::ioctl(fd, SIOCSIFFLAGS, &ifr) != 0) return 1;
  ::close(fd);
  ::setenv("CYCLONEDDS_URI", "file://" OSTEON_SOURCE_DIR "/tests/dds/cyclone-lo.xml", 1);
  std::printf("osteon_dds_bench: %.0f s per model at 1 kHz; latency from the cycle's stamp to the receiver (us)\n\n", seconds);
  std::printf("| bones | output | cycles | sent | received | lost | latency p50 / p99 / max (us) | output thread CPU |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  auto m13 = test::builtin_model(0.0);
  run_model(*m13, seconds);
  auto m64 = test::model64();
  run_model(*m64, seconds);
  return 0;
}
