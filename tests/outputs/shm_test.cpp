// Shared memory, read by a C client (shm_client_reader.c, compiled as C99, linking only
// osteon::client): values, names, status codes, the ABI check, and reads concurrent with a
// writer thread that never mix two frames.
#include <osteon/outputs/shm.hpp>

#include "shm_client_reader.h"
#include "test_frames.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <thread>

namespace {

std::string unique_name(const char* stem) { return std::string(stem) + "-" + std::to_string(::getpid()); }

TEST(ShmOutput, TheCClientReadsTheLatestPose) {
  const auto name = unique_name("test-latest");
  auto out = osteon::make_shm_output({.name = name}, osteon::test::bone_names_n(13));
  ASSERT_TRUE(out) << out.error().message;
  ASSERT_TRUE((*out)->start());
  auto pose = std::make_unique<osteon_pose>();
  char names[OSTEON_MAX_BONES][OSTEON_BONE_NAME_SIZE] = {};
  std::uint32_t n = 0;
  EXPECT_EQ(osteon_test_read_once(name.c_str(), pose.get(), names, &n), OSTEON_ERR_NO_DATA);
  for (std::uint64_t s = 0; s < 5; ++s) EXPECT_TRUE((*out)->publish(osteon::test::numbered_frame(s, 13)));
  ASSERT_EQ(osteon_test_read_once(name.c_str(), pose.get(), names, &n), OSTEON_OK);
  ASSERT_EQ(n, 13u);
  const auto expected_names = osteon::test::bone_names_n(13);
  for (std::uint32_t i = 0; i < n; ++i) EXPECT_EQ(std::string(names[i]), expected_names[i]);
  const auto ref = osteon::test::numbered_frame(4, 13);
  EXPECT_EQ(pose->seq, 4u);
  EXPECT_EQ(pose->t_ns, ref.t_ns);
  EXPECT_EQ(pose->wall_ns_first, ref.wall_ns_first);
  ASSERT_EQ(pose->bone_count, 13u);
  for (std::size_t b = 0; b < 13; ++b) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(pose->bones[b].position[k], ref.bones[b].position[static_cast<std::size_t>(k)]);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(pose->bones[b].rotation[k], ref.bones[b].rotation[static_cast<std::size_t>(k)]);
    EXPECT_EQ(pose->bones[b].flags, ref.bones[b].flags);
  }
  EXPECT_EQ(pose->bones[13].position[0], 0.0);  // beyond the bone count: zero
  (*out)->stop();
  EXPECT_EQ(osteon_test_open_status(name.c_str()), OSTEON_ERR_NOT_FOUND);  // unlinked at stop
  EXPECT_EQ((*out)->counters().published, 5u);
}

TEST(ShmOutput, StatusCodes) {
  EXPECT_EQ(osteon_client_abi_version(), OSTEON_CLIENT_ABI_VERSION);
  EXPECT_EQ(osteon_test_open_status("no-such-segment-osteon-test"), OSTEON_ERR_NOT_FOUND);
  EXPECT_EQ(osteon_test_open_status("bad/name"), OSTEON_ERR_ARGUMENT);
  EXPECT_EQ(osteon_test_open_status(nullptr), OSTEON_ERR_ARGUMENT);
  osteon_pose p;
  EXPECT_EQ(osteon_client_read(nullptr, &p), OSTEON_ERR_ARGUMENT);
  EXPECT_STRNE(osteon_client_status_string(OSTEON_ERR_ABI_MISMATCH), "unknown status");
  // A segment that is not osteon's.
  const auto name = unique_name("test-foreign");
  const std::string path = "/osteon-" + name;
  const int fd = ::shm_open(path.c_str(), O_CREAT | O_RDWR, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::ftruncate(fd, 4096), 0);
  ::close(fd);
  EXPECT_EQ(osteon_test_open_status(name.c_str()), OSTEON_ERR_BAD_MAGIC);
  ::shm_unlink(path.c_str());
}

