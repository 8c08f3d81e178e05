#include "fault_campaign.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace osteon::faults {
namespace {

constexpr std::int64_t kMs = 1'000'000;

struct Rng {  // splitmix64: the same sequence on every platform and standard library
  std::uint64_t s;
  std::uint64_t next() noexcept {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  int range(int lo, int hi) noexcept { return lo + static_cast<int>(next() % static_cast<std::uint64_t>(hi - lo + 1)); }
};

bool is_hid(Fault f) noexcept { return f == Fault::hid_unplug || f == Fault::hid_corrupt || f == Fault::hid_drop; }
bool is_can(Fault f) noexcept {
  return f == Fault::can_drop || f == Fault::can_corrupt || f == Fault::can_duplicate || f == Fault::can_freeze ||
         f == Fault::can_delay || f == Fault::bus_off || f == Fault::quad_glitch || f == Fault::quad_illegal;
}

struct Injection {
  Fault kind;
  int start_ms = 0, end_ms = 0;  // state faults: on at start, off at end
  int amount = 0;                // counted faults: items affected
  std::size_t channel = 0;       // mannequin faults
  int value = 0;                 // bit, delay, status bits, forced count
  bool seen = false;             // the detection this kind should cause was observed
  bool delivered = false;        // the link was up at some cycle while it was on
  bool masked = false;           // another fault withheld its frames: it could not show
};

struct IntegrityCounts {
  std::uint64_t skipped = 0, corrupted = 0, repeated = 0;
};
struct Snapshot {
  IntegrityCounts can, hid;
  std::uint64_t hid_unknown_report = 0, quad_illegal = 0;
  MockFaultCounters bus, dev, lines;
  LinkCounters bus_link, dev_link;
};

// The decoders' counters from the sources' stats_json() (as `osteon run --stats`), the mocks'
// fault and link counters from the simulation; zero for a transport the layout does not have.
Snapshot snap(test::SimulatedPipeline& b) {
  Snapshot s;
  const auto integrity = [](const nlohmann::json& j) {
    return IntegrityCounts{j.at("skipped").get<std::uint64_t>(), j.at("corrupted").get<std::uint64_t>(),
                           j.at("repeated").get<std::uint64_t>()};
  };
  if (b.has("can")) {
    s.can = integrity(b.can_stats());
    s.bus = b.bus().link().fault_counters();
    s.bus_link = b.bus().counters();
  }
  if (b.has("hid")) {
    const auto h = b.hid_stats();
    s.hid = integrity(h);
    s.hid_unknown_report = h.at("unknown_report").get<std::uint64_t>();
    s.dev = b.hid().link().fault_counters();
    s.dev_link = b.hid().counters();
  }
  if (b.has("gpio")) {
    s.quad_illegal = b.quad_stats().at("illegal").get<std::uint64_t>();
    s.lines = b.lines().link().fault_counters();
  }
  return s;
}

// The readings span of Pipeline::cycle (bridge/pipeline.hpp): a cycle that filled it may have
// lost readings for want of room.
constexpr std::size_t kPipelineReadings = 1024;

// One run; returns "" when every check passed, else what failed.
std::string run_one(std::vector<Injection>& inj, test::Layout layout, int cycles, CampaignResult& total) {
  test::SimulatedPipeline b(layout);
  const SkeletonModel& model = b.model();
  const PoseState& state = b.state();
  const bool hid = b.has("hid");
  for (auto& j : inj)
    if (j.kind == Fault::out_of_range) {
      j.channel = b.channel(j.channel == 0 ? "knee_l" : "knee_r");
      j.value = 2048 + 4096 * 170 / 360;  // 170 deg: the knees stop at 150
    }
  const auto name = [&](std::size_t c) -> const std::string& { return model.channel_names[c]; };
  std::vector<double> rest_len(model.bone_count);
  for (std::size_t i = 0; i < model.bone_count; ++i) rest_len[i] = glm::length(model.rest_local_position[i]);
  int last_clear = 0;
  for (const auto& j : inj) last_clear = std::max(last_clear, j.end_ms);
  const int check_from = last_clear + 100;
  Snapshot before{};
  double worst_dev = 0.0;
  std::string worst_channel;
  for (int ms = 1; ms < cycles; ++ms) {
    const std::int64_t t = ms * kMs;
    if (ms == 150) before = snap(b);  // warmed up: counters from here on are the faults'
    for (auto& j : inj) {
      const bool on = ms == j.start_ms, off = ms == j.end_ms;
      switch (j.kind) {
        case Fault::can_drop: if (on) b.bus().link().drop_next(static_cast<std::uint32_t>(j.amount)); break;
        case Fault::can_corrupt: if (on) b.bus().link().corrupt_next(static_cast<std::uint32_t>(j.amount), static_cast<std::uint32_t>(j.value)); break;
        case Fault::can_duplicate: if (on) b.bus().link().duplicate_next(static_cast<std::uint32_t>(j.amount)); break;
        case Fault::can_freeze: if (on || off) b.bus().link().freeze(on); break;
        case Fault::can_delay: if (on || off) b.bus().link().delay(on ? j.value * kMs / 10 : 0); break;
        case Fault::bus_off: if (on) b.bus().bus_off(); if (off) b.bus().restart(); break;
        case Fault::status_bits: if (on || off) b.sim().set_status(name(j.channel), on ? static_cast<std::uint8_t>(j.value) : 0); break;
        case Fault::out_of_range: if (on || off) b.sim().force_count(name(j.channel), on ? j.value : -1); break;
        case Fault::sensor_freeze: if (on || off) b.sim().freeze_joint(name(j.channel), on, t); break;
        case Fault::hid_unplug: if (on) b.hid().unplug(); if (off) b.hid().replug(); break;
        case Fault::hid_corrupt: if (on) b.hid().link().corrupt_next(static_cast<std::uint32_t>(j.amount), static_cast<std::uint32_t>(j.value)); break;
        case Fault::hid_drop: if (on) b.hid().link().drop_next(static_cast<std::uint32_t>(j.amount)); break;
        case Fault::quad_glitch:
          if (ms >= j.start_ms && ms < j.start_ms + j.amount)
            b.lines().glitch(static_cast<std::uint16_t>(j.value), t - kMs + 123, 500);
          break;
        case Fault::quad_illegal:
          if (ms >= j.start_ms && ms < j.start_ms + j.amount) {
            const std::int64_t at = t - kMs + 311;
            b.lines().set_level(0, !b.lines().level(0), at);
            b.lines().set_level(1, !b.lines().level(1), at);
            b.lines().set_level(0, !b.lines().level(0), at + 1000);
            b.lines().set_level(1, !b.lines().level(1), at + 1000);
          }
          break;
      }
    }
    const auto w0 = std::chrono::steady_clock::now();
    const std::size_t readings = b.cycle(t);
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - w0).count();
    total.worst_cycle_us = std::max(total.worst_cycle_us, us);
    ++total.cycles;
    if (readings >= kPipelineReadings) return "reading span full at " + std::to_string(ms) + " ms";
    // Rigid and finite, every cycle.
    for (std::size_t i = 0; i < model.bone_count; ++i) {
      const auto& p = state.bones[i];
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(p.position[k])) return "pose not finite at " + std::to_string(ms) + " ms";
      if (std::abs(glm::length(p.orientation) - 1.0) > 1e-9) return "orientation not unit at " + std::to_string(ms) + " ms";
      const int parent = model.parent[i];
      if (parent >= 0) {
        const double len = glm::length(p.position - state.bones[static_cast<std::size_t>(parent)].position);
        if (std::abs(len - rest_len[i]) > 1e-9) return "bone length changed at " + std::to_string(ms) + " ms";
      }
    }
    // What the mannequin faults must cause while they are on.
    // (Observed until 40 ms after the end: a delayed link delivers them late; a fault whose
    // frames all fell into an outage (bus-off, unplug) cannot show and is not expected to.)
    const bool link_up = hid ? b.hid().state() == LinkState::up : b.bus().state() == LinkState::up;
    for (auto& j : inj) {
      if (ms >= j.start_ms && ms < j.end_ms && link_up) j.delivered = true;
      if (ms < j.start_ms + 2 || ms >= j.end_ms + 40) continue;
      if (j.kind == Fault::status_bits && state.counters.faulted_channels > 0) j.seen = true;
      if (j.kind == Fault::out_of_range && state.counters.clamped_dofs > 0) j.seen = true;
      if (ms >= j.end_ms) continue;
      if ((j.kind == Fault::bus_off || j.kind == Fault::hid_unplug) && j.end_ms - j.start_ms > 60 &&
          ms > j.start_ms + 55 && state.counters.stale_channels == 0)
        return std::string(fault_name(j.kind)) + ": channels not stale 55 ms into the outage";
    }
    // Recovered: the scripted motion within the resolution.
    if (ms >= check_from) {
      if (readings != b.full_readings())
        return std::to_string(readings) + " readings after recovery at " + std::to_string(ms) + " ms, expected " +
               std::to_string(b.full_readings());
      for (std::size_t c = 0; c < model.channel_count; ++c) {
        const auto& cs = state.channels[c];
        if (!cs.seen || t - cs.last_ns > 5 * kMs) return "channel " + name(c) + " not fresh after recovery at " + std::to_string(ms) + " ms";
        const double dev = std::abs(b.decoded(c) - b.script(c, cs.last_ns)) / b.resolution(c);
        if (dev > worst_dev) {
          worst_dev = dev;
          worst_channel = name(c);
        }
      }
    }
  }
  if (worst_dev > 0.5 + 1e-9)
    return "not recovered: " + worst_channel + " off by " + std::to_string(worst_dev) + " encoder steps";
  if (b.last_status() != StepStatus::ok) return "status not ok at the end";
  // Counted. In a combination, a fault whose frames another fault withheld or replaced at the
  // same time (bus-off, unplug, a frozen link, drops, corruption) may never show: it is counted
  // as masked, not as a failure. Alone, every fault must show, and exactly where it can.
  const Snapshot a = snap(b);
  const bool alone = inj.size() == 1;
  auto window_end = [&](const Injection& j) {
    switch (j.kind) {
      case Fault::can_drop: case Fault::can_corrupt: case Fault::can_duplicate: return j.start_ms + j.amount / 8 + 2;
      case Fault::hid_corrupt: case Fault::hid_drop: return j.start_ms + j.amount + 2;
      case Fault::quad_glitch: case Fault::quad_illegal: return j.start_ms + j.amount;
      default: return j.end_ms;
    }
  };
  auto suppresses = [](Fault f) {
    return f == Fault::bus_off || f == Fault::hid_unplug || f == Fault::can_freeze || f == Fault::can_drop ||
           f == Fault::can_corrupt || f == Fault::hid_corrupt || f == Fault::hid_drop;
  };
  for (auto& j : inj) {
    for (const auto& k : inj)
      if (&k != &j && suppresses(k.kind) &&
          k.start_ms < window_end(j) + 40 && window_end(k) + 40 > j.start_ms)
        j.masked = true;
    std::uint64_t got = 0, want = 1;
    bool exact = false;
    switch (j.kind) {
      case Fault::can_drop:
        got = a.can.skipped - before.can.skipped;
        want = static_cast<std::uint64_t>(j.amount), exact = alone;
        if (a.bus.dropped - before.bus.dropped != want) return "can_drop: the mock dropped " + std::to_string(a.bus.dropped - before.bus.dropped);
        break;
      case Fault::can_corrupt:
        got = a.can.corrupted - before.can.corrupted;
        want = static_cast<std::uint64_t>(j.amount), exact = alone;
        break;
      case Fault::can_duplicate:
        got = a.can.repeated - before.can.repeated;
        want = static_cast<std::uint64_t>(j.amount), exact = alone;
        break;
      case Fault::can_freeze: got = a.can.repeated - before.can.repeated; break;
      case Fault::can_delay: got = a.bus.delayed - before.bus.delayed; break;
      case Fault::bus_off: got = a.bus_link.errors - before.bus_link.errors; break;
      case Fault::hid_unplug: got = a.dev_link.reconnects - before.dev_link.reconnects; break;
      case Fault::hid_corrupt:  // a flip in the report id byte makes it an unknown report
        got = (a.hid.corrupted - before.hid.corrupted) + (a.hid_unknown_report - before.hid_unknown_report);
        want = static_cast<std::uint64_t>(j.amount), exact = alone;
        break;
      case Fault::hid_drop:
        got = a.hid.skipped - before.hid.skipped;
        want = static_cast<std::uint64_t>(j.amount), exact = alone;
        break;
      case Fault::quad_glitch:
        got = a.lines.glitches - before.lines.glitches;
        want = static_cast<std::uint64_t>(j.amount), exact = true;
        break;
      case Fault::quad_illegal:
        got = a.quad_illegal - before.quad_illegal;
        want = 2u * static_cast<std::uint64_t>(j.amount), exact = true;
        break;
      case Fault::status_bits:
      case Fault::out_of_range: got = j.seen || !j.delivered ? 1 : 0; break;
      case Fault::sensor_freeze: got = 1; break;  // valid frames: not detectable, by design
    }
    if (j.masked && (exact ? got != want : got < 1)) {
      j.seen = false;  // reported as masked
      continue;
    }
    j.masked = false;
    if (exact ? got != want : got < 1)
      return std::string(fault_name(j.kind)) + ": counted " + std::to_string(got) + ", injected " + std::to_string(want);
  }
  return {};
}

}  // namespace

