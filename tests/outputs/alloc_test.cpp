// Allocation guard for the outputs: publish() of every output, 100,000 times, under a counting
// global operator new. Only the calling (real-time) thread is counted: the workers do their I/O
// and may allocate (OpenIGTLink packing, accepted clients), which is the design.
#include <osteon/outputs/openigtlink.hpp>
#include <osteon/outputs/pose_lines.hpp>
#include <osteon/outputs/shm.hpp>
#include <osteon/outputs/udp.hpp>

#include "../rt_core/test_model.hpp"
#include "test_frames.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <new>

#include "../support/alloc_guard.hpp"

namespace {
using Guard = osteon::test::AllocGuard;

TEST(AllocOutputsGuard, DetectsAnAllocation) {
  std::size_t seen = 0;
  {
    Guard g;
    auto v = std::make_unique<std::vector<int>>(100, 1);
    seen = Guard::count() + static_cast<std::size_t>(v->at(3) - 1);
  }
  EXPECT_GE(seen, 1u);
}

// 100,000 cycles of fill + publish; returns the allocations seen on this thread.
std::size_t run_cycles(osteon::Output& out) {
  auto m = osteon::test::builtin_model();
  auto st = std::make_unique<osteon::PoseState>(*m);
  auto frame = std::make_unique<osteon::PoseFrame>();
  osteon::PoseFrameSource src;
  std::size_t allocations = 0;
  {
    Guard g;
    for (int cycle = 0; cycle < 100'000; ++cycle) {
      src.fill(*m, *st, static_cast<std::int64_t>(cycle) * 1'000'000, *frame);
      frame->bones[1].flags = static_cast<std::uint8_t>(cycle % 8);
      out.publish(*frame);
    }
    allocations = Guard::count();
  }
  const auto c = out.counters();
  EXPECT_EQ(c.published + c.decimated + c.dropped, 100'000u);
  return allocations;
}

TEST(AllocOutputs, PoseLinesPublish) {
  const auto path = std::filesystem::temp_directory_path() / ("osteon-alloc-" + std::to_string(::getpid()) + ".jsonl");
  auto m = osteon::test::builtin_model();
  auto out = osteon::make_pose_lines_output({.path = path.string(), .rate_hz = 1000.0}, m->bone_names);
  ASSERT_TRUE(out);
  ASSERT_TRUE((*out)->start());
  EXPECT_EQ(run_cycles(**out), 0u);
  (*out)->stop();
  std::filesystem::remove(path);
}

TEST(AllocOutputs, UdpPublish) {
  const int rx = ::socket(AF_INET, SOCK_DGRAM, 0);  // a receiver that never reads
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(rx, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  ::getsockname(rx, reinterpret_cast<sockaddr*>(&a), &len);
  auto m = osteon::test::builtin_model();
  auto out = osteon::make_udp_output({.port = ntohs(a.sin_port)}, m->bone_names);
  ASSERT_TRUE(out);
  ASSERT_TRUE((*out)->start());
  EXPECT_EQ(run_cycles(**out), 0u);
  (*out)->stop();
  ::close(rx);
}

TEST(AllocOutputs, ShmPublish) {
  auto m = osteon::test::builtin_model();
  auto out = osteon::make_shm_output({.name = "alloc-" + std::to_string(::getpid())}, m->bone_names);
  ASSERT_TRUE(out);
  ASSERT_TRUE((*out)->start());
  EXPECT_EQ(run_cycles(**out), 0u);
  EXPECT_EQ((*out)->counters().published, 100'000u);
  (*out)->stop();
}

TEST(AllocOutputs, OpenIGTLinkPublish) {
  if constexpr (!osteon::kHaveOpenIGTLink) {
    GTEST_SKIP() << "built without OpenIGTLink (OSTEON_WITH_OPENIGTLINK=OFF)";
  } else {
    auto m = osteon::test::builtin_model();
    auto out = osteon::make_openigtlink_output({.port = 0}, m->bone_names);
    ASSERT_TRUE(out) << out.error().message;
    ASSERT_TRUE((*out)->start());
    EXPECT_EQ(run_cycles(**out), 0u);
    (*out)->stop();
  }
}

}  // namespace