TEST(ShmOutput, TheClientRefusesAnotherAbiVersion) {
  const auto name = unique_name("test-abi");
  auto out = osteon::make_shm_output({.name = name}, osteon::test::bone_names_n(3));
  ASSERT_TRUE(out);
  ASSERT_TRUE((*out)->start());
  (*out)->publish(osteon::test::numbered_frame(1, 3));
  EXPECT_EQ(osteon_test_open_status(name.c_str()), OSTEON_OK);
  // Pretend a writer of ABI version 2.
  const std::string path = "/osteon-" + name;
  const int fd = ::shm_open(path.c_str(), O_RDWR, 0);
  ASSERT_GE(fd, 0);
  void* p = ::mmap(nullptr, sizeof(osteon_shm_segment), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ::close(fd);
  ASSERT_NE(p, MAP_FAILED);
  auto* seg = static_cast<osteon_shm_segment*>(p);
  EXPECT_EQ(seg->magic, OSTEON_SHM_MAGIC);
  seg->abi_version = OSTEON_CLIENT_ABI_VERSION + 1;
  EXPECT_EQ(osteon_test_open_status(name.c_str()), OSTEON_ERR_ABI_MISMATCH);
  EXPECT_NE(std::string(osteon_client_status_string(OSTEON_ERR_ABI_MISMATCH)).find("ABI"), std::string::npos);
  ::munmap(p, sizeof(osteon_shm_segment));
  (*out)->stop();
}

TEST(ShmOutput, ConcurrentReadsNeverMixTwoFrames) {
  const auto name = unique_name("test-concurrent");
  constexpr std::size_t kBones = 64;  // the largest frame: the longest write window
  auto out = osteon::make_shm_output({.name = name}, osteon::test::bone_names_n(kBones));
  ASSERT_TRUE(out) << out.error().message;
  ASSERT_TRUE((*out)->start());
  (*out)->publish(osteon::test::numbered_frame(0, kBones));
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> written{0};
  // The writer: bursts of back-to-back writes (far faster than a 1 kHz loop) with short pauses.
  std::thread writer([&] {
    std::uint64_t s = 1;
    auto f = std::make_unique<osteon::PoseFrame>();
    while (!done.load(std::memory_order_relaxed)) {
      *f = osteon::test::numbered_frame(s, kBones);
      (*out)->publish(*f);
      if (++s % 4 == 0) std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
    written = s;
  });
  osteon_test_stats st{};
  const int rc = osteon_test_read_concurrently(name.c_str(), 20'000, &st);
  done = true;
  writer.join();
  ASSERT_EQ(rc, OSTEON_OK);
  EXPECT_EQ(st.inconsistent, 0);
  EXPECT_EQ(st.backwards, 0);
  EXPECT_EQ(st.no_data, 0);
  EXPECT_GT(st.ok, 0);
  EXPECT_EQ(st.ok + st.busy, 20'000);
  std::printf("[shm concurrent] %ld consistent reads, %ld busy, %llu torn attempts retried, seq %llu..%llu of %llu\n",
              st.ok, st.busy, static_cast<unsigned long long>(st.torn), static_cast<unsigned long long>(st.first_seq),
              static_cast<unsigned long long>(st.last_seq), static_cast<unsigned long long>(written.load()));
  (*out)->stop();
}

TEST(ShmOutput, PublishBeforeStartIsDropped) {
  auto out = osteon::make_shm_output({.name = unique_name("test-early")}, osteon::test::bone_names_n(2));
  ASSERT_TRUE(out);
  EXPECT_FALSE((*out)->publish(osteon::test::numbered_frame(0, 2)));
  EXPECT_EQ((*out)->counters().dropped, 1u);
}

// stop() while a writer thread is inside publish() (a cycle racing the shutdown): the unmap
// belongs to the output's destruction, so the writer never touches unmapped memory (before,
// stop() unmapped and this crashed with SIGSEGV); after stop() publishing is dropped and
// counted, the name is gone, and a reader that had the segment open still reads a whole pose.
TEST(ShmOutput, StopWhileAWriterPublishesNeverUnmapsUnderIt) {
  for (int round = 0; round < 40; ++round) {
    const auto name = unique_name("test-stop-race") + "-" + std::to_string(round);
    auto out = osteon::make_shm_output({.name = name, .lock_memory = false}, osteon::test::bone_names_n(64));
    ASSERT_TRUE(out) << out.error().message;
    ASSERT_TRUE((*out)->start());
    const osteon::PoseFrame frame = osteon::test::numbered_frame(7, 64);
    std::atomic<bool> go{false}, quit{false};
    std::atomic<std::uint64_t> calls{0};
    std::thread writer([&] {
      while (!quit.load(std::memory_order_relaxed)) {
        (void)(*out)->publish(frame);
        calls.fetch_add(1, std::memory_order_relaxed);
        go.store(true, std::memory_order_relaxed);
      }
    });
    while (!go.load()) std::this_thread::yield();
    const std::uint64_t before = calls.load();
    while (calls.load() < before + 50) std::this_thread::yield();  // mid-stream
    (*out)->stop();
    const std::uint64_t at_stop = calls.load();
    while (calls.load() < at_stop + 50) std::this_thread::yield();  // publishing on after stop
    quit.store(true);
    writer.join();
    EXPECT_EQ(osteon_test_open_status(name.c_str()), OSTEON_ERR_NOT_FOUND);
    const auto c = (*out)->counters();
    EXPECT_GE(c.dropped, 49u);  // at least every call that began after stop() returned
    EXPECT_EQ(c.published + c.dropped, calls.load());
    EXPECT_FALSE((*out)->start());  // a stopped output does not start again
    (*out)->stop();                 // idempotent
  }
}

}  // namespace
