// The common parts: fill_pose_frame, PoseFrameSource, RateDecimator, the ring's drop counter,
// OutputSet, and the factories' refusals.
#include <osteon/outputs/openigtlink.hpp>
#include <osteon/outputs/pose_lines.hpp>
#include <osteon/outputs/shm.hpp>
#include <osteon/outputs/udp.hpp>

#include "../rt_core/test_model.hpp"
#include "test_frames.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

namespace {

TEST(PoseFrame, FillCopiesEveryBoneOfTheModel) {
  auto m = osteon::test::builtin_model(0.01);
  auto st = std::make_unique<osteon::PoseState>(*m);
  st->bones[3].flags = osteon::kBoneStale | osteon::kBoneFaulted;
  auto f = std::make_unique<osteon::PoseFrame>();
  osteon::fill_pose_frame(*m, *st, 7, 123, 100, 555, *f);
  EXPECT_EQ(f->seq, 7u);
  EXPECT_EQ(f->t_ns, 123);
  EXPECT_EQ(f->wall_ns(), 555 + 23);
  ASSERT_EQ(f->bone_count, m->bone_count);
  for (std::size_t i = 0; i < m->bone_count; ++i) {
    EXPECT_EQ(f->bones[i].position[0], st->bones[i].position.x);
    EXPECT_EQ(f->bones[i].position[2], st->bones[i].position.z);
    EXPECT_EQ(f->bones[i].rotation[0], st->bones[i].orientation.w);
    EXPECT_EQ(f->bones[i].rotation[3], st->bones[i].orientation.z);
    EXPECT_EQ(f->bones[i].position[1], m->rest_world_position[i].y);  // neutral pose = rest
  }
  EXPECT_EQ(f->bones[3].flags, osteon::kBoneStale | osteon::kBoneFaulted);
}

TEST(PoseFrame, SourceNumbersFramesAndKeepsTheFirstTimes) {
  auto m = osteon::test::builtin_model();
  auto st = std::make_unique<osteon::PoseState>(*m);
  osteon::PoseFrameSource src;
  auto f = std::make_unique<osteon::PoseFrame>();
  src.fill(*m, *st, 5'000, *f);
  const auto wall = f->wall_ns_first;
  EXPECT_GT(wall, 0);
  EXPECT_EQ(f->seq, 0u);
  src.fill(*m, *st, 6'000, *f);
  EXPECT_EQ(f->seq, 1u);
  EXPECT_EQ(f->t_ns_first, 5'000);
  EXPECT_EQ(f->wall_ns_first, wall);
  EXPECT_EQ(f->wall_ns(), wall + 1'000);
}

TEST(RateDecimator, SixtyHertzFromAKilohertzLoop) {
  osteon::RateDecimator d(60.0);
  int kept = 0;
  for (int i = 0; i < 1000; ++i) kept += d.accept(static_cast<std::int64_t>(i) * 1'000'000) ? 1 : 0;
  EXPECT_EQ(kept, 60);
  osteon::RateDecimator all(0.0);
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(all.accept(i));
}

TEST(RateDecimator, AGapRestartsTheSchedule) {
  osteon::RateDecimator d(100.0);  // 10 ms
  EXPECT_TRUE(d.accept(0));
  EXPECT_FALSE(d.accept(5'000'000));
  EXPECT_TRUE(d.accept(10'000'000));
  EXPECT_TRUE(d.accept(1'000'000'000));   // after a gap: once, not a burst
  EXPECT_FALSE(d.accept(1'001'000'000));
  EXPECT_TRUE(d.accept(1'010'000'000));
}

TEST(OutputCounters, AFullRingCountsDrops) {
  const auto path = std::filesystem::temp_directory_path() / ("osteon-drops-" + std::to_string(::getpid()) + ".jsonl");
  auto out = osteon::make_pose_lines_output({.path = path.string(), .ring_capacity = 4}, osteon::test::bone_names_n(2));
  ASSERT_TRUE(out) << out.error().message;
  auto& o = **out;
  // Before start() nothing drains the ring: 4 fit, 6 are dropped.
  for (std::uint64_t s = 0; s < 10; ++s) o.publish(osteon::test::numbered_frame(s, 2));
  auto c = o.counters();
  EXPECT_EQ(c.published, 4u);
  EXPECT_EQ(c.dropped, 6u);
  ASSERT_TRUE(o.start());
  EXPECT_TRUE(osteon::test::wait_for([&] { return o.counters().sent == 4; }));
  o.stop();
  std::ifstream in(path);
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) ++lines;
  EXPECT_EQ(lines, 4);
  std::filesystem::remove(path);
}

TEST(OutputSet, StartsPublishesAndStopsEveryOutput) {
  const auto dir = std::filesystem::temp_directory_path();
  const auto p1 = dir / ("osteon-set1-" + std::to_string(::getpid()) + ".jsonl");
  const auto p2 = dir / ("osteon-set2-" + std::to_string(::getpid()) + ".jsonl");
  osteon::OutputSet set;
  set.add(*osteon::make_pose_lines_output({.path = p1.string()}, osteon::test::bone_names_n(3)));
  set.add(*osteon::make_pose_lines_output({.path = p2.string(), .rate_hz = 100.0}, osteon::test::bone_names_n(3)));
  ASSERT_TRUE(set.start());
  for (std::uint64_t s = 0; s < 50; ++s) set.publish(osteon::test::numbered_frame(s, 3));
  set.stop();  // sends what is queued
  EXPECT_EQ(set.outputs()[0]->counters().sent, 50u);
  EXPECT_EQ(set.outputs()[1]->counters().sent, 5u);  // 10 ms period over 50 ms
  EXPECT_EQ(set.outputs()[1]->counters().decimated, 45u);
  std::filesystem::remove(p1);
  std::filesystem::remove(p2);
}

TEST(OutputSet, AFailingStartStopsTheOthers) {
  osteon::OutputSet set;
  const auto p = std::filesystem::temp_directory_path() / ("osteon-set3-" + std::to_string(::getpid()) + ".jsonl");
  set.add(*osteon::make_pose_lines_output({.path = p.string()}, osteon::test::bone_names_n(1)));
  set.add(*osteon::make_pose_lines_output({.path = "/nonexistent-dir/x.jsonl"}, osteon::test::bone_names_n(1)));
  auto r = set.start();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/nonexistent-dir/x.jsonl"), std::string::npos) << r.error().message;
  std::filesystem::remove(p);
}

TEST(OutputFactories, RefuseBadOptions) {
  EXPECT_FALSE(osteon::make_pose_lines_output({}, {}));
  EXPECT_FALSE(osteon::make_udp_output({.port = 0}, {}));
  EXPECT_FALSE(osteon::make_shm_output({.name = "a/b"}, {}));
  EXPECT_FALSE(osteon::make_shm_output({.name = "ok"}, {std::string(40, 'x')}));
  auto igtl = osteon::make_openigtlink_output({}, {std::string(21, 'x')});
  EXPECT_FALSE(igtl);
  if (!osteon::kHaveOpenIGTLink) {
    auto none = osteon::make_openigtlink_output({}, {"hips"});
    ASSERT_FALSE(none);
    EXPECT_NE(none.error().message.find("OSTEON_WITH_OPENIGTLINK=OFF"), std::string::npos);
  }
}

}  // namespace
