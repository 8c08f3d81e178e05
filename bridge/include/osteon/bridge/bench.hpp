#pragma once
// `osteon bench`: the loop's wake-up latency against a bare clock_nanosleep loop (the
// cyclictest method: each wakes at absolute times one period apart and measures how late it
// woke), measured in the same run, alternating one-second chunks so both see the same machine;
// and the time from a reading's arrival to its pose being handed to the outputs.
#include <osteon/bridge/bridge.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace osteon {

struct LatencySummary {
  std::size_t samples = 0;
  std::int64_t p50 = 0, p99 = 0, p999 = 0, max = 0;  // ns
};
// Exact percentiles (nearest rank) of `ns` (sorted in place).
[[nodiscard]] LatencySummary summarize(std::vector<std::int64_t>& ns);

struct BenchOptions {
  double seconds = 10.0;  // of each loop
  double rate_hz = 1000.0;
  int priority = 80;      // SCHED_FIFO for both loops (0: the normal scheduler)
  double chunk_seconds = 1.0;
};

struct BenchResult {
  BenchOptions options;
  bool realtime = false;  // SCHED_FIFO granted
  std::vector<std::string> warnings;
  std::vector<std::int64_t> bare, osteon, handoff;  // raw samples, ns (sorted)
  LatencySummary bare_s, osteon_s, handoff_s;
  std::uint64_t bare_overruns = 0, osteon_overruns = 0;
  [[nodiscard]] double p99_ratio() const noexcept {
    return bare_s.p99 > 0 ? static_cast<double>(osteon_s.p99) / static_cast<double>(bare_s.p99) : 0.0;
  }
};

// Runs both loops on `m` (usually the built-in demo mannequin) with `sinks`.
[[nodiscard]] BenchResult run_bench(Mannequin& m, std::span<PoseSink* const> sinks, const BenchOptions& options,
                                    const std::atomic<bool>& stop);

[[nodiscard]] std::string bench_text(const BenchResult& r);
[[nodiscard]] std::string bench_json(const BenchResult& r);
// The latency histogram, osteon's bars beside the bare loop's in each bin: log-spaced bins of
// wake-up latency (x), share of cycles on a log scale (y), p99 marked. Every bar is a
// <rect class="bar-bare|bar-osteon" data-lo-ns data-hi-ns data-count>.
[[nodiscard]] std::string bench_svg(const BenchResult& r);

}  // namespace osteon
