#include <osteon/bridge/bench.hpp>

#include <osteon/rt_core/clock.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <thread>

namespace osteon {

namespace {
std::int64_t mono_ns() noexcept { return monotonic_ns(); }

// The baseline: nothing but the absolute-time sleep and the measurement, same re-anchoring.
std::uint64_t bare_loop(std::span<std::int64_t> out, double rate_hz) noexcept {
  const auto period = static_cast<std::int64_t>(std::llround(1e9 / rate_hz));
  std::int64_t next = mono_ns();
  std::uint64_t overruns = 0;
  for (auto& sample : out) {
    next += period;
    const timespec ts{static_cast<time_t>(next / 1'000'000'000), static_cast<long>(next % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const std::int64_t wake = mono_ns();
    sample = wake - next;
    if (sample > period) {
      ++overruns;
      next = wake;
    }
  }
  return overruns;
}

std::string us(std::int64_t ns) { return fmt::format("{:.1f} us", static_cast<double>(ns) / 1e3); }
}  // namespace

LatencySummary summarize(std::vector<std::int64_t>& v) {
  LatencySummary s;
  s.samples = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double p) {
    const auto k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
  };
  s.p50 = rank(0.5);
  s.p99 = rank(0.99);
  s.p999 = rank(0.999);
  s.max = v.back();
  return s;
}

BenchResult run_bench(Mannequin& m, std::span<PoseSink* const> sinks, const BenchOptions& o, const std::atomic<bool>& stop) {
  BenchResult r;
  r.options = o;
  const auto per_chunk = static_cast<std::size_t>(std::max(1.0, std::round(o.chunk_seconds * o.rate_hz)));
  const auto total = static_cast<std::size_t>(std::max(1.0, std::round(o.seconds * o.rate_hz)));
  std::vector<std::int64_t> bare(total, 0), loop(total, 0), handoff(total, 0);
  auto state = std::make_unique<PoseState>(*m.model);
  LoopStats stats;
  LoopExtras x;
  x.latency_samples = loop;
  x.handoff_samples = handoff;
  LoopOptions lo = m.loop;
  lo.rate_hz = o.rate_hz;
  lo.priority = o.priority;
  std::size_t done_bare = 0;
  std::thread t([&] {
    if (o.priority > 0) {  // the bare loop gets what osteon's loop gets
      sched_param sp{};
      sp.sched_priority = o.priority;
      r.realtime = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
    }
    bool first = true;
    while (!stop.load() && (done_bare < total || stats.cycles.load() < total)) {
      const std::size_t nb = std::min(per_chunk, total - done_bare);
      r.bare_overruns += bare_loop(std::span<std::int64_t>(bare).subspan(done_bare, nb), o.rate_hz);
      done_bare += nb;
      const std::uint64_t target = std::min<std::uint64_t>(total, stats.cycles.load() + per_chunk);
      auto w = run_loop(m, *state, lo, sinks, stats, stop, target, x);
      if (first) r.warnings = std::move(w);
      first = false;
      lo.lock_memory = false;  // once is enough
      if (!r.realtime) lo.priority = 0;  // refused once: do not warn every chunk
    }
  });
  t.join();
  r.osteon_overruns = stats.overruns.load();
  bare.resize(done_bare);
  loop.resize(static_cast<std::size_t>(std::min<std::uint64_t>(total, stats.cycles.load())));
  handoff.resize(static_cast<std::size_t>(std::min<std::uint64_t>(total, stats.handoff.total())));
  r.bare = std::move(bare);
  r.osteon = std::move(loop);
  r.handoff = std::move(handoff);
  r.bare_s = summarize(r.bare);
  r.osteon_s = summarize(r.osteon);
  r.handoff_s = summarize(r.handoff);
  return r;
}

std::string bench_text(const BenchResult& r) {
  std::string s = fmt::format("osteon bench: {:.0f} s of each loop at {:.0f} Hz, alternating {:.0f} s chunks; {}\n", r.options.seconds,
                              r.options.rate_hz, r.options.chunk_seconds,
                              r.realtime ? fmt::format("SCHED_FIFO priority {}", r.options.priority) : "normal scheduler (SCHED_FIFO refused)");
  s += fmt::format("  wake-up latency        {:>10} {:>10} {:>10} {:>10} {:>9} {:>8}\n", "p50", "p99", "p99.9", "max", "cycles", "overruns");
  auto row = [&](const char* name, const LatencySummary& l, std::uint64_t ov) {
    s += fmt::format("  {:<22} {:>10} {:>10} {:>10} {:>10} {:>9} {:>8}\n", name, us(l.p50), us(l.p99), us(l.p999), us(l.max), l.samples, ov);
  };
  row("bare clock_nanosleep", r.bare_s, r.bare_overruns);
  row("osteon loop", r.osteon_s, r.osteon_overruns);
  auto ratio = [](std::int64_t a, std::int64_t b) { return b > 0 ? static_cast<double>(a) / static_cast<double>(b) : 0.0; };
  s += fmt::format("  {:<22} {:>10.3f} {:>10.3f} {:>10.3f} {:>10.3f}\n", "ratio osteon / bare", ratio(r.osteon_s.p50, r.bare_s.p50),
                   ratio(r.osteon_s.p99, r.bare_s.p99), ratio(r.osteon_s.p999, r.bare_s.p999), ratio(r.osteon_s.max, r.bare_s.max));
  s += fmt::format("  reading -> pose hand-off: median {} max {} ({} cycles with readings)\n", us(r.handoff_s.p50), us(r.handoff_s.max),
                   r.handoff_s.samples);
  s += fmt::format("  target p99 ratio <= 1.05: {} ({:.3f})\n", r.p99_ratio() <= 1.05 ? "met" : "NOT met", r.p99_ratio());
  return s;
}

std::string bench_json(const BenchResult& r) {
  using Json = nlohmann::ordered_json;  // the fields in the order written here
  auto sum = [](const LatencySummary& l) {
    return Json{{"samples", l.samples}, {"p50_ns", l.p50}, {"p99_ns", l.p99}, {"p999_ns", l.p999}, {"max_ns", l.max}};
  };
  const Json j{{"seconds", r.options.seconds},
               {"rate_hz", r.options.rate_hz},
               {"sched_fifo", r.realtime},
               {"bare", sum(r.bare_s)},
               {"osteon", sum(r.osteon_s)},
               {"bare_overruns", r.bare_overruns},
               {"osteon_overruns", r.osteon_overruns},
               {"p99_ratio", r.p99_ratio()},
               {"target_p99_ratio", 1.05},
               {"target_met", r.p99_ratio() <= 1.05},
               {"handoff", {{"samples", r.handoff_s.samples}, {"median_ns", r.handoff_s.p50}, {"max_ns", r.handoff_s.max}}}};
  return j.dump() + "\n";
}

std::string bench_svg(const BenchResult& r) {
  // Bins: edges at 2^(k/4) ns (about 19% wide), from the smallest to the largest sample.
  const std::int64_t lo = std::max<std::int64_t>(1, std::min(r.bare.empty() ? 1 : r.bare.front(), r.osteon.empty() ? 1 : r.osteon.front()));
  const std::int64_t hi = std::max({std::int64_t{2}, r.bare.empty() ? 2 : r.bare.back(), r.osteon.empty() ? 2 : r.osteon.back()});
  const int k0 = static_cast<int>(std::floor(4.0 * std::log2(static_cast<double>(lo))));
  const int k1 = static_cast<int>(std::ceil(4.0 * std::log2(static_cast<double>(hi) + 1.0)));
  const int nb = std::max(1, k1 - k0);
  auto edge = [&](int k) { return static_cast<std::int64_t>(std::llround(std::exp2(static_cast<double>(k0 + k) / 4.0))); };
  auto counts = [&](const std::vector<std::int64_t>& v) {
    std::vector<std::size_t> c(static_cast<std::size_t>(nb), 0);
    for (const std::int64_t x : v) {
      int k = static_cast<int>(std::floor(4.0 * std::log2(static_cast<double>(std::max<std::int64_t>(x, 1))))) - k0;
      k = std::clamp(k, 0, nb - 1);
      ++c[static_cast<std::size_t>(k)];
    }
    return c;
  };
  const auto cb = counts(r.bare), co = counts(r.osteon);
  constexpr double kWidth = 900, kHeight = 420, kLeft = 80, kRight = 20, kTop = 50, kBottom = 70;  // px: the figure, its margins
  const double pw = kWidth - kLeft - kRight, ph = kHeight - kTop - kBottom;
  const double ymin = -5;  // log10 of the smallest share shown (0.001 %)
  auto ys = [&](std::size_t n, std::size_t total) {
    if (n == 0 || total == 0) return kTop + ph;
    const double f = std::log10(static_cast<double>(n) / static_cast<double>(total));
    return kTop + ph * (f / ymin);
  };
  const double bw = pw / nb;
  std::string s = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} {1}\" font-family=\"sans-serif\" font-size=\"12\">\n"
      "<title>osteon bench: wake-up latency, osteon loop vs bare clock_nanosleep loop</title>\n"
      "<rect width=\"{0}\" height=\"{1}\" fill=\"white\"/>\n",
      kWidth, kHeight);
  s += fmt::format("<text x=\"{}\" y=\"22\" font-size=\"15\" font-weight=\"bold\">Wake-up latency at {:.0f} Hz: osteon loop (blue) beside the bare clock_nanosleep loop (grey)</text>\n",
                   kLeft, r.options.rate_hz);
  s += fmt::format("<text x=\"{}\" y=\"40\" fill=\"#444\">{} cycles each, {}; p99 {} vs {} (ratio {:.3f}); log-log axes</text>\n", kLeft,
                   r.osteon_s.samples, r.realtime ? "SCHED_FIFO" : "normal scheduler", us(r.osteon_s.p99), us(r.bare_s.p99), r.p99_ratio());
  // Axes and grid.
  for (int d = 0; d >= static_cast<int>(ymin); --d) {
    const double y = kTop + ph * (d / ymin);
    s += fmt::format("<line x1=\"{}\" y1=\"{:.1f}\" x2=\"{}\" y2=\"{:.1f}\" stroke=\"#ddd\"/>\n", kLeft, y, kLeft + pw, y);
    s += fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\">{}%</text>\n", kLeft - 6, y + 4, fmt::format("{:g}", 100.0 * std::pow(10.0, d)));
  }
  s += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\" stroke=\"black\"/><line x1=\"{0}\" y1=\"{2}\" x2=\"{3}\" y2=\"{2}\" stroke=\"black\"/>\n",
                   kLeft, kTop, kTop + ph, kLeft + pw);
  for (int k = 0; k <= nb; k += 4) {
    const double x = kLeft + bw * k;
    s += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1}\" x2=\"{0:.1f}\" y2=\"{2}\" stroke=\"black\"/><text x=\"{0:.1f}\" y=\"{3}\" text-anchor=\"middle\">{4}</text>\n",
                     x, kTop + ph, kTop + ph + 5, kTop + ph + 20, (edge(k) >= 100'000 ? fmt::format("{:.0f}", static_cast<double>(edge(k)) / 1e3) : fmt::format("{:.3g}", static_cast<double>(edge(k)) / 1e3)));
  }
  s += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">wake-up latency (microseconds, log scale)</text>\n", kLeft + pw / 2, kHeight - 25);
  s += fmt::format("<text transform=\"translate(18 {}) rotate(-90)\" text-anchor=\"middle\">share of cycles (log scale)</text>\n", kTop + ph / 2);
  for (int k = 0; k < nb; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const double x = kLeft + bw * k;
    for (const auto& [cls, c, n, dx, color] : {std::tuple{"bar-bare", cb[i], r.bare.size(), 0.05, "#999"},
                                                std::tuple{"bar-osteon", co[i], r.osteon.size(), 0.5, "#2a6fdb"}}) {
      if (c == 0) continue;
      const double y = ys(c, n);
      s += fmt::format("<rect class=\"{}\" data-lo-ns=\"{}\" data-hi-ns=\"{}\" data-count=\"{}\" x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" fill=\"{}\"/>\n",
                       cls, edge(k), edge(k + 1), c, x + bw * dx, y, bw * 0.45, kTop + ph - y, color);
    }
  }
  // p99 markers.
  auto xpos = [&](std::int64_t ns) { return kLeft + bw * (4.0 * std::log2(static_cast<double>(std::max<std::int64_t>(ns, 1))) - k0); };
  for (const auto& [name, v, color] : {std::tuple{"bare p99", r.bare_s.p99, "#666"}, std::tuple{"osteon p99", r.osteon_s.p99, "#2a6fdb"}}) {
    const double x = std::clamp(xpos(v), kLeft, kLeft + pw);
    s += fmt::format("<line class=\"p99\" x1=\"{0:.1f}\" y1=\"{1}\" x2=\"{0:.1f}\" y2=\"{2}\" stroke=\"{3}\" stroke-dasharray=\"4 3\"/>"
                     "<text x=\"{0:.1f}\" y=\"{4}\" fill=\"{3}\" text-anchor=\"middle\">{5}</text>\n",
                     x, kTop, kTop + ph, color, name == std::string("bare p99") ? kTop + 12 : kTop + 26, name);
  }
  // Legend.
  s += fmt::format("<rect x=\"{0}\" y=\"{1}\" width=\"12\" height=\"12\" fill=\"#999\"/><text x=\"{2}\" y=\"{3}\">bare clock_nanosleep loop</text>\n"
                   "<rect x=\"{0}\" y=\"{4}\" width=\"12\" height=\"12\" fill=\"#2a6fdb\"/><text x=\"{2}\" y=\"{5}\">osteon loop (demo mannequin)</text>\n",
                   kLeft + pw - 230, kTop + 20, kLeft + pw - 212, kTop + 31, kTop + 38, kTop + 49);
  s += "</svg>\n";
  return s;
}

}  // namespace osteon
