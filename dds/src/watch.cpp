// osteon watch: every mannequin on a domain, from osteon/skeleton (README, "DDS").
#include <osteon/dds/dds.hpp>

#include "dds_util.hpp"

#include <osteon/rt_core/clock.hpp>
#include <osteon/rt_core/step.hpp>

#include <dds/dds.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "Skeleton.h"

#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace osteon {

namespace {

struct Seen {
  std::uint64_t samples = 0;         // since the last refresh
  std::uint64_t seq = 0;
  std::int64_t wall_ns = 0;
  double latency_sum_ms = 0;         // since the last refresh
  double latency_ms = 0;             // mean over the last refresh's samples
  std::uint32_t stale = 0, clamped = 0, deadlines_missed = 0;
  bool alive = true;
  double rate_hz = 0;
};

struct WatchState {
  std::mutex mutex;
  std::map<std::string, Seen> seen;
};

// Cyclone's receive thread: take every sample (and every instance state change).
void on_data(dds_entity_t reader, void* arg) {
  auto* st = static_cast<WatchState*>(arg);
  constexpr int kMax = 16;
  void* samples[kMax] = {};
  dds_sample_info_t infos[kMax];
  const std::int64_t now = realtime_ns();
  for (int round = 0; round < 64; ++round) {
    const dds_return_t n = dds_take(reader, samples, infos, kMax, kMax);  // loaned
    if (n <= 0) break;
    {
      std::lock_guard lock(st->mutex);
      for (int i = 0; i < n; ++i) {
        const auto* s = static_cast<const osteon_msg_Skeleton*>(samples[i]);
        Seen& e = st->seen[std::string(s->mannequin_id)];  // (an invalid sample carries the key)
        e.alive = infos[i].instance_state == DDS_IST_ALIVE;
        if (!infos[i].valid_data) continue;
        ++e.samples;
        e.seq = s->seq;
        e.wall_ns = s->wall_ns;
        e.latency_sum_ms += static_cast<double>(now - s->wall_ns) * 1e-6;
        e.deadlines_missed = s->deadlines_missed;
        e.stale = e.clamped = 0;
        for (std::uint32_t b = 0; b < s->bones._length; ++b) {
          e.stale += (s->bones._buffer[b].flags & kBoneStale) != 0 ? 1u : 0u;
          e.clamped += (s->bones._buffer[b].flags & kBoneClamped) != 0 ? 1u : 0u;
        }
      }
    }
    dds_return_loan(reader, samples, n);
  }
}

}  // namespace

Result<void> run_watch(const WatchOptions& o, const std::atomic<bool>& stop) {
  detail::DdsEntity pp;
  pp.reset(dds_create_participant(o.domain, nullptr, nullptr));
  if (!pp) return fail(ErrorKind::io, fmt::format("osteon watch: cannot create a participant on domain {}", o.domain));
  const detail::DdsQos sub_qos;
  if (o.partition.empty()) {
    const char* every[] = {"", "*"};  // the default partition and every named one
    dds_qset_partition(sub_qos.get(), 2, every);
  } else {
    dds_qset_partition1(sub_qos.get(), o.partition.c_str());
  }
  const dds_entity_t sub = dds_create_subscriber(pp.get(), sub_qos.get(), nullptr);
  const auto qos = detail::skeleton_reader_qos();
  const dds_entity_t topic = dds_create_topic(pp.get(), &osteon_msg_Skeleton_desc, kDdsSkeletonTopic, nullptr, nullptr);
  if (sub < 0 || topic < 0) return fail(ErrorKind::io, "osteon watch: cannot create the subscriber / topic");
  WatchState st;
  dds_listener_t* l = dds_create_listener(&st);
  dds_lset_data_available(l, on_data);
  const dds_entity_t reader = dds_create_reader(sub, topic, qos.get(), l);
  dds_delete_listener(l);
  if (reader < 0) return fail(ErrorKind::io, std::string("osteon watch: cannot create the reader: ") + dds_strretcode(reader));

  const bool tty = !o.json && isatty(STDOUT_FILENO) != 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto last = t0;
  std::uint64_t refresh = 0;
  while (!stop.load()) {
    const auto due = last + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(o.refresh_s));
    while (std::chrono::steady_clock::now() < due && !stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    last = now;
    ++refresh;
    const double t = std::chrono::duration<double>(now - t0).count();
    std::string out;
    {
      std::lock_guard lock(st.mutex);
      if (!o.json) {
        out += tty ? "\33[H\33[2J" : "";
        out += fmt::format("osteon watch: domain {}, partition {}, {:.1f} s, {} mannequin(s)\n", o.domain,
                           o.partition.empty() ? "*" : o.partition, t, st.seen.size());
        out += fmt::format("{:<20} {:>9} {:>11} {:>6} {:>8} {:>10} {:>6}\n", "id", "rate_hz", "latency_ms", "stale",
                           "clamped", "deadlines", "alive");
      }
      for (auto& [id, e] : st.seen) {
        e.rate_hz = dt > 0 ? static_cast<double>(e.samples) / dt : 0.0;
        if (e.samples > 0) e.latency_ms = e.latency_sum_ms / static_cast<double>(e.samples);
        if (o.json) {
          out += nlohmann::json{{"refresh", refresh},         {"t_s", t},
                                {"id", id},                   {"rate_hz", e.rate_hz},
                                {"latency_ms", e.latency_ms}, {"stale", e.stale},
                                {"clamped", e.clamped},       {"deadlines_missed", e.deadlines_missed},
                                {"alive", e.alive},           {"seq", e.seq}}
                     .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
          out += "\n";
        } else {
          out += fmt::format("{:<20} {:>9.1f} {:>11.3f} {:>6} {:>8} {:>10} {:>6}\n", id, e.rate_hz, e.latency_ms, e.stale,
                             e.clamped, e.deadlines_missed, e.alive ? "yes" : "NO");
        }
        e.samples = 0;
        e.latency_sum_ms = 0;
      }
    }
    std::fwrite(out.data(), 1, out.size(), stdout);
    std::fflush(stdout);
    if (o.seconds > 0 && t >= o.seconds) break;
  }
  dds_set_listener(reader, nullptr);
  return {};
}

}  // namespace osteon
