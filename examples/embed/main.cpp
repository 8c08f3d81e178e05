// osteon-embed-example --cycles N [--poses FILE] [--own-thread]
//
// A simulator's process embedding osteon: loads the built-in demo mannequin (the generic
// skeleton driven by the in-process mock mannequin, from osteon::hil_mocks' transport factory)
// into an osteon::Pipeline, runs N cycles and writes osteon's pose lines to FILE (or
// stdout). By default the host drives the cycles from its own loop, one call per simulated
// millisecond; --own-thread lets the pipeline run its real-time loop thread instead while this
// thread reads the latest cycle snapshot. Exit status: 0 ok, 2 bad usage or input, 1 failure.
#include <osteon/bridge/pipeline.hpp>
#include <osteon/hil_mocks/mock_mannequin_transports.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

int main(int argc, char** argv) {
  long cycles = -1;
  std::string poses = "/dev/stdout";
  bool own_thread = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--cycles" && i + 1 < argc) {
      char* end = nullptr;
      cycles = std::strtol(argv[++i], &end, 10);
      if (end == nullptr || *end != '\0') cycles = -1;
    } else if (a == "--poses" && i + 1 < argc) {
      poses = argv[++i];
    } else if (a == "--own-thread") {
      own_thread = true;
    } else {
      cycles = -1;
      break;
    }
  }
  if (cycles <= 0) {
    std::fprintf(stderr, "usage: osteon-embed-example --cycles N [--poses FILE] [--own-thread]\n");
    return 2;
  }
  // The demo mannequin's transports: kind = "mock" -> the mock mannequin in process.
  osteon::MockMannequinTransports transports;
  auto pipeline = osteon::Pipeline::parse(osteon::demo_config_text(), "<built-in demo>", ".", &transports);
  if (!pipeline) {
    std::fprintf(stderr, "osteon-embed-example: %s\n", pipeline.error().message.c_str());
    return 2;
  }
  auto& p = **pipeline;
  osteon::OutputFlags outputs;
  outputs.poses = poses;
  if (auto ok = p.add_outputs(outputs); !ok) {
    std::fprintf(stderr, "osteon-embed-example: %s\n", ok.error().message.c_str());
    return 2;
  }
  auto snapshot = std::make_unique<osteon::CycleSnapshot>();
  if (own_thread) {
    osteon::LoopOptions lo = p.mannequin().loop;
    lo.priority = 0;  // a host's thread: no SCHED_FIFO asked for here
    lo.lock_memory = false;
    if (auto ok = p.start(lo, static_cast<std::uint64_t>(cycles)); !ok) {
      std::fprintf(stderr, "osteon-embed-example: %s\n", ok.error().message.c_str());
      return 1;
    }
    while (!p.wait(100))
      if (p.latest(*snapshot))
        std::fprintf(stderr, "osteon-embed-example: cycle %llu\n", static_cast<unsigned long long>(snapshot->seq));
  } else {
    // The host's clock: simulated, 1 kHz, faster than real time: wait for the outputs' room so
    // that every cycle's pose line is written (a real-time host would not wait).
    const std::int64_t t0 = 1'000'000'000;
    for (std::int64_t k = 0; k < cycles; ++k) {
      p.wait_for_outputs();
      p.cycle(t0 + k * 1'000'000);
    }
  }
  p.stop();  // the pose-lines output writes what is queued
  if (!p.latest(*snapshot)) {
    std::fprintf(stderr, "osteon-embed-example: no cycle ran\n");
    return 1;
  }
  std::fprintf(stderr, "osteon-embed-example: %llu cycles, %u bones, %u channels (%u stale); %llu readings\n",
               static_cast<unsigned long long>(snapshot->seq), snapshot->bone_count, snapshot->channel_count,
               snapshot->stale_channels, static_cast<unsigned long long>(snapshot->loop.readings));
  return 0;
}
