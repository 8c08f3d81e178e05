// osteon-mock-mannequin: the mock mannequin on real kernel interfaces (the hardware-in-the-loop
// VM, tests/hil), and the checker of what osteon made of it.
//
//   osteon-mock-mannequin drive CONFIG --log FILE --wait-for POSES [--can-down-at T --can-up-at T]
//                         [--hid-unplug-at T --hid-replug-at T] [--gpio-glitches N]
//       For each transport of CONFIG (osteon-mannequin/1): SocketCAN (classic or FD, through
//       osteon's own driver), a uhid device with the reference report descriptor, gpio-sim lines
//       driven as quadrature A/B/Z. The motion: kSegments held poses (segment 0 neutral), each held
//       kHoldS seconds, so that a pose line of osteon matches exactly one of them whatever the
//       (emulated, noisy) timing. Starts when POSES is non-empty (osteon runs); writes the
//       endpoints' names to stdout first ("ready"), what it did to --log (JSON).
//   osteon-mock-mannequin verify CONFIG --poses POSES --stats STATS --log LOG [--expect-fault]
//       Prints one "HIL-CHECK <name> PASS|FAIL <detail>" line per assertion and the measured
//       times; exit status 0 when all pass.
//   osteon-mock-mannequin exit CODE   x86-64: QEMU isa-debug-exit (port 0xf4): QEMU exits (CODE << 1) | 1.
//                                     aarch64: semihosting SYS_EXIT (ADP_Stopped_ApplicationExit):
//                                     QEMU exits CODE (needs -semihosting-config enable=on,userspace=on).
#include <osteon/bridge/bridge.hpp>
#include <osteon/rt_core/clock.hpp>

#include <osteon/drivers/socketcan.hpp>
#include <osteon/firmware_bridge/reference_protocol.hpp>
#include <osteon/hil_mocks/kernel_endpoints.hpp>
#include <osteon/hil_mocks/mock_mannequin.hpp>
#include <osteon/rt_core/step.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#if defined(__x86_64__) || defined(__i386__)
#include <sys/io.h>
#endif
#include <sys/stat.h>
#include <time.h>
#include <toml++/toml.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace osteon;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kSegments = 6;
double kHoldS = 0.4;  // --hold: seconds each pose is held (drive and verify must agree)
constexpr double kRampS = 0.12;  // a transition between two held poses
constexpr double kRateHz = 200.0;

std::int64_t mono_ns() { return osteon::monotonic_ns(); }