const char* fault_name(Fault f) noexcept {
  static constexpr const char* names[kFaultKinds] = {
      "can_drop", "can_corrupt", "can_duplicate", "can_freeze", "can_delay", "bus_off", "status_bits",
      "out_of_range", "sensor_freeze", "hid_unplug", "hid_corrupt", "hid_drop", "quad_glitch", "quad_illegal"};
  return names[static_cast<int>(f)];
}

CampaignResult run_campaign(const CampaignOptions& o) {
  CampaignResult r;
  Rng rng{o.seed};
  std::vector<std::vector<Fault>> plan;
  for (int k = 0; k < kFaultKinds; ++k)
    for (int i = 0; i < o.runs_per_kind; ++i) plan.push_back({static_cast<Fault>(k)});
  for (int i = 0; i < o.combination_runs; ++i) {
    const bool hid = rng.range(0, 3) == 0;
    std::vector<Fault> pool;
    for (int k = 0; k < kFaultKinds; ++k) {
      const auto f = static_cast<Fault>(k);
      if (hid ? !is_can(f) : !is_hid(f)) pool.push_back(f);
    }
    const int n = rng.range(2, 3);
    std::vector<Fault> pick;
    while (static_cast<int>(pick.size()) < n) {
      const Fault f = pool[static_cast<std::size_t>(rng.range(0, static_cast<int>(pool.size()) - 1))];
      if (std::find(pick.begin(), pick.end(), f) == pick.end()) pick.push_back(f);
    }
    plan.push_back(pick);
  }
  const int latest_end = std::max(300, o.cycles - 250);  // leaves 100 ms settling + 150 ms checked
  for (const auto& kinds : plan) {
    const bool hid = std::any_of(kinds.begin(), kinds.end(), is_hid);
    std::vector<Injection> inj;
    for (Fault f : kinds) {
      Injection j;
      j.kind = f;
      j.start_ms = rng.range(200, std::min(400, latest_end - 100));
      j.end_ms = std::min(latest_end, j.start_ms + rng.range(5, 100));
      switch (f) {
        case Fault::can_drop: j.amount = rng.range(1, 48); break;  // <= 6 per message stream: a forward step <= 7
        case Fault::can_corrupt: j.amount = rng.range(1, 40); j.value = rng.range(0, 63); break;
        case Fault::can_duplicate: j.amount = rng.range(1, 40); break;
        case Fault::can_delay: j.value = rng.range(1, 300); break;  // 0.1 ms units: up to 30 ms
        case Fault::status_bits: j.channel = static_cast<std::size_t>(rng.range(0, 20)); j.value = rng.range(1, 3); break;
        case Fault::sensor_freeze: j.channel = static_cast<std::size_t>(rng.range(0, 20)); break;
        case Fault::hid_corrupt: j.amount = rng.range(1, 40); j.value = rng.range(0, 8 * 59 - 1); break;
        case Fault::hid_drop: j.amount = rng.range(1, 6); break;  // one stream: a forward step <= 7
        case Fault::quad_glitch: j.amount = rng.range(1, 5); j.value = rng.range(0, 1); break;
        case Fault::quad_illegal: j.amount = rng.range(1, 3); break;
        default: break;
      }
      inj.push_back(j);
    }
    const auto layout = hid ? test::Layout::hid : test::Layout::can_gpio;
    std::string why;
    for (auto& j : inj)
      if (j.kind == Fault::out_of_range) j.channel = static_cast<std::size_t>(rng.range(0, 1));  // knee_l, knee_r
    try {
      why = run_one(inj, layout, o.cycles, r);
    } catch (const std::exception& e) {
      why = std::string("exception: ") + e.what();
    }
    ++r.runs;
    std::string label;
    for (const auto& j : inj) label += (label.empty() ? "" : "+") + std::string(fault_name(j.kind));
    for (const auto& j : inj) {
      auto& k = r.kinds[j.kind];
      ++k.runs;
      if (why.empty() && j.masked) ++k.masked;
      if (why.empty()) ++k.passed;
      else k.failures.push_back(label + ": " + why);
    }
    if (why.empty()) ++r.passed;
    else r.failures.push_back("run " + std::to_string(r.runs) + " (" + label + "): " + why);
  }
  return r;
}

std::string format_table(const CampaignResult& r) {
  std::ostringstream s;
  s << "fault kind       runs  passed  masked  outcome\n";
  for (int k = 0; k < kFaultKinds; ++k) {
    const auto it = r.kinds.find(static_cast<Fault>(k));
    const int runs = it == r.kinds.end() ? 0 : it->second.runs;
    const int passed = it == r.kinds.end() ? 0 : it->second.passed;
    const int masked = it == r.kinds.end() ? 0 : it->second.masked;
    char line[128];
    std::snprintf(line, sizeof line, "%-16s %4d  %6d  %6d  %s\n", fault_name(static_cast<Fault>(k)), runs, passed, masked,
                  runs == passed ? "alive, bounded, counted, rigid, recovered" : "FAILED");
    s << line;
  }
  s << "runs " << r.runs << ", passed " << r.passed << ", cycles " << r.cycles << ", worst cycle wall time "
    << static_cast<long>(r.worst_cycle_us) << " us (informative)\n";
  for (const auto& f : r.failures) s << "  " << f << "\n";
  return s.str();
}

}  // namespace osteon::faults
