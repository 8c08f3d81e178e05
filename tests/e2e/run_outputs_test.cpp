// End to end through the executable: the mock mannequin (walking, reference protocol) ->
// `osteon run` -> each output, read by a client that shares no code with osteon's outputs:
// the UDP stream by docs/udp-pose-stream.md, OpenIGTLink by libOpenIGTLink, shared memory by
// the C client library (osteon_client.h, the test's reader compiled as C). Every pose is checked
// against the scripted motion: the knees (hinges) must bend by the script's angle at the pose's
// own timestamp, within half an encoder count.
// UDP: a reader thread receives while osteon runs; every datagram osteon counted as sent must
// arrive, and the sequence numbers 0 .. cycles-1 must be contiguous but for exactly the frames
// osteon counted as dropped or failed to send (its exit summary, "osteon: output udp: ...").
// OpenIGTLink: every bone of every message: the names are the model's bones in order, each
// rotation is orthonormal with det +1, and each message lines up (by its time stamp) with the
// UDP packet of the same cycle, whose every bone it must carry (position in mm, rotation).
// Shared memory: every pose read lines up (by seq) with the UDP packet of that cycle, bit for bit.
#include <osteon/bridge/bridge.hpp>
#include "../anatomy/test_util.hpp"
#include "../outputs/igtl_reader.hpp"
#include "../outputs/shm_client_reader.h"
#include "../outputs/udp_reader.hpp"

#include <osteon/hil_mocks/mock_mannequin.hpp>

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <regex>
#include <thread>

namespace {
using osteon::test::TempDir;

constexpr double kHalfCount = 0.5 * 2.0 * std::numbers::pi / 4096.0;  // rad
// The step's fast path (the default): each orientation within 1e-5 rad of the exact pose
// (rt_core/step.hpp), so an angle between two bones within 2e-5.
constexpr double kStepPathTol = 2e-5;

// The script, recomputed from the mock's own motion description (not from osteon's decoding).
struct Script {
  osteon::Motion motion;
  std::size_t knee_l = 0, knee_r = 0;
  explicit Script(const std::vector<std::string>& channels) : motion(osteon::Motion::walking(channels)) {
    knee_l = static_cast<std::size_t>(std::find(channels.begin(), channels.end(), "knee_l") - channels.begin());
    knee_r = static_cast<std::size_t>(std::find(channels.begin(), channels.end(), "knee_r") - channels.begin());
  }
  // The knee as the rig limits it (hinge 0..150 degrees).
  [[nodiscard]] double knee(std::size_t j, std::int64_t t_ns) const {
    return std::clamp(motion.angle(j, static_cast<double>(t_ns) * 1e-9), 0.0, 150.0 * std::numbers::pi / 180.0);
  }
};

double quat_angle_between(const double* a, const double* b) {  // w, x, y, z
  const double w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  return 2.0 * std::acos(std::min(1.0, std::abs(w)));
}
double matrix_angle_between(const float (*a)[4], const float (*b)[4]) {  // rotation parts, row-major
  double tr = 0;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) tr += static_cast<double>(a[k][i]) * static_cast<double>(b[k][i]);
  return std::acos(std::clamp((tr - 1.0) / 2.0, -1.0, 1.0));
}