void sleep_until(std::int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// The held angle of one channel in segment k (segment 0: neutral). Deterministic, different per
// channel, within +-amplitude.
double segment_angle(int k, std::size_t channel, bool incremental) {
  if (k <= 0) return 0.0;
  // Incremental encoders: a few degrees, so that the paced edges of a transition (gpio_gap_us)
  // fit in a held segment.
  const double amp = incremental ? 3.0 * kDeg : 20.0 * kDeg;
  const double v = std::sin(1.7 * k + 0.9 * static_cast<double>(channel) + 0.3);
  // Incremental (knees, elbows: hinges clamped at 0): out and back to 0 in turn, so each return
  // crosses the index; segments alike in pose are told apart by their order (verify).
  if (incremental) return k % 2 == 1 ? amp * (0.5 + 0.5 * std::abs(v)) : 0.0;
  return amp * std::copysign(std::max(std::abs(v), 0.35), v);  // clearly away from neutral
}

struct TransportPlan {
  std::string kind;  // can, hid, gpio
  std::string interface;
  bool fd = false;
  std::uint16_t vendor = 0, product = 0;
  std::string chip;
  std::vector<std::uint16_t> channels;  // protocol order (can/hid), encoder order (gpio)
  struct Enc {
    std::uint16_t a, b, z;
  };
  std::vector<Enc> encoders;
};

struct Plan {
  std::unique_ptr<SkeletonModel> model;
  std::vector<TransportPlan> transports;
};

Result<Plan> load_plan(const std::string& config) {
  auto m = load_mannequin(config, false);
  if (!m) return std::unexpected(m.error());
  Plan p;
  p.model = std::move(m->model);
  toml::table doc;
  try {
    doc = toml::parse_file(config);
  } catch (const toml::parse_error& e) {
    return fail(ErrorKind::parse, std::string(e.description()));
  }
  const toml::array* ts = doc["transports"].as_array();
  if (ts == nullptr) return fail(ErrorKind::invalid, "no [[transports]]");
  for (const auto& n : *ts) {
    const toml::table& t = *n.as_table();
    TransportPlan tp;
    tp.kind = t["kind"].value_or(std::string());
    auto channels = [&]() {
      if (const toml::array* j = t["joints"].as_array()) {
        for (const auto& e : *j) tp.channels.push_back(static_cast<std::uint16_t>(*p.model->channel_index(*e.value<std::string>())));
      } else {
        for (std::size_t i = 0; i < std::min<std::size_t>(p.model->channel_count, kRefMaxJoints); ++i)
          tp.channels.push_back(static_cast<std::uint16_t>(i));
      }
    };
    if (tp.kind == "can") {
      tp.interface = t["interface"].value_or(std::string("vcan0"));
      tp.fd = t["fd"].value_or(false);
      channels();
    } else if (tp.kind == "hid") {
      unsigned v = 0, pr = 0;
      std::sscanf(t["device"].value_or(std::string("1209:0057")).c_str(), "%x:%x", &v, &pr);
      tp.vendor = static_cast<std::uint16_t>(v);
      tp.product = static_cast<std::uint16_t>(pr);
      channels();
    } else if (tp.kind == "gpio") {
      tp.chip = t["chip"].value_or(std::string("gpiochip0"));
      for (const auto& e : *t["encoders"].as_array()) {
        const toml::table& et = *e.as_table();
        tp.channels.push_back(static_cast<std::uint16_t>(*p.model->channel_index(*et["channel"].value<std::string>())));
        tp.encoders.push_back({static_cast<std::uint16_t>(et["a"].value_or(0)), static_cast<std::uint16_t>(et["b"].value_or(1)),
                               static_cast<std::uint16_t>(et["z"].value_or(2))});
      }
    } else {
      return fail(ErrorKind::invalid, fmt::format("transport kind '{}': not driven by the mock", tp.kind));
    }
    p.transports.push_back(std::move(tp));
  }
  return p;
}

// The mannequin of one transport: its channels' held poses as keyframes.
std::unique_ptr<MockMannequin> make_mannequin(const Plan& p, const TransportPlan& tp) {
  std::vector<JointScript> js;
  std::vector<EncoderModel> enc;
  for (std::uint16_t ch : tp.channels) {
    const auto& cal = p.model->channels[ch];
    const bool inc = cal.kind == ChannelKind::incremental;
    JointScript s;
    for (int k = 0; k < kSegments; ++k) {  // held, then a ramp of kRampS to the next
      const double a = segment_angle(k, ch, inc);
      s.keys.emplace_back(k == 0 ? 0.0 : k * kHoldS + kRampS, a);
      s.keys.emplace_back((k + 1) * kHoldS, a);
    }
    js.push_back(std::move(s));
    enc.push_back({cal.counts_per_rev, cal.zero_offset, cal.direction});
  }
  auto m = std::make_unique<MockMannequin>(Motion(std::move(js)), std::move(enc));
  if (tp.kind == "gpio")
    for (std::size_t j = 0; j < tp.encoders.size(); ++j)
      m->add_quadrature(j, tp.encoders[j].a, p.model->channels[tp.channels[j]].counts_per_rev);
  return m;
}

struct Args {
  std::string config, log, wait_for, poses, stats;
  double can_down = -1, can_up = -1, hid_unplug = -1, hid_replug = -1;
  int gpio_glitches = 0;
  // --can-error-storm N: at 1.0 s, N controller error frames (CAN_ERR_FLAG | CAN_ERR_CRTL, no
  // state bit: they change no link state) back to back on the mannequin's bus, beside its frames.
  int can_error_storm = 0;
  // --hid-flood N: at 1.0 s, N copies of the report just sent, back to back (a device repeating
  // itself: the same rolling counter), more than hidraw's queue holds.
  int hid_flood = 0;
  // gpio-sim merges two edges of one line closer than its IRQ thread's latency (milliseconds
  // under emulation): pace the edges.
  int gpio_gap_us = 1000;
  bool expect_fault = false;
};

int drive(const Args& a) {
  auto plan = load_plan(a.config);
  if (!plan) {
    fmt::print(stderr, "mock: {}\n", plan.error().message);
    return 2;
  }
  struct Live {
    const TransportPlan* tp;
    std::unique_ptr<MockMannequin> m;
    std::unique_ptr<SocketCanTransport> can;
    std::unique_ptr<UhidDevice> uhid;
    std::unique_ptr<GpioSimChip> chip;
    std::unique_ptr<MockGpioLines> lines;  // the mannequin's view; its edges are applied to chip
    std::uint64_t sent = 0, refused = 0, edges = 0, glitches = 0;
    std::uint64_t error_frames_sent = 0, error_frames_refused = 0;
    std::uint64_t flood_sent = 0, flood_refused = 0;
    std::vector<std::uint64_t> index_pulses;  // per encoder
  };
  std::vector<Live> live;
  for (const auto& tp : plan->transports) {
    Live l{&tp, make_mannequin(*plan, tp), {}, {}, {}, {}};
    if (tp.kind == "can") {
      SocketCanOptions so;
      so.interface = tp.interface;
      so.fd = tp.fd;
      so.filters.push_back({0x7FF, 0x7FF});  // send only: receive next to nothing
      auto t = open_socketcan(so);
      if (!t) {
        fmt::print(stderr, "mock: {}\n", t.error().message);
        return 1;
      }
      l.can = std::move(*t);
    } else if (tp.kind == "hid") {
      UhidDevice::Options o;
      o.vendor = tp.vendor;
      o.product = tp.product;
      auto d = UhidDevice::open(o);
      if (!d) {
        fmt::print(stderr, "mock: {}\n", d.error().message);
        return 1;
      }
      l.uhid = std::move(*d);
    } else {
      unsigned n = 0;
      for (const auto& e : tp.encoders) n = std::max<unsigned>(n, std::max({e.a, e.b, e.z}) + 1u);
      auto c = GpioSimChip::create("osteon-hil", n);
      if (!c) {
        fmt::print(stderr, "mock: {}\n", c.error().message);
        return 1;
      }
      l.chip = std::move(*c);
      l.lines = std::make_unique<MockGpioLines>(n, 65536);
      l.index_pulses.assign(tp.encoders.size(), 0);
      fmt::print("gpio chip {}\n", l.chip->chip_name());
    }
    live.push_back(std::move(l));
  }
  fmt::print("ready\n");
  std::fflush(stdout);
  // Start when osteon writes poses (it has opened everything).
  const std::int64_t wait_start = mono_ns();
  for (;;) {
    struct stat st{};
    if (a.wait_for.empty() || (::stat(a.wait_for.c_str(), &st) == 0 && st.st_size > 0)) break;
    if (mono_ns() - wait_start > 60'000'000'000LL) {
      fmt::print(stderr, "mock: {} stayed empty for 60 s\n", a.wait_for);
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const std::int64_t t0 = mono_ns();
  const double total_s = kSegments * kHoldS + 0.3;
  nlohmann::json events = nlohmann::json::array();
  auto event = [&](const std::string& what) {
    events.push_back({{"t_ns", mono_ns()}, {"what", what}});
    fmt::print(stderr, "mock: {:.3f} s: {}\n", static_cast<double>(mono_ns() - t0) * 1e-9, what);
  };
  bool can_down = false, can_up = false, hid_unplugged = false, hid_replugged = false;
  int glitches_done = 0;
  bool error_storm_done = false, hid_flood_done = false;
  const auto period = static_cast<std::int64_t>(1e9 / kRateHz);
  for (std::int64_t next = t0;; next += period) {
    sleep_until(next);
    const std::int64_t now = mono_ns();
    const double t = static_cast<double>(now - t0) * 1e-9;
    if (t > total_s) break;
    // Each fault's time is taken as it starts: osteon may see it before the action returns.
    if (a.can_down >= 0 && !can_down && t >= a.can_down) {
      can_down = true;
      event("can down");
      if (std::system("ip link set vcan0 down") != 0) event("ip link set vcan0 down failed");
    }
    if (a.can_up >= 0 && can_down && !can_up && t >= a.can_up) {
      can_up = true;
      event("can up");
      if (std::system("ip link set vcan0 up") != 0) event("ip link set vcan0 up failed");
    }
    for (auto& l : live) {
      const std::int64_t tm = now - t0;  // the motion's time
      if (l.can && a.can_error_storm > 0 && !error_storm_done && t >= 1.0) {
        error_storm_done = true;
        CanFrame e;
        e.id = 0x20000004u;  // CAN_ERR_FLAG | CAN_ERR_CRTL, data[1] = 0: an unspecified controller problem
        e.len = 8;
        for (int k = 0; k < a.can_error_storm; ++k) {
          if (l.can->send(e))
            ++l.error_frames_sent;
          else
            ++l.error_frames_refused;
        }
        event(fmt::format("can error storm: {} error frames sent, {} refused", l.error_frames_sent, l.error_frames_refused));
      }
      if (l.can) {
        const std::size_t want = l.tp->fd ? 1 : (l.tp->channels.size() + 3) / 4;
        const std::size_t ok = l.m->emit_can(tm, *l.can, l.tp->fd);
        l.sent += ok;
        l.refused += want - ok;
      } else if (l.uhid) {
        if (a.hid_unplug >= 0 && !hid_unplugged && t >= a.hid_unplug) {
          hid_unplugged = true;
          event("hid unplug");
          (void)l.uhid->destroy();
        }
        if (a.hid_replug >= 0 && hid_unplugged && !hid_replugged && t >= a.hid_replug) {
          hid_replugged = true;
          event("hid replug");
          if (auto ok = l.uhid->create(); !ok) event("hid replug failed: " + ok.error().message);
        }
        const HidReport r = l.m->hid_report(tm);
        if (l.uhid->created()) {
          if (l.uhid->send(r))
            ++l.sent;
          else
            ++l.refused;
          if (a.hid_flood > 0 && !hid_flood_done && t >= 1.0) {
            hid_flood_done = true;
            for (int k = 0; k < a.hid_flood; ++k) {
              if (l.uhid->send(r))
                ++l.flood_sent;
              else
                ++l.flood_refused;
            }
            event(fmt::format("hid flood: {} copies of the last report sent, {} refused", l.flood_sent, l.flood_refused));
          }
        }
      } else if (l.chip) {
        l.m->emit_gpio(tm, *l.lines);
        // A glitch: a spike on an A line in the middle of a held segment (two edges).
        const int seg = static_cast<int>(t / kHoldS);
        if (glitches_done < a.gpio_glitches && seg >= 1 && t - seg * kHoldS > 0.6 * kHoldS && seg > glitches_done) {
          const std::uint16_t line = l.tp->encoders[0].a;
          l.lines->glitch(line, tm, 1000);
          ++glitches_done;
          ++l.glitches;
        }
        std::array<GpioEdge, 256> edges{};
        for (std::size_t k; (k = l.lines->receive(edges)) > 0;)
          for (std::size_t i = 0; i < k; ++i) {
            (void)l.chip->set_level(edges[i].line, edges[i].rising != 0);
            // gpio-sim drops an edge while the line's interrupt is masked (the IRQ thread of the
            // previous edge still running): leave it time to run.
            std::this_thread::sleep_for(std::chrono::microseconds(a.gpio_gap_us));
            ++l.edges;
            for (std::size_t j = 0; j < l.tp->encoders.size(); ++j)
              if (edges[i].line == l.tp->encoders[j].z && edges[i].rising) ++l.index_pulses[j];
          }
      }
    }
  }
  nlohmann::json log;
  log["t0_ns"] = t0;
  log["events"] = events;
  log["transports"] = nlohmann::json::array();
  for (auto& l : live) {
    nlohmann::json t{{"kind", l.tp->kind}, {"sent", l.sent}, {"refused", l.refused}};
    if (l.uhid && a.hid_flood > 0) {
      t["flood_sent"] = l.flood_sent;
      t["flood_refused"] = l.flood_refused;
    }
    if (l.can && a.can_error_storm > 0) {
      t["error_frames_sent"] = l.error_frames_sent;
      t["error_frames_refused"] = l.error_frames_refused;
    }
    if (l.chip) {
      t["edges"] = l.edges;
      t["index_pulses"] = l.index_pulses;
      t["glitches"] = l.glitches;
      nlohmann::json q = nlohmann::json::array();
      for (std::size_t j = 0; j < l.tp->encoders.size(); ++j) q.push_back(l.m->quadrature_count(j));
      t["quadrature_counts"] = q;
    }
    log["transports"].push_back(t);
  }
  std::ofstream(a.log) << log.dump(1) << "\n";
  // Keep the endpoints (uhid device, gpio chip) until osteon has stopped: the script kills
  // osteon, then this process (SIGTERM: the destructors do not run; the VM powers off anyway).
  fmt::print(stderr, "mock: done after {:.2f} s\n", static_cast<double>(mono_ns() - t0) * 1e-9);
  if (!a.wait_for.empty()) std::this_thread::sleep_for(std::chrono::seconds(600));
  return 0;
}

// ---- verify ----

struct Check {
  int failed = 0;
  void operator()(const std::string& name, bool ok, const std::string& detail) {
    fmt::print("HIL-CHECK {} {} {}\n", name, ok ? "PASS" : "FAIL", detail);
    if (!ok) ++failed;
  }
};

double quat_angle(const glm::dquat& a, const glm::dquat& b) {
  const double d = std::min(1.0, std::abs(a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z));
  return 2.0 * std::acos(d);
}

int verify(const Args& a) {
  auto plan = load_plan(a.config);
  if (!plan) {
    fmt::print(stderr, "verify: {}\n", plan.error().message);
    return 2;
  }
  const SkeletonModel& model = *plan->model;
  Check check;
  // Expected pose of each segment: the channels of every transport at the segment's counts.
  std::vector<std::vector<glm::dquat>> expected(kSegments);
  std::vector<std::uint8_t> fresh_bone(model.bone_count, 0);
  double tol = 0.0;  // one count of the coarsest encoder in use (the encoder resolution)
  for (int k = 0; k < kSegments; ++k) {
    std::vector<Reading> readings;
    for (const auto& tp : plan->transports) {
      auto m = make_mannequin(*plan, tp);
      for (std::size_t j = 0; j < tp.channels.size(); ++j) {
        const auto& cal = model.channels[tp.channels[j]];
        const double mid = k * kHoldS + 0.5 * (kRampS + kHoldS);
        double v;
        if (cal.kind == ChannelKind::incremental) {
          v = static_cast<double>(std::llround(segment_angle(k, tp.channels[j], true) / kTwoPi * cal.counts_per_rev));
        } else {
          v = m->count(j, mid);
        }
        readings.push_back({tp.channels[j], 0, v, 0});
        tol = std::max(tol, kTwoPi / cal.counts_per_rev);
      }
    }
    auto st = std::make_unique<PoseState>(model);
    for (int i = 1; i <= 4; ++i) {
      for (auto& r : readings) r.t_ns = i * 1'000'000'000LL;
      (void)step(model, *st, readings, i * 1'000'000'000LL);
    }
    for (std::size_t b = 0; b < model.bone_count; ++b) {
      expected[static_cast<std::size_t>(k)].push_back(st->bones[b].orientation);
      if (k == 0) fresh_bone[b] = (st->bones[b].flags & kBoneStale) == 0;
    }
  }
  tol *= 1.01;
  nlohmann::json log, stats;
  try {
    std::ifstream(a.log) >> log;
    std::ifstream(a.stats) >> stats;
  } catch (const std::exception& e) {
    check("inputs", false, fmt::format("cannot read {} / {}: {}", a.log, a.stats, e.what()));
    return 1;
  }
  // Classify every pose line: S (a normally fresh bone stale), M_k (matches segment k), X.
  std::ifstream in(a.poses);
  std::string line;
  std::vector<int> cls;  // -2 S, -1 X, k
  std::vector<double> tline;
  std::vector<std::vector<glm::dquat>> rot;
  std::vector<std::vector<std::uint8_t>> stale_of;  // per line: which bones are flagged stale
  std::size_t parse_errors = 0;
  std::vector<std::uint32_t> masks;
  while (std::getline(in, line)) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (...) {
      ++parse_errors;
      continue;
    }
    const auto& bones = j["bones"];
    if (bones.size() != model.bone_count) {
      ++parse_errors;
      continue;
    }
    std::vector<glm::dquat> r;
    std::vector<std::uint8_t> sb(model.bone_count, 0);
    bool stale = false;
    for (std::size_t b = 0; b < model.bone_count; ++b) {
      const auto& q = bones[b]["rotation"];
      r.emplace_back(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
      for (const auto& f : bones[b]["flags"])
        if (f == "stale" && fresh_bone[b]) stale = true, sb[b] = 1;
    }
    stale_of.push_back(std::move(sb));
    std::uint32_t mask = 0;  // the segments this pose matches
    if (!stale)
      for (int k = 0; k < kSegments; ++k) {
        bool ok = true;
        for (std::size_t b = 0; b < model.bone_count && ok; ++b) ok = quat_angle(r[b], expected[static_cast<std::size_t>(k)][b]) <= tol;
        if (ok) mask |= 1u << k;
      }
    masks.push_back(mask);
    cls.push_back(stale ? -2 : -1);
    tline.push_back(j["t"].get<double>());
    rot.push_back(std::move(r));
  }
  // A held pose is a run of lines matching the same segments; a shorter run (under 5 lines) is a
  // ramp passing through another segment's pose: transitional. Segments alike in pose (few
  // fresh bones, clamped hinges) are told apart by order: the first not before the last seen.
  {
    int class_last = 0;
    for (std::size_t i = 0; i < cls.size();) {
      std::size_t e = i;
      while (e < cls.size() && cls[e] == cls[i] && masks[e] == masks[i]) ++e;
      if (cls[i] == -1 && masks[i] != 0 && e - i >= 5) {
        int c = -1;
        for (int k = 0; k < kSegments; ++k)
          if ((masks[i] >> k & 1u) != 0 && (c < 0 || (c < class_last && k >= class_last))) c = k;
        class_last = std::max(class_last, c);
        for (std::size_t j = i; j < e; ++j) cls[j] = c;
      }
      i = e;
    }
  }
  check("pose-lines", !cls.empty() && parse_errors == 0, fmt::format("{} lines, {} unreadable", cls.size(), parse_errors));
  if (cls.empty()) return 1;
  // Leading stale lines (before the first reading) are expected.
  std::size_t first = 0;
  while (first < cls.size() && cls[first] == -2) ++first;
  // Trailing stale lines: the mannequin stopped before osteon did.
  std::size_t last = cls.size();
  while (last > first && cls[last - 1] == -2) --last;
  std::vector<int> seen(kSegments, 0);
  int order_errors = 0, misdecoded = 0, stale_lines = 0, x_lines = 0;
  int last_k = -1;
  for (std::size_t i = first; i < last; ++i) {
    if (cls[i] >= 0) {
      ++seen[static_cast<std::size_t>(cls[i])];
      if (cls[i] < last_k) ++order_errors;
      last_k = std::max(last_k, cls[i]);
    } else if (cls[i] == -2) {
      ++stale_lines;
    } else {
      ++x_lines;
      // An unmatched line is a transition only between two different segments (or next to a
      // fault); between two lines of one segment it is a misdecoded value.
      int before = -3, after = -3;
      for (std::size_t p = i; p-- > first;)
        if (cls[p] != -1) {
          before = cls[p];
          break;
        }
      for (std::size_t n = i + 1; n < cls.size(); ++n)
        if (cls[n] != -1) {
          after = cls[n];
          break;
        }
      if (before >= 0 && after >= 0 && before == after) ++misdecoded;
    }
  }
  std::string seen_s;
  int missing = 0;
  for (int k = 0; k < kSegments; ++k) {
    seen_s += fmt::format("{}{}", k ? "," : "", seen[static_cast<std::size_t>(k)]);
    if (seen[static_cast<std::size_t>(k)] == 0) ++missing;
  }
  // A fault may hide the segments it spans (at most 3 of 0.5 s).
  const int allowed_missing = a.expect_fault ? 3 : 0;
  check("poses-match-motion", missing <= allowed_missing && seen[0] > 0 && seen[kSegments - 1] > 0,
        fmt::format("lines per segment [{}] (tolerance {:.5f} rad = one count), {} transitional", seen_s, tol, x_lines));
  check("no-misdecoded-pose", misdecoded == 0, fmt::format("{} unmatched lines inside a held segment", misdecoded));
  check("segments-in-order", order_errors == 0, fmt::format("{} lines of an earlier segment after a later one", order_errors));
  // Counters: nothing of the mannequin's lost or rejected.
  std::uint64_t sent_total = 0;
  const auto& srcs = stats["sources"];
  for (std::size_t i = 0; i < plan->transports.size() && i < srcs.size(); ++i) {
    const auto& tp = plan->transports[i];
    const auto& c = srcs[i]["counters"];
    const auto& lt = log["transports"][i];
    sent_total += lt["sent"].get<std::uint64_t>();
    if (tp.kind == "can") {
      const auto sent = lt["sent"].get<std::uint64_t>();
      const auto decoded = c["decoded"].get<std::uint64_t>();
      const auto corrupted = c["corrupted"].get<std::uint64_t>();
      const auto skipped = c["skipped"].get<std::uint64_t>();
      const auto dropped = c["dropped"].get<std::uint64_t>();
      // Under a storm the kernel may drop (SO_RXQ_OVFL): every frame of the mannequin's is then
      // decoded, or its loss counted (dropped by the kernel, seen as a counter skip).
      const bool storm = lt.contains("error_frames_sent");
      const bool all = decoded == sent && skipped == 0 && corrupted == 0;
      // (dropped counts the floods' frames too: the decoder must also have seen a gap.)
      const bool counted = storm && decoded < sent && corrupted == 0 && dropped >= sent - decoded && skipped >= 1 &&
                           skipped <= sent - decoded;
      check(fmt::format("can{}-frames", i), !a.expect_fault ? all || counted : corrupted == 0,
            fmt::format("mannequin sent {} ({} refused while down), osteon decoded {}; {} other frames ignored, {} skipped, "
                        "{} corrupted, {} dropped by the kernel",
                        sent, lt["refused"].get<std::uint64_t>(), decoded, c["unknown_id"].get<std::uint64_t>(), skipped,
                        corrupted, dropped));
      if (storm) {
        // The storm's error frames were read (each counted) or dropped by the kernel (counted),
        // and the receive stopped at its error-frame budget instead of draining the queue.
        const auto sent_err = lt["error_frames_sent"].get<std::uint64_t>();
        const auto errors = c["errors"].get<std::uint64_t>();
        const auto stops = c["error_budget_stops"].get<std::uint64_t>();
        const auto budget = c["budget"]["max_error_frames"].get<std::uint64_t>();
        check(fmt::format("can{}-error-storm", i), sent_err > budget && errors + dropped >= sent_err && stops >= 1,
              fmt::format("{} error frames sent ({} refused by the bus); osteon counted {} errors, the kernel dropped {}; "
                          "{} receives stopped at the error budget of {}",
                          sent_err, lt["error_frames_refused"].get<std::uint64_t>(), errors, dropped, stops, budget));
        fmt::print("HIL-INFO can{}-frame-budget {} receives stopped at the frame budget of {} (two cangen filling the bus beside the mannequin)\n",
                   i, c["budget_stops"].get<std::uint64_t>(), c["budget"]["max_frames"].get<std::uint64_t>());
      }
    } else if (tp.kind == "hid") {
      const auto sent = lt["sent"].get<std::uint64_t>();
      const auto decoded = c["decoded"].get<std::uint64_t>();
      // After a flood, hidraw's full queue may drop a real report too (uncounted by the kernel):
      // then the decoder saw its counter skip.
      const bool flooded = lt.contains("flood_sent");
      const auto hid_skipped = c["skipped"].get<std::uint64_t>();
      const bool hid_all = decoded == sent || (flooded && decoded < sent && decoded + hid_skipped >= sent);
      check(fmt::format("hid{}-reports", i), !a.expect_fault ? hid_all : decoded > 0 && c["corrupted"] == 0,
            fmt::format("mannequin sent {}, osteon decoded {}, {} reconnects, {} skipped, {} corrupted", sent, decoded,
                        c["reconnects"].get<std::uint64_t>(), c["skipped"].get<std::uint64_t>(),
                        c["corrupted"].get<std::uint64_t>()));
      if (lt.contains("flood_sent")) {
        // The flood's copies: each one read is a repeat (never decoded as a new reading; hidraw
        // drops what its queue cannot hold), and the receives stopped at the report budget.
        const auto flood = lt["flood_sent"].get<std::uint64_t>();
        const auto repeated = c["repeated"].get<std::uint64_t>();
        const auto stops = c["budget_stops"].get<std::uint64_t>();
        const auto budget = c["budget"]["max_reports"].get<std::uint64_t>();
        check(fmt::format("hid{}-flood", i), flood > budget && repeated >= budget && repeated <= flood && stops >= 1,
              fmt::format("{} copies sent; osteon read {} as repeats ({} dropped by hidraw's queue, uncounted by the "
                          "kernel); {} receives stopped at the report budget of {}",
                          flood, repeated, flood - std::min(flood, repeated), stops, budget));
      }
    } else {
      const auto& enc = c["encoders"];
      for (std::size_t j = 0; j < tp.encoders.size() && j < enc.size(); ++j) {
        const auto want = lt["quadrature_counts"][j].get<std::int64_t>();
        const auto got = enc[j]["count"].get<std::int64_t>();
        check(fmt::format("gpio{}-encoder{}-count", i, j), got == want,
              fmt::format("x4 count {} (mannequin at {}), {} edges seen, {} counted", got, want,
                          enc[j]["edges"].get<std::uint64_t>(), enc[j]["counted"].get<std::uint64_t>()));
        const auto pulses = enc[j]["index_pulses"].get<std::uint64_t>();
        const auto want_pulses = lt["index_pulses"][j].get<std::uint64_t>();
        const auto cpr = static_cast<std::int64_t>(model.channels[tp.channels[j]].counts_per_rev);
        const auto ic = enc[j]["index_count"].get<std::int64_t>();
        check(fmt::format("gpio{}-encoder{}-index", i, j),
              pulses == want_pulses && (pulses == 0 || ((ic % cpr) + cpr) % cpr == 0),
              fmt::format("{} index pulses (mannequin sent {}), captured at count {}, homed {}", pulses, want_pulses, ic,
                          enc[j]["homed"].get<bool>()));
        if (j == 0) {
          const auto g = lt["glitches"].get<std::uint64_t>();
          const auto missed = enc[j]["missed_edges"].get<std::uint64_t>();
          const auto illegal = enc[j]["illegal"].get<std::uint64_t>();
          check(fmt::format("gpio{}-glitches", i), missed == 0 && got == want,
                fmt::format("{} A-line spikes injected ({} edges), the count is still the motion's; {} illegal, {} "
                            "missed (gpio-sim cannot make A and B move at once: illegal transitions are covered "
                            "by the unit scenarios)",
                            g, 2 * g, illegal, missed));
        }
      }
    }
  }
  // Faults: reported, stale joints held per policy, recovered; the measured times.
  if (a.expect_fault) {
    std::int64_t fault_end = 0, fault_start = 0;
    for (const auto& e : log["events"]) {
      const std::string w = e["what"];
      if (w == "can down" || w == "hid unplug") fault_start = e["t_ns"];
      if (w == "can up" || w == "hid replug") fault_end = e["t_ns"];
    }
    std::int64_t down_t = 0, up_t = 0;
    for (const auto& e : stats["link_events"]) {
      const std::string s = e["state"];
      const std::int64_t t = e["t_ns"];
      if (s != "up" && t >= fault_start && down_t == 0) down_t = t;
      if (s == "up" && t >= fault_end && up_t == 0) up_t = t;
    }
    check("fault-reported", down_t > 0 && up_t > 0,
          fmt::format("osteon saw the link go down {:.1f} ms after the fault and come back {:.1f} ms after the repair "
                      "(measured under emulation)",
                      static_cast<double>(down_t - fault_start) * 1e-6, static_cast<double>(up_t - fault_end) * 1e-6));
    // Hold policy: a bone whose joint and ancestors all hold keeps the last good pose.
    std::vector<std::uint8_t> holds(model.bone_count, 0);
    for (std::size_t b = 0; b < model.bone_count; ++b) {
      const int jn = model.joint_of_bone[b];
      const bool self = jn < 0 || model.joints[static_cast<std::size_t>(jn)].stale == StalePolicy::hold;
      const int p = model.parent[b];
      holds[b] = self && (p < 0 || holds[static_cast<std::size_t>(p)]);
    }
    int stale_run = 0, held_bad = 0, held_checked = 0;
    std::string first_bad;
    bool recovered = false;
    double recovery_lines_s = 0.0;
    // A bone's world pose is held while it and every ancestor are flagged stale (a fresh, moving
    // parent moves a held child): compared with the bone's pose in the last line before that run
    // (whatever that line was: a held segment or the motion between two).
    std::vector<std::size_t> ref(model.bone_count, first);
    std::vector<std::uint8_t> chain(model.bone_count, 0);
    for (std::size_t i = first; i < last && !recovered; ++i) {
      for (std::size_t b = 0; b < model.bone_count; ++b) {  // parents come before their children
        const int p = model.parent[b];
        const bool own = model.joint_of_bone[b] < 0 || stale_of[i][b];  // a bone without a joint follows its parent
        chain[b] = own && (p < 0 || chain[static_cast<std::size_t>(p)]);
      }
      if (cls[i] == -2) {
        ++stale_run;
        for (std::size_t b = 0; b < model.bone_count; ++b) {
          if (!holds[b] || !chain[b] || ref[b] == i) continue;
          ++held_checked;
          if (quat_angle(rot[i][b], rot[ref[b]][b]) > tol && held_bad++ == 0)
            first_bad = fmt::format("; first: {} at t {:.3f} s moved {:.5f} rad from t {:.3f} s", model.bone_names[b],
                                    tline[i], quat_angle(rot[i][b], rot[ref[b]][b]), tline[ref[b]]);
        }
      } else if (stale_run > 0 && cls[i] >= 0 && !recovered) {
        recovered = true;
        std::size_t s = i;
        while (s > 0 && cls[s - 1] != -2) --s;
        recovery_lines_s = tline[i] - tline[s > 0 ? s - 1 : 0];
      }
      for (std::size_t b = 0; b < model.bone_count; ++b)
        if (!chain[b]) ref[b] = i;  // not held here: the next held run starts from this pose
    }
    check("stale-during-fault", stale_run > 0, fmt::format("{} pose lines flagged stale during the fault", stale_run));
    check("stale-held-per-policy", held_checked > 0 && held_bad == 0,
          fmt::format("{} of {} (line, held bone: it and its ancestors stale, hold policy) pairs moved away from its pose before the fault{}", held_bad,
                      held_checked, first_bad));
    check("recovered", recovered, fmt::format("poses matched the motion again {:.1f} ms after the last stale line (measured under emulation)",
                                              recovery_lines_s * 1e3));
    fmt::print("HIL-TIME reconnect_ms {:.1f} down_detect_ms {:.1f}\n", static_cast<double>(up_t - fault_end) * 1e-6,
               static_cast<double>(down_t - fault_start) * 1e-6);
  } else {
    // Timing, not a value: under emulation a 50 ms stall makes joints stale; reported only.
    fmt::print("HIL-INFO {} pose lines with a stale joint after the first reading (stale timeout under emulation)\n",
               stale_lines);
  }
  (void)sent_total;
  fmt::print("HIL-RESULT {}\n", check.failed == 0 ? "PASS" : "FAIL");
  return check.failed == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fputs("usage: osteon-mock-mannequin drive|verify|exit ...\n", stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  if (cmd == "exit") {
    const int code = argc > 2 ? std::atoi(argv[2]) : 0;
#if defined(__x86_64__) || defined(__i386__)
    if (ioperm(0xf4, 4, 1) != 0) {
      std::perror("ioperm");
      return 1;
    }
    outb(static_cast<unsigned char>(code), 0xf4);
    return 0;
#elif defined(__aarch64__)
    // Semihosting SYS_EXIT (operation 0x18) with the AArch64 parameter block {reason, code}:
    // reason ADP_Stopped_ApplicationExit (0x20026) makes QEMU exit with `code`. HLT #0xF000 is the
    // A64 semihosting trap; without semihosting enabled it is an undefined instruction (SIGILL).
    const std::uint64_t block[2] = {0x20026, static_cast<std::uint64_t>(code)};
    register std::uint64_t x0 asm("x0") = 0x18;
    register const std::uint64_t* x1 asm("x1") = block;
    asm volatile("hlt #0xf000" : "+r"(x0) : "r"(x1) : "memory");
    std::fputs("osteon-mock-mannequin: semihosting SYS_EXIT returned (QEMU without -semihosting-config?)\n", stderr);
    return 1;
#else
    (void)code;
    return 1;
#endif
  }
  Args a;
  if (argc < 3) return 2;
  a.config = argv[2];
  for (int i = 3; i < argc; ++i) {
    const std::string o = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : std::string(); };
    if (o == "--log") a.log = next();
    else if (o == "--wait-for") a.wait_for = next();
    else if (o == "--poses") a.poses = next();
    else if (o == "--stats") a.stats = next();
    else if (o == "--can-down-at") a.can_down = std::atof(next().c_str());
    else if (o == "--can-up-at") a.can_up = std::atof(next().c_str());
    else if (o == "--hid-unplug-at") a.hid_unplug = std::atof(next().c_str());
    else if (o == "--hid-replug-at") a.hid_replug = std::atof(next().c_str());
    else if (o == "--gpio-glitches") a.gpio_glitches = std::atoi(next().c_str());
    else if (o == "--can-error-storm") a.can_error_storm = std::atoi(next().c_str());
    else if (o == "--hid-flood") a.hid_flood = std::atoi(next().c_str());
    else if (o == "--gpio-gap-us") a.gpio_gap_us = std::atoi(next().c_str());
    else if (o == "--hold") kHoldS = std::atof(next().c_str());
    else if (o == "--expect-fault") a.expect_fault = true;
    else {
      fmt::print(stderr, "osteon-mock-mannequin: unknown option {}\n", o);
      return 2;
    }
  }
  if (cmd == "drive") return drive(a);
  if (cmd == "verify") return verify(a);
  fmt::print(stderr, "osteon-mock-mannequin: unknown command {}\n", cmd);
  return 2;
}
