// The UDP pose stream, read back by a plain socket and decoded by the offsets of
// docs/udp-pose-stream.md (an independent decoder: no osteon code).
#include <osteon/outputs/udp.hpp>

#include "test_frames.hpp"
#include "udp_reader.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <bit>
#include <cstring>

namespace {
using namespace osteon::test::udp;

TEST(UdpPoseStream, PacketsDecodeByTheDocumentedOffsets) {
  Receiver rx;
  auto out = osteon::make_udp_output({.host = "127.0.0.1", .port = rx.port}, osteon::test::bone_names_n(13));
  ASSERT_TRUE(out) << out.error().message;
  ASSERT_TRUE((*out)->start());
  for (std::uint64_t s = 0; s < 20; ++s) EXPECT_TRUE((*out)->publish(osteon::test::numbered_frame(s, 13)));
  for (std::uint64_t s = 0; s < 20; ++s) {
    Packet p;
    ASSERT_TRUE(rx.receive(p)) << "packet " << s;
    EXPECT_STREQ(p.magic, "OSTP");
    EXPECT_EQ(p.version, 1);
    EXPECT_EQ(p.record_size, 64);
    EXPECT_EQ(p.seq, s);  // loopback keeps the order
    EXPECT_EQ(p.t_ns, static_cast<std::int64_t>(s) * 1'000'000);
    EXPECT_EQ(p.wall_ns_first, 1'700'000'000'000'000'000);
    ASSERT_EQ(p.bone_count, 13u);
    EXPECT_EQ(p.flags, 1);  // numbered frames have flagged bones
    const auto ref = osteon::test::numbered_frame(s, 13);
    for (std::size_t b = 0; b < 13; ++b) {
      EXPECT_EQ(p.bones[b].id, b);
      for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(p.bones[b].position[k], ref.bones[b].position[k]);
      for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(p.bones[b].rotation[k], ref.bones[b].rotation[k]);
      EXPECT_EQ(p.bones[b].flags, ref.bones[b].flags);
    }
  }
  (*out)->stop();
  const auto c = (*out)->counters();
  EXPECT_EQ(c.published, 20u);
  EXPECT_EQ(c.sent, 20u);
  EXPECT_EQ(c.send_errors, 0u);
}

TEST(UdpPoseStream, RealValuesAndTheRate) {
  Receiver rx;
  auto out = osteon::make_udp_output({.port = rx.port, .rate_hz = 250.0}, osteon::test::bone_names_n(2));
  ASSERT_TRUE(out);
  ASSERT_TRUE((*out)->start());
  osteon::PoseFrame f = osteon::test::numbered_frame(0, 2);
  f.bones[0].position = {0.1, -0.2, 1e-300};
  f.bones[0].rotation = {0.70710678118654757, 0.0, -0.70710678118654757, 0.0};
  f.bones[0].flags = 0;
  f.bones[1].flags = 0;
  for (std::uint64_t s = 0; s < 100; ++s) {  // 100 ms at 1 kHz: 25 packets at 250 Hz
    f.seq = s;
    f.t_ns = static_cast<std::int64_t>(s) * 1'000'000;
    (*out)->publish(f);
  }
  for (int i = 0; i < 25; ++i) {
    Packet p;
    ASSERT_TRUE(rx.receive(p));
    EXPECT_EQ(p.seq, static_cast<std::uint64_t>(4 * i));
    EXPECT_EQ(p.flags, 0);
    EXPECT_EQ(p.bones[0].position[0], 0.1);
    EXPECT_EQ(p.bones[0].position[1], -0.2);
    EXPECT_EQ(p.bones[0].position[2], 1e-300);
    EXPECT_EQ(p.bones[0].rotation[2], -0.70710678118654757);
  }
  (*out)->stop();
  EXPECT_EQ((*out)->counters().decimated, 75u);
}

TEST(UdpPoseStream, EncoderRefusesASmallBuffer) {
  std::vector<std::byte> small(100);
  EXPECT_EQ(osteon::encode_udp_pose_packet(osteon::test::numbered_frame(1, 13), small), 0u);
  std::vector<std::byte> big(osteon::udp_packet_size(13));
  EXPECT_EQ(osteon::encode_udp_pose_packet(osteon::test::numbered_frame(1, 13), big), 40u + 13u * 64u);
}

}  // namespace
