// The loop's own thread: it starts with every asynchronous signal blocked (no handler ever runs
// on the real-time thread; `osteon run` takes SIGINT/SIGTERM/SIGHUP from a signalfd on its main
// thread), the synchronous ones (a fault, the seccomp trap) deliverable; and the on_loop_thread
// hooks run on it before its first cycle and after its last.
#include <osteon/bridge/pipeline.hpp>
#include <osteon/hil_mocks/simulated_mannequin.hpp>

#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

TEST(PipelineLoopThread, StartsWithAsynchronousSignalsBlockedAndTheSynchronousOnesOpen) {
  std::ifstream in(std::filesystem::path(OSTEON_SOURCE_DIR) / "tests/data/mannequins/can.toml", std::ios::binary);
  const std::string kConfig{std::istreambuf_iterator<char>(in), {}};
  auto sim = osteon::SimulatedMannequin::create(kConfig, "loop.toml");
  ASSERT_TRUE(sim) << sim.error().message;
  auto p = osteon::Pipeline::parse(kConfig, "loop.toml", ".", sim->get());
  ASSERT_TRUE(p) << p.error().message;
  sigset_t seen;
  sigemptyset(&seen);
  std::atomic<bool> started{false}, stopped{false};
  std::atomic<std::uint64_t> cycles_at_start{~0ull};
  ASSERT_TRUE((*p)->on_loop_thread(
      [&] {
        pthread_sigmask(SIG_BLOCK, nullptr, &seen);
        cycles_at_start.store((*p)->stats().cycles.load());
        started.store(true);
      },
      [&] { stopped.store(true); }));
  osteon::LoopOptions lo;
  lo.priority = 0;
  lo.lock_memory = false;
  ASSERT_TRUE((*p)->start(lo, 20));
  ASSERT_TRUE((*p)->wait(10'000));
  (*p)->stop();
  ASSERT_TRUE(started.load());
  EXPECT_TRUE(stopped.load());
  EXPECT_EQ(cycles_at_start.load(), 0u);  // before the first cycle
  EXPECT_EQ((*p)->stats().cycles.load(), 20u);
  for (int sig : {SIGHUP, SIGINT, SIGTERM, SIGUSR1, SIGUSR2, SIGALRM, SIGCHLD, SIGPIPE})
    EXPECT_EQ(sigismember(&seen, sig), 1) << "signal " << sig << " not blocked on the real-time thread";
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGSYS})
    EXPECT_EQ(sigismember(&seen, sig), 0) << "synchronous signal " << sig << " blocked (it would kill instead)";
  // The caller's own mask is as it was.
  sigset_t mine;
  pthread_sigmask(SIG_BLOCK, nullptr, &mine);
  EXPECT_EQ(sigismember(&mine, SIGUSR1), 0);
  EXPECT_FALSE((*p)->on_loop_thread([] {}));  // before start() only
}

}  // namespace
