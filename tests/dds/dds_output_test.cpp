// The DDS output's thread in process (its TSan test: DdsOutputThread.*): the pipeline's loop
// fills the cycle's snapshot while the output thread takes it from its own triple buffer and
// writes; a reader on another participant of this process checks the last sample against the
// pipeline's own final state, bit for bit. (main() in dds_test.cpp: own network namespace.)
#include <osteon/bridge/pipeline.hpp>
#include <osteon/dds/dds.hpp>
#include <osteon/hil_mocks/mock_mannequin_transports.hpp>

#include "Skeleton.h"

#include <dds/dds.h>
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace {

TEST(DdsOutputThread, WritesTheCycleSnapshotsWhileTheLoopRuns) {
  osteon::MockMannequinTransports transports;
  auto p = osteon::Pipeline::parse(osteon::demo_config_text(), "<built-in demo>", ".", &transports);
  ASSERT_TRUE(p) << p.error().message;
  auto reader = (*p)->add_snapshot_reader();
  ASSERT_TRUE(reader);
  osteon::DdsOptions o;
  o.mannequin_id = "tsan";
  o.loop_rate_hz = 1000.0;
  auto out = osteon::DdsOutput::create(o, (*p)->model(), **reader);
  ASSERT_TRUE(out) << out.error().message;
  // The reader: osteon/skeleton, best effort, the newest sample per mannequin.
  const dds_entity_t pp = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  const dds_entity_t topic = dds_create_topic(pp, &osteon_msg_Skeleton_desc, osteon::kDdsSkeletonTopic, q, nullptr);
  const dds_entity_t rd = dds_create_reader(pp, topic, q, nullptr);
  dds_delete_qos(q);
  ASSERT_GT(rd, 0);
  ASSERT_TRUE((*out)->start());
  osteon::LoopOptions lo;
  lo.rate_hz = 1000.0;
  lo.priority = 0;
  lo.lock_memory = false;
  const std::uint64_t cycles = 1500;
  ASSERT_TRUE((*p)->start(lo, cycles));
  std::uint64_t taken = 0, last_seq = 0;
  osteon_msg_Skeleton last{};
  std::vector<osteon_msg_BonePose> bones(64);
  auto take = [&] {
    void* s[1] = {};
    dds_sample_info_t info[1];
    const dds_return_t n = dds_take(rd, s, info, 1, 1);
    if (n == 1 && info[0].valid_data) {
      const auto* k = static_cast<const osteon_msg_Skeleton*>(s[0]);
      EXPECT_GT(k->seq, last_seq);
      last_seq = k->seq;
      last = *k;
      std::copy_n(k->bones._buffer, std::min<std::uint32_t>(k->bones._length, 64), bones.begin());
      ++taken;
    }
    if (n > 0) dds_return_loan(rd, s, n);
  };
  while ((*p)->running()) {
    take();
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  (*p)->stop();
  // The output writes the last one (bounded: 2 s; under ThreadSanitizer it takes a while).
  for (int i = 0; i < 400; ++i) {
    const auto k = (*out)->counters();
    if (k.published + k.skipped + k.decimated >= cycles) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  (*out)->stop();
  take();
  const auto c = (*out)->counters();
  EXPECT_EQ(c.write_errors, 0u);
  EXPECT_EQ(c.published + c.skipped + c.decimated, cycles) << c.published << " " << c.skipped;
  EXPECT_GT(taken, 100u);
  ASSERT_EQ(last.seq, cycles) << "the last cycle's sample";
  EXPECT_STREQ(last.mannequin_id, "tsan");
  ASSERT_EQ(last.bones._length, (*p)->model().bone_count);
  const auto& st = (*p)->state();
  for (std::size_t b = 0; b < (*p)->model().bone_count; ++b) {
    EXPECT_EQ(bones[b].position[0], st.bones[b].position.x) << b;
    EXPECT_EQ(bones[b].position[1], st.bones[b].position.y) << b;
    EXPECT_EQ(bones[b].position[2], st.bones[b].position.z) << b;
    EXPECT_EQ(bones[b].orientation[0], st.bones[b].orientation.w) << b;
    EXPECT_EQ(bones[b].orientation[3], st.bones[b].orientation.z) << b;
  }
  dds_delete(pp);
}

}  // namespace