// The rotation matrix of a unit quaternion [w, x, y, z], row-major (R v_local = v_world).
std::array<std::array<double, 3>, 3> quat_matrix(const double* q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
           {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
           {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

// The counters osteon prints at exit for one output:
//   "osteon: output udp: 4000 published, 4000 sent, 0 dropped, 0 send errors"
struct OutputCounts {
  bool found = false;
  std::uint64_t published = 0, sent = 0, dropped = 0, send_errors = 0;
};
OutputCounts output_counts(const std::string& log, const std::string& kind) {
  OutputCounts c;
  std::smatch mt;
  const std::regex re("osteon: output " + kind + R"(: (\d+) published, (\d+) sent, (\d+) dropped, (\d+) send errors)");
  if (!std::regex_search(log, mt, re)) return c;
  c.found = true;
  c.published = std::stoull(mt[1]);
  c.sent = std::stoull(mt[2]);
  c.dropped = std::stoull(mt[3]);
  c.send_errors = std::stoull(mt[4]);
  return c;
}
// "osteon: 4000 cycles, 3 overruns, ..." (0 if absent).
std::uint64_t cycles_of(const std::string& log) {
  std::smatch mt;
  static const std::regex re(R"(osteon: (\d+) cycles, \d+ overruns)");
  return std::regex_search(log, mt, re) ? std::stoull(mt[1]) : 0;
}

std::uint16_t free_tcp_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

TEST(EndToEnd, OsteonRunFeedsUdpOpenIgtlinkAndSharedMemoryClientsWithTheScriptedMotion) {
  TempDir dir;
  const std::string config = std::string(OSTEON_SOURCE_DIR) + "/examples/demo-mannequin.toml";
  auto m = osteon::load_mannequin(config, false);
  ASSERT_TRUE(m) << m.error().message;
  const Script script(m->model->channel_names);
  const auto& bones = m->model->bone_names;
  const auto bone = [&](std::string_view n) {
    return static_cast<std::size_t>(std::find(bones.begin(), bones.end(), n) - bones.begin());
  };
  const std::size_t thigh_l = bone("thigh_l"), shin_l = bone("shin_l"), thigh_r = bone("thigh_r"), shin_r = bone("shin_r");
  ASSERT_LT(shin_r, bones.size());

  osteon::test::udp::Receiver udp;
  const std::uint16_t igtl_port = free_tcp_port();
  const std::string shm = "osteon-e2e-" + std::to_string(::getpid());
  const auto err = dir.path() / "run.err";
  const std::string cmd = "exec " + std::string(OSTEON_EXE) + " run " + config + " -q --seconds 4 --udp 127.0.0.1:" +
                          std::to_string(udp.port) + " --igtl 127.0.0.1:" + std::to_string(igtl_port) + " --shm " + shm + " 2>" +
                          err.string();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }

  // The UDP reader, the shared-memory reader (C) and the OpenIGTLink client all run while osteon
  // does. UDP: a big receive buffer (the kernel caps it at net.core.rmem_max) and a short
  // timeout; once osteon has exited every datagram it sent is queued, so a timeout on a receive
  // begun after the exit means the queue is empty.
  std::atomic<bool> running{true};
  std::atomic<bool> osteon_exited{false};
  std::vector<osteon::test::udp::Packet> packets;
  std::size_t undecodable = 0;
  {
    int big = 8 << 20;
    ::setsockopt(udp.fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
    timeval tv{0, 100'000};
    ::setsockopt(udp.fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  std::thread udp_reader([&] {
    std::vector<unsigned char> buf(65536);
    for (;;) {
      const bool exited_before = osteon_exited.load();
      const ssize_t n = ::recv(udp.fd, buf.data(), buf.size(), 0);
      if (n < 0) {
        if (exited_before) return;
        continue;
      }
      osteon::test::udp::Packet p;
      if (osteon::test::udp::decode(buf.data(), static_cast<std::size_t>(n), p)) {
        packets.push_back(std::move(p));
      } else {
        ++undecodable;
      }
    }
  });
  std::vector<osteon_pose> shm_poses;
  std::thread shm_reader([&] {
    static osteon_pose p;
    static char names[OSTEON_MAX_BONES][OSTEON_BONE_NAME_SIZE];
    std::uint64_t last = UINT64_MAX;
    while (running.load()) {
      std::uint32_t n = 0;
      if (osteon_test_read_once(shm.c_str(), &p, names, &n) == OSTEON_OK && p.seq != last && shm_poses.size() < 2000) {
        last = p.seq;
        shm_poses.push_back(p);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  std::vector<osteon::test::igtl_client::Tdata> igtl;
  std::thread igtl_reader([&] {
    for (int i = 0; i < 200 && running.load(); ++i) {
      osteon::test::igtl_client::IgtlReader r(igtl_port);
      if (!r.connected()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      osteon::test::igtl_client::Tdata t;
      while (r.next(t)) igtl.push_back(t);  // until the server closes at exit
      return;
    }
  });
  int st = 0;
  waitpid(pid, &st, 0);
  osteon_exited.store(true);
  running.store(false);
  shm_reader.join();
  igtl_reader.join();
  udp_reader.join();
  std::ifstream e(err);
  const std::string log((std::istreambuf_iterator<char>(e)), {});
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << log;

  // UDP: every packet osteon sent was received, and the sequence numbers are contiguous but for
  // the frames osteon itself counted as lost (dropped: its ring was full; send errors).
  const std::uint64_t cycles = cycles_of(log);
  EXPECT_EQ(cycles, 4000u) << log;  // --seconds 4 at the config's 1000 Hz
  const OutputCounts udp_c = output_counts(log, "udp");
  ASSERT_TRUE(udp_c.found) << log;
  EXPECT_EQ(udp_c.published + udp_c.dropped, cycles) << "rate 0: every cycle's frame is taken or counted as dropped";
  EXPECT_EQ(udp_c.sent + udp_c.send_errors, udp_c.published) << "stop() sends what is queued";
  EXPECT_EQ(undecodable, 0u);
  EXPECT_EQ(packets.size(), udp_c.sent) << "datagrams received vs sent";
  ASSERT_GE(packets.size(), 100u) << log;
  std::uint64_t next_seq = 0, missing = 0;  // frames are numbered 0 .. cycles - 1
  for (const auto& p : packets) {
    ASSERT_GE(p.seq, next_seq) << "UDP sequence numbers must increase";
    missing += p.seq - next_seq;
    next_seq = p.seq + 1;
  }
  ASSERT_LE(next_seq, cycles);
  missing += cycles - next_seq;
  EXPECT_EQ(missing, udp_c.dropped + udp_c.send_errors) << "sequence gaps vs the frames osteon counted as lost";
  std::printf("[e2e figures] UDP: %zu received of %llu sent (cycles %llu, dropped %llu, send errors %llu, seq gaps %llu)\n",
              packets.size(), static_cast<unsigned long long>(udp_c.sent), static_cast<unsigned long long>(cycles),
              static_cast<unsigned long long>(udp_c.dropped), static_cast<unsigned long long>(udp_c.send_errors),
              static_cast<unsigned long long>(missing));
  for (const auto& p : packets) {
    ASSERT_EQ(p.bone_count, bones.size());
    EXPECT_NEAR(quat_angle_between(p.bones[thigh_l].rotation, p.bones[shin_l].rotation), script.knee(script.knee_l, p.t_ns), kHalfCount + kStepPathTol)
        << "UDP seq " << p.seq;
    EXPECT_NEAR(quat_angle_between(p.bones[thigh_r].rotation, p.bones[shin_r].rotation), script.knee(script.knee_r, p.t_ns), kHalfCount + kStepPathTol)
        << "UDP seq " << p.seq;
  }
  // The knees really moved through the run (not a trivially still pose).
  double lo = 10, hi = -10;
  for (const auto& p : packets) {
    const double k = quat_angle_between(p.bones[thigh_l].rotation, p.bones[shin_l].rotation);
    lo = std::min(lo, k);
    hi = std::max(hi, k);
  }
  EXPECT_GT(hi - lo, 0.3) << "the left knee barely moved";

  // Shared memory, read by the C client.
  ASSERT_GE(shm_poses.size(), 20u) << log;
  // The UDP packet of a cycle, by seq (packets are in seq order) or by t_ns within tol ns.
  const auto udp_by_seq = [&](std::uint64_t seq) -> const osteon::test::udp::Packet* {
    const auto it = std::lower_bound(packets.begin(), packets.end(), seq, [](const auto& p, std::uint64_t s) { return p.seq < s; });
    return it != packets.end() && it->seq == seq ? &*it : nullptr;
  };
  const auto udp_by_time = [&](std::int64_t t_ns, std::int64_t tol) -> const osteon::test::udp::Packet* {
    const auto it = std::lower_bound(packets.begin(), packets.end(), t_ns - tol,
                                     [](const auto& p, std::int64_t t) { return p.t_ns < t; });
    return it != packets.end() && it->t_ns <= t_ns + tol ? &*it : nullptr;
  };
  std::size_t shm_matched = 0;
  for (const auto& p : shm_poses) {
    ASSERT_EQ(p.bone_count, bones.size());
    EXPECT_NEAR(quat_angle_between(p.bones[thigh_l].rotation, p.bones[shin_l].rotation), script.knee(script.knee_l, p.t_ns), kHalfCount + kStepPathTol)
        << "shm seq " << p.seq;
    const auto* u = udp_by_seq(p.seq);
    if (u == nullptr) continue;  // only a frame osteon counted as lost to UDP (checked below)
    ++shm_matched;
    EXPECT_EQ(p.t_ns, u->t_ns) << "shm seq " << p.seq;
    for (std::size_t b = 0; b < bones.size(); ++b) {
      for (int k = 0; k < 3; ++k) EXPECT_EQ(p.bones[b].position[k], u->bones[b].position[k]) << "shm seq " << p.seq << " " << bones[b];
      for (int k = 0; k < 4; ++k) EXPECT_EQ(p.bones[b].rotation[k], u->bones[b].rotation[k]) << "shm seq " << p.seq << " " << bones[b];
    }
  }
  EXPECT_GE(shm_matched + udp_c.dropped + udp_c.send_errors, shm_poses.size()) << "shm poses without their UDP packet";

  // OpenIGTLink: each message's time stamp is the cycle's wall-clock time; back to the
  // cycle's CLOCK_MONOTONIC time through the first cycle's pair (carried by shm and UDP).
  ASSERT_GE(igtl.size(), 20u) << log;
  const std::int64_t t_first = shm_poses.front().t_ns_first, wall_first = shm_poses.front().wall_ns_first;
  EXPECT_EQ(wall_first, packets.front().wall_ns_first);
  // Every bone of every message. The protocol's matrices are float: orthonormality and the
  // agreement with the UDP packet's doubles hold to float rounding (~1e-7), checked at 1e-5;
  // positions (mm, |x| < 2000) to float rounding (~1e-4 mm), checked at 1e-2 mm (10 um).
  constexpr double kRotTol = 1e-5, kMmTol = 1e-2;
  std::size_t igtl_matched = 0;
  double worst_orth = 0, worst_rot = 0, worst_mm = 0;
  for (const auto& t : igtl) {
    EXPECT_EQ(t.device, "osteon");
    ASSERT_EQ(t.elements.size(), bones.size());
    const std::int64_t tn = t_first + (t.wall_ns - wall_first);
    // float matrices (the protocol's) and a time stamp off by a few ns: a little more than half a count.
    EXPECT_NEAR(matrix_angle_between(t.elements[thigh_l].m, t.elements[shin_l].m), script.knee(script.knee_l, tn), kHalfCount + 2e-4)
        << "OpenIGTLink at " << tn;
    EXPECT_NEAR(matrix_angle_between(t.elements[thigh_r].m, t.elements[shin_r].m), script.knee(script.knee_r, tn), kHalfCount + 2e-4)
        << "OpenIGTLink at " << tn;
    // The cycle's UDP packet: the time stamp's round trip through the protocol's 32-bit fraction
    // of a second (libOpenIGTLink's conversions) is off by a few ns (seen: up to 7); cycles are
    // 1 ms apart, so 1 us picks the one cycle without ambiguity.
    const auto* u = udp_by_time(tn, 1000);
    if (u != nullptr) ++igtl_matched;
    for (std::size_t b = 0; b < bones.size(); ++b) {
      const auto& el = t.elements[b];
      EXPECT_EQ(el.name, bones[b]) << "OpenIGTLink at " << tn << ": element " << b;
      // Rotation part: R^T R = I and det R = +1; last row 0 0 0 1.
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) {
          double dot = 0;
          for (int r = 0; r < 3; ++r) dot += static_cast<double>(el.m[r][i]) * static_cast<double>(el.m[r][k]);
          worst_orth = std::max(worst_orth, std::abs(dot - (i == k ? 1.0 : 0.0)));
          EXPECT_NEAR(dot, i == k ? 1.0 : 0.0, kRotTol) << "OpenIGTLink at " << tn << " " << el.name << " R^T R";
        }
      const auto at = [&](int i, int k) { return static_cast<double>(el.m[i][k]); };
      const double det = at(0, 0) * (at(1, 1) * at(2, 2) - at(1, 2) * at(2, 1)) - at(0, 1) * (at(1, 0) * at(2, 2) - at(1, 2) * at(2, 0)) +
                         at(0, 2) * (at(1, 0) * at(2, 1) - at(1, 1) * at(2, 0));
      EXPECT_NEAR(det, 1.0, kRotTol) << "OpenIGTLink at " << tn << " " << el.name;
      for (int k = 0; k < 4; ++k) EXPECT_EQ(el.m[3][k], k == 3 ? 1.0f : 0.0f) << "OpenIGTLink at " << tn << " " << el.name;
      if (u == nullptr) continue;
      // The same cycle's pose as UDP carried it: rotation and position (metres -> millimetres,
      // OpenIGTLinkOptions' default that `osteon run` uses).
      const auto r = quat_matrix(u->bones[b].rotation);
      for (int i = 0; i < 3; ++i) {
        for (int k = 0; k < 3; ++k) {
          worst_rot = std::max(worst_rot, std::abs(at(i, k) - r[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)]));
          EXPECT_NEAR(at(i, k), r[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)], kRotTol)
              << "OpenIGTLink at " << tn << " " << el.name << " R[" << i << "][" << k << "]";
        }
        worst_mm = std::max(worst_mm, std::abs(at(i, 3) - 1000.0 * u->bones[b].position[i]));
        EXPECT_NEAR(at(i, 3), 1000.0 * u->bones[b].position[i], kMmTol) << "OpenIGTLink at " << tn << " " << el.name << " t[" << i << "]";
      }
    }
  }
  // Each message's cycle reached UDP too, unless osteon counted that frame as lost to UDP.
  EXPECT_GE(igtl_matched + udp_c.dropped + udp_c.send_errors, igtl.size()) << "OpenIGTLink messages without their UDP packet";
  std::printf("[e2e figures] OpenIGTLink: %zu messages x %zu bones, %zu lined up with UDP; worst |R^T R - I| %.2e, "
              "|R - R_udp| %.2e, |t - t_udp| %.2e mm; shm: %zu poses, %zu lined up with UDP\n",
              igtl.size(), bones.size(), igtl_matched, worst_orth, worst_rot, worst_mm, shm_poses.size(), shm_matched);
  EXPECT_NE(log.find("output openigtlink"), std::string::npos) << log;
}

}  // namespace
