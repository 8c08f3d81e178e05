// End to end through the executable: the mock mannequin (walking, reference protocol) ->
// `osteon run` -> each output, read by a client that shares no code with osteon's outputs:
// the UDP stream by docs/udp-pose-stream.md, OpenIGTLink by libOpenIGTLink, shared memory by
// the C client library (osteon_client.h, the test's reader compiled as C). Every pose is checked
// against the scripted motion: the knees (hinges) must bend by the script's angle at the pose's
// own timestamp, within half an encoder count.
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
#include <fstream>
#include <numbers>
#include <thread>

namespace {
using osteon::test::TempDir;

constexpr double kHalfCount = 0.5 * 2.0 * std::numbers::pi / 4096.0;  // rad

// The script, recomputed from the mock's own motion description (not from osteon's decoding).
struct Script {
  osteon::mocks::Motion motion;
  std::size_t knee_l = 0, knee_r = 0;
  explicit Script(const std::vector<std::string>& channels) : motion(osteon::mocks::Motion::walking(channels)) {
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
  auto m = osteon::bridge::load_mannequin(config, false);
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

  // The shared-memory reader (C) and the OpenIGTLink client run while the UDP packets queue up.
  std::atomic<bool> running{true};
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
  running.store(false);
  shm_reader.join();
  igtl_reader.join();
  std::ifstream e(err);
  const std::string log((std::istreambuf_iterator<char>(e)), {});
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << log;

  // UDP: every cycle's packet, in order, each checked.
  std::vector<osteon::test::udp::Packet> packets;
  {
    timeval tv{0, 300'000};
    ::setsockopt(udp.fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    osteon::test::udp::Packet p;
    while (udp.receive(p)) packets.push_back(p);
  }
  ASSERT_GE(packets.size(), 100u) << log;
  std::size_t checked = 0;
  for (std::size_t i = 0; i < packets.size(); ++i) {
    const auto& p = packets[i];
    ASSERT_EQ(p.bone_count, bones.size());
    if (i > 0) {
      EXPECT_GT(p.seq, packets[i - 1].seq);
    }
    EXPECT_NEAR(quat_angle_between(p.bones[thigh_l].rotation, p.bones[shin_l].rotation), script.knee(script.knee_l, p.t_ns), kHalfCount + 1e-9)
        << "UDP seq " << p.seq;
    EXPECT_NEAR(quat_angle_between(p.bones[thigh_r].rotation, p.bones[shin_r].rotation), script.knee(script.knee_r, p.t_ns), kHalfCount + 1e-9)
        << "UDP seq " << p.seq;
    ++checked;
  }
  EXPECT_EQ(checked, packets.size());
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
  for (const auto& p : shm_poses) {
    ASSERT_EQ(p.bone_count, bones.size());
    EXPECT_NEAR(quat_angle_between(p.bones[thigh_l].rotation, p.bones[shin_l].rotation), script.knee(script.knee_l, p.t_ns), kHalfCount + 1e-9)
        << "shm seq " << p.seq;
  }

  // OpenIGTLink: each message's time stamp is the cycle's wall-clock time; back to the
  // cycle's CLOCK_MONOTONIC time through the first cycle's pair (carried by shm and UDP).
  ASSERT_GE(igtl.size(), 20u) << log;
  const std::int64_t t_first = shm_poses.front().t_ns_first, wall_first = shm_poses.front().wall_ns_first;
  EXPECT_EQ(wall_first, packets.front().wall_ns_first);
  for (const auto& t : igtl) {
    ASSERT_EQ(t.elements.size(), bones.size());
    EXPECT_EQ(t.elements[shin_l].name, "shin_l");
    const std::int64_t tn = t_first + (t.wall_ns - wall_first);
    // float matrices (the protocol's) and a +-1 ns time stamp: a little more than half a count.
    EXPECT_NEAR(matrix_angle_between(t.elements[thigh_l].m, t.elements[shin_l].m), script.knee(script.knee_l, tn), kHalfCount + 2e-4)
        << "OpenIGTLink at " << tn;
  }
  EXPECT_NE(log.find("output openigtlink"), std::string::npos) << log;
}

}  // namespace
