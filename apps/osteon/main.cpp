// osteon: the command line. Subcommands:
//   osteon demo [--seconds N]                  the built-in mannequin, walking, in process
//   osteon run CONFIG [--seconds N] [--record DIR]  the loop on a mannequin config
//   osteon check CONFIG                        validate a config without touching hardware
//   osteon calibrate CONFIG --zero             capture the current pose as zero, write the file
//   osteon frames ANATOMY.json [--recipe FILE] [--robust] [--bones A,B,...] [-o OUT.json]
//   osteon frames --builtin [...]
//   osteon generate -o DIR [--vertices N] [--format obj|ply|stl] [--jitter M] [--seed S]
//   osteon export ANATOMY.json|--builtin [--recipe FILE] [--poses POSES.jsonl | --recording DIR --config CONFIG] -o OUT.glb
//   osteon replay DIR CONFIG [--poses FILE] [--speed X | --as-fast-as-possible] [--strict]
//   osteon bench [--seconds N] [--rate HZ] [--json] [--svg FILE]
//   osteon figure ANATOMY.json|--builtin [--recipe FILE] -o OUT.svg
//   osteon register [--template generic|MANIFEST] MESH[=PART,...]... -o OUT.json [--report R.json]
//   osteon watch [--domain N] [--partition P] [--seconds S] [--json]   the mannequins on DDS
// Exit status: 0 success, 2 bad input or usage (one message on stderr), 1 internal error;
// osteon replay --strict: 3 when the recording has incomplete cycles (items lost while recording).
#include <osteon/bridge/bridge.hpp>
#include <osteon/bridge/bench.hpp>
#include <osteon/bridge/outputs_sink.hpp>
#include <osteon/bridge/pipeline.hpp>
#include <osteon/bridge/service_notify.hpp>
#include <osteon/rt_core/clock.hpp>
#include <osteon/rt_core/step.hpp>
#include <osteon/hil_mocks/mock_mannequin_transports.hpp>

#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/viz/figure.hpp>
#include <osteon/viz/gltf_export.hpp>
#include <osteon/outputs/build_info.hpp>
#if OSTEON_HAVE_DDS
#include <osteon/dds/dds.hpp>
#define OSTEON_DDS_SUMMARY "DDS output: yes (Eclipse Cyclone DDS " OSTEON_CYCLONEDDS_VERSION "; osteon watch)"
#else
#define OSTEON_DDS_SUMMARY "DDS output: no (built with OSTEON_WITH_DDS=OFF)"
#endif
#include <osteon/web/server.hpp>

#include "register_cmd.hpp"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <ctime>
#include <vector>
#include <thread>
#include <unistd.h>
#include <poll.h>
#include <pthread.h>
#include <sys/signalfd.h>
#include <cerrno>
#include <cstring>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

namespace {

constexpr int kBadInput = 2;

int report(const osteon::Error& e) {
  fmt::print(stderr, "osteon: {}\n", e.message);
  return kBadInput;
}

struct FramesArgs {
  std::string anatomy;
  bool builtin = false;
  std::string recipe;
  bool robust = false;
  std::string out;
  bool quiet = false;
  bool partial = false;  // osteon frames: skip the bones a partial anatomy lacks regions for
  std::string bones;     // osteon frames --bones: comma-separated bones that must be computed
};

// The anatomy (manifest or built-in), the recipe and the frames: what every subcommand starts from.
struct Loaded {
  osteon::Anatomy anatomy;
  osteon::Recipe recipe;
  std::vector<osteon::BoneFrame> frames;
  std::vector<osteon::SkippedBone> skipped;  // FramesArgs::partial only
};

osteon::Result<Loaded> load(const FramesArgs& a) {
  Loaded l;
  if (a.builtin) {
    l.anatomy = osteon::generate_skeleton().anatomy;
  } else {
    auto loaded = osteon::load_anatomy(a.anatomy);
    if (!loaded) return std::unexpected(loaded.error());
    l.anatomy = std::move(*loaded);
  }
  if (a.recipe.empty()) {
    l.recipe = osteon::builtin_recipe();
  } else {
    auto r = osteon::load_recipe(a.recipe);
    if (!r) return std::unexpected(r.error());
    l.recipe = std::move(*r);
  }
  osteon::FrameOptions opt;
  opt.robust = a.robust;
  opt.allow_partial = a.partial;
  for (std::size_t start = 0; start <= a.bones.size();) {
    const std::size_t comma = std::min(a.bones.find(',', start), a.bones.size());
    if (comma > start) opt.required_bones.push_back(a.bones.substr(start, comma - start));
    start = comma + 1;
  }
  auto frames = osteon::compute_available_frames(l.anatomy, l.recipe, opt);
  if (!frames) return std::unexpected(frames.error());
  l.frames = std::move(frames->bones);
  l.skipped = std::move(frames->skipped);
  return l;
}

int write_text(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return 0;
  }
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  if (!f) {
    fmt::print(stderr, "osteon: {}: cannot write output\n", path);
    return kBadInput;
  }
  return 0;
}

int run_frames(const FramesArgs& a) {
  auto l = load(a);
  if (!l) return report(l.error());
  const auto& [anatomy, recipe, frames, skipped] = *l;
  if (const int rc = write_text(a.out, osteon::frames_to_json(osteon::FrameSet{frames, skipped})); rc != 0) return rc;
  if (!a.quiet) {
    fmt::print(stderr, "{}: {} vertices, {} regions, {} bones{}{}\n", anatomy.source, anatomy.mesh.vertices.size(),
               anatomy.regions.size(), frames.size(),
               skipped.empty() ? std::string() : fmt::format(" ({} skipped: a partial anatomy)", skipped.size()),
               a.robust ? " (robust)" : "");
    fmt::print(stderr, "{}", osteon::frames_summary(frames));
  }
  // Even with -q: the output lacks these bones.
  fmt::print(stderr, "{}", osteon::skipped_summary(skipped));
  return 0;
}

// Keeps every replayed cycle's pose as a PoseRecord (for the glTF animation; not real-time).
struct CollectPoses final : osteon::PoseSink {
  std::vector<osteon::PoseRecord> records;
  std::int64_t t0 = 0;
  const std::vector<std::string>* names = nullptr;
  void publish(const osteon::CycleSnapshot& s) noexcept override {
    if (records.empty()) t0 = s.t_ns;
    osteon::PoseRecord r;
    r.seq = static_cast<std::int64_t>(records.size());
    r.t = static_cast<double>(s.t_ns - t0) * 1e-9;
    for (std::size_t b = 0; b < s.bone_count; ++b) {
      const auto& p = s.bones[b].position;
      const auto& q = s.bones[b].orientation;
      r.bones.push_back({(*names)[b], glm::dvec3(p[0], p[1], p[2]), glm::dquat(q[0], q[1], q[2], q[3])});
    }
    records.push_back(std::move(r));  // (not real-time: the export's replay)
  }
};

// The poses of a recording replayed through a config, as fast as possible.
osteon::Result<std::vector<osteon::PoseRecord>> replay_poses(const std::string& dir, const std::string& config) {
  auto replay = osteon::Replay::open(dir);
  if (!replay) return std::unexpected(replay.error());
  auto factory = osteon::replay_transports(**replay);
  auto m = osteon::load_mannequin(config, *factory);
  if (!m) return std::unexpected(m.error());
  auto state = std::make_unique<osteon::PoseState>(*m->model);
  CollectPoses collect;
  collect.names = &m->model->bone_names;
  osteon::PoseSink* sinks[] = {&collect};
  std::atomic<bool> never{false};
  auto n = osteon::run_replay(*m, **replay, *state, sinks, {.speed = 0.0}, never);
  if (!n) return std::unexpected(n.error());
  return std::move(collect.records);
}

int run_export(const FramesArgs& a, const std::string& poses_path, const std::string& recording, const std::string& rec_config) {
  auto l = load(a);
  if (!l) return report(l.error());
  std::optional<osteon::SkinRanges> skin;
  if (!a.builtin) {
    auto s = osteon::load_skin_ranges(a.anatomy);
    if (!s) return report(s.error());
    skin = std::move(*s);
  }
  auto vertex_bone = osteon::assign_vertices(l->anatomy, l->recipe, l->frames, skin ? &*skin : nullptr);
  if (!vertex_bone) return report(vertex_bone.error());
  std::vector<osteon::PoseRecord> poses;
  std::string poses_source = poses_path;
  if (!poses_path.empty()) {
    auto p = osteon::load_poses(poses_path);
    if (!p) return report(p.error());
    poses = std::move(*p);
  } else if (!recording.empty()) {
    auto p = replay_poses(recording, rec_config);
    if (!p) return report(p.error());
    poses = std::move(*p);
    poses_source = fmt::format("the recording {} replayed through {}", recording, rec_config);
  }
  auto written = osteon::write_glb(l->anatomy, l->frames, *vertex_bone, poses, a.out, poses_source);
  if (!written) return report(written.error());
  if (!a.quiet)
    fmt::print(stderr, "wrote {} ({} vertices, {} bones, {})\n", a.out, l->anatomy.mesh.vertices.size(), l->frames.size(),
               poses.empty() ? std::string("no animation") : fmt::format("{} animation keyframes", poses.size()));
  return 0;
}

int run_figure(const FramesArgs& a) {
  auto l = load(a);
  if (!l) return report(l.error());
  if (const int rc = write_text(a.out, osteon::frames_svg(l->anatomy, l->frames)); rc != 0) return rc;
  if (!a.quiet) fmt::print(stderr, "wrote {} ({} bones)\n", a.out, l->frames.size());
  return 0;
}

// The options every frames-based subcommand shares.
void add_input_options(CLI::App* cmd, FramesArgs& a) {
  cmd->add_option("anatomy", a.anatomy, "anatomy manifest (osteon-anatomy/1 JSON)");
  cmd->add_flag("--builtin", a.builtin, "use the built-in generic model instead of a manifest");
  cmd->add_option("--recipe", a.recipe, "bone recipe (osteon-recipe/1 JSON); default: the seed's 13 bones");
  cmd->add_flag("--robust", a.robust, "set aside grossly misregistered vertices (see README)");
  cmd->add_flag("-q,--quiet", a.quiet, "no summary on stderr");
}

std::atomic<bool> g_stop{false};
std::atomic<bool> g_reload{false};
std::atomic<bool> g_stall{false};  // --test-stall-signal: SIGUSR2 stalls the loop
extern "C" void on_signal(int sig) {
  if (sig == SIGHUP) {
    g_reload.store(true);
  } else if (sig == SIGUSR2) {
    g_stall.store(true);
  } else {
    g_stop.store(true);
  }
}

// `osteon run` / `demo`: SIGINT, SIGTERM and SIGHUP are blocked in every thread before the first
// one starts (the transports' link threads start at load), and this thread takes them from a
// signalfd: no signal handler runs on the real-time thread, or on any other.
sigset_t run_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  return set;
}
void block_run_signals() {
  const sigset_t set = run_signals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}
// The signals queued on `fd` (non-blocking) into g_stop / g_reload.
void take_signals(int fd) {
  signalfd_siginfo si{};
  while (::read(fd, &si, sizeof(si)) == static_cast<ssize_t>(sizeof(si))) on_signal(static_cast<int>(si.ssi_signo));
}

std::string fmt_ns(std::int64_t ns) {
  if (ns < 10'000) return fmt::format("{} ns", ns);
  if (ns < 10'000'000) return fmt::format("{:.1f} us", static_cast<double>(ns) / 1e3);
  return fmt::format("{:.1f} ms", static_cast<double>(ns) / 1e6);
}

struct RunArgs {
  double seconds = 0.0;
  bool quiet = false;
  std::string stats;  // --stats FILE: counters and link events as JSON at exit
  osteon::OutputFlags outputs;
  std::string record;          // --record DIR
  double record_max_mb = 1024;  // --record-max-mb
  std::string config_path;     // for the recording's meta
  std::string dds_default_id;  // the DDS output's mannequin id without --dds-id / mannequin_id
  std::string web;             // --web [ADDR:]PORT (over the config's [web] listen)
  bool test_stall_signal = false;  // --test-stall-signal
  std::string seccomp;             // --seccomp-rt off|trap|kill (over the config's [loop] seccomp)
};

// --test-stall-signal (tests only: the board test's watchdog check): after SIGUSR2 the loop thread
// blocks in this sink until the process is told to stop, as a driver hanging in the cycle would.
// The cycle counter stands still, so the watchdog pings stop (ServiceNotifier::tick).
struct StallSink final : osteon::PoseSink {
  void publish(const osteon::CycleSnapshot& /*snapshot*/) noexcept override {
    if (!g_stall.load(std::memory_order_relaxed)) return;
    while (!g_stop.load(std::memory_order_relaxed)) {  // NOLINT: deliberately blocking (the test's stall)
      const timespec ts{0, 10'000'000};
      nanosleep(&ts, nullptr);
    }
  }
};

// The operator page (`--web`, or the config's [web] listen), before the loop starts: its own
// snapshot reader. nullptr (and no error) when neither asks for it.
osteon::Result<std::unique_ptr<osteon::WebServer>> start_web(osteon::Pipeline& p, const RunArgs& a) {
  const std::string& listen = a.web.empty() ? p.mannequin().web_listen : a.web;
  if (listen.empty()) return std::unique_ptr<osteon::WebServer>();
  auto addr = osteon::parse_web_listen(listen);
  if (!addr) return std::unexpected(osteon::Error{addr.error().kind, "--web " + addr.error().message});
  auto reader = p.add_snapshot_reader();
  if (!reader) return std::unexpected(reader.error());
  osteon::WebOptions wo;
  wo.listen = *addr;
  auto server = osteon::WebServer::start(p, **reader, wo);
  if (!server) return std::unexpected(server.error());
  const bool loopback = addr->address.starts_with("127.") || addr->address == "::1";
  fmt::print(stderr, "osteon: web: operator page on {} ({}; read-only)\n", (*server)->url(),
             loopback ? "this machine only" : "reachable from the network: see README, \"The operator page\"");
  fmt::print(stderr, "osteon: web: calibration-zero token {}\n", (*server)->token());
  return server;
}

void print_rt_log(osteon::RtLog& log, bool tty) {
  log.drain([&](const osteon::RtLogMessage& msg) {
    fmt::print(stderr, "{}osteon: [{:.3f}] {}\n", tty ? "\r\33[K" : "", static_cast<double>(msg.t_ns) * 1e-9, msg.view());
  });
}

// The pipeline runs the loop on its own thread; this thread shows the status (from the cycle's
// snapshot), handles signals, and prints the summary with the wake-up latency histogram.
int run_mannequin(std::unique_ptr<osteon::Pipeline> p, const RunArgs& a) {
  osteon::Mannequin& m = p->mannequin();
  block_run_signals();  // (already blocked before the load; kept for a caller that did not)
  const sigset_t signals = run_signals();
  const int sigfd = ::signalfd(-1, &signals, SFD_NONBLOCK | SFD_CLOEXEC);
  if (sigfd < 0) {
    fmt::print(stderr, "osteon: signalfd: {}\n", std::strerror(errno));
    return 1;
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } sigfd_closer{sigfd};
  const std::uint64_t max_cycles =
      a.seconds > 0 ? static_cast<std::uint64_t>(std::llround(a.seconds * m.loop.rate_hz)) : 0;
  fmt::print(stderr, "osteon: {} bones, {} channels, {} joints; {} at {:.0f} Hz\n", m.model->bone_count,
             m.model->channel_count, m.model->joint_count, m.source, m.loop.rate_hz);
  for (const auto& s : m.sources) fmt::print(stderr, "osteon: source: {}\n", s->describe());
  if (!a.seccomp.empty()) m.loop.seccomp = osteon::parse_seccomp_mode(a.seccomp).value_or(osteon::SeccompMode::off);
  StallSink stall;
  if (a.test_stall_signal) {
    std::signal(SIGUSR2, on_signal);
    if (auto ok = p->add_sink(stall); !ok) return report(ok.error());
    fmt::print(stderr, "osteon: --test-stall-signal: SIGUSR2 stalls the loop (tests only)\n");
  }
  // Under a service manager (Type=notify): READY=1 after the first completed cycle, WATCHDOG=1
  // from this (non-real-time) thread only while the loop's cycle counter advances.
  osteon::ServiceNotifier notifier = osteon::ServiceNotifier::from_environment();
  if (notifier.enabled())
    fmt::print(stderr, "osteon: service manager notification on, watchdog {}\n",
               notifier.watchdog_ns() > 0 ? fmt_ns(notifier.watchdog_ns()) : std::string("off"));
  // The config's [outputs.*], each replaced by its flag when given.
  if (auto ok = p->add_outputs(m.outputs.merged_over(a.outputs)); !ok) return report(ok.error());
  for (const auto& o : p->outputs()->outputs())
    fmt::print(stderr, "osteon: output: {}{}\n", o->kind(), o->local_port() ? fmt::format(" on port {}", o->local_port()) : "");
  const osteon::DdsFlags dds_flags = m.outputs.merged_over(a.outputs).dds;
  if (!dds_flags.enabled && (dds_flags.domain || !dds_flags.partition.empty() || !dds_flags.mannequin_id.empty()))
    return report({osteon::ErrorKind::invalid, "--dds-domain, --dds-partition and --dds-id need --dds (or an [outputs.dds] table)"});
#if OSTEON_HAVE_DDS
  // The DDS output: its own thread, reading the cycle's snapshot from its own triple buffer.
  std::unique_ptr<osteon::DdsOutput> dds;
  if (dds_flags.enabled) {
    auto reader = p->add_snapshot_reader();
    if (!reader) return report(reader.error());
    auto o = osteon::DdsOutput::create(osteon::dds_options(dds_flags, a.dds_default_id, m.loop.rate_hz, m.loop.priority), *m.model, **reader);
    if (!o) return report(o.error());
    if (auto ok = (*o)->start(); !ok) return report(ok.error());
    dds = std::move(*o);
    if (const auto w = dds->warning(); !w.empty()) fmt::print(stderr, "osteon: warning: {}\n", w);
    const auto& d = dds->options();
    fmt::print(stderr, "osteon: output: dds (domain {}, partition {}, id {}, world frame {}, {:.0f} Hz)\n", d.domain,
               d.partition.empty() ? "(default)" : d.partition, d.mannequin_id, d.world_frame,
               d.rate_hz > 0 && d.rate_hz < d.loop_rate_hz ? d.rate_hz : d.loop_rate_hz);
  }
#else
  if (dds_flags.enabled)
    return report({osteon::ErrorKind::invalid, "--dds / [outputs.dds]: this osteon was built without DDS (OSTEON_WITH_DDS=OFF)"});
#endif
  if (!a.record.empty()) {
    osteon::RecorderOptions ro;
    ro.dir = a.record;
    ro.max_bytes = static_cast<std::uint64_t>(a.record_max_mb * 1024 * 1024);
    ro.config = a.config_path;
    ro.rate_hz = m.loop.rate_hz;
    if (auto ok = p->record(ro); !ok) return report(ok.error());
    fmt::print(stderr, "osteon: recording the raw input to {} (at most {:.0f} MB)\n", a.record, a.record_max_mb);
  }
  auto web = start_web(*p, a);
  if (!web) return report(web.error());
  if (auto ok = p->start(max_cycles); !ok) return report(ok.error());
  const bool tty = isatty(STDERR_FILENO) != 0;
  std::uint64_t last_cycles = 0;
  auto last = std::chrono::steady_clock::now();
  auto snap = std::make_unique<osteon::CycleSnapshot>();
  const std::string ready_status = fmt::format("loop running at {:.0f} Hz", m.loop.rate_hz);
  bool stall_reported = false;
  bool seccomp_reported = m.loop.seccomp == osteon::SeccompMode::off;
  bool seccomp_fatal = false;
  std::size_t seccomp_traps = osteon::seccomp_trapped_count();
  while (p->running()) {
    take_signals(sigfd);
    if (g_stop.load()) p->stop();
    pollfd pfd{sigfd, POLLIN, 0};
    (void)::poll(&pfd, 1, 100);  // 100 ms, or at once on a signal
    print_rt_log(p->log(), tty);
    if (!seccomp_reported && (p->stats().seccomp_installed.load() || p->stats().seccomp_failed.load())) {
      if (p->stats().seccomp_installed.load())
        fmt::print(stderr, "osteon: seccomp: the allow-list is on the loop thread ({})\n", osteon::seccomp_mode_name(m.loop.seccomp));
      else if (m.loop.seccomp == osteon::SeccompMode::kill) {
        // Asked for the filter that kills: never run unfiltered instead (the reason is in the
        // real-time log, printed above).
        fmt::print(stderr, "osteon: seccomp kill: the filter could not be installed on the loop thread: stopping\n");
        seccomp_fatal = true;
        p->stop();
      }
      seccomp_reported = true;  // (trap: the failure is in the real-time log, printed above; the loop goes on)
    }
    if (const std::size_t t = osteon::seccomp_trapped_count(); t != seccomp_traps) {
      fmt::print(stderr, "{}osteon: seccomp: the loop thread made {} call(s) outside the allow-list, refused: {}\n",
                 tty ? "\n" : "", t - seccomp_traps, osteon::describe_seccomp_trapped());
      seccomp_traps = t;
    }
    if (g_stall.load() && !stall_reported) {
      fmt::print(stderr, "osteon: SIGUSR2: the loop stalls now (--test-stall-signal)\n");
      stall_reported = true;
    }
    const bool was_ready = notifier.ready();
    notifier.tick(p->stats().cycles.load(), osteon::monotonic_ns(), ready_status);
    if (!was_ready && notifier.ready()) fmt::print(stderr, "osteon: READY=1 sent (first cycle completed)\n");
    if (g_reload.exchange(false)) {
      notifier.notify("RELOADING=1");
      auto ok = p->reload_calibration();
      fmt::print(stderr, "{}osteon: SIGHUP: {}\n", tty ? "\n" : "", ok ? "calibration reloaded" : ok.error().message);
      notifier.notify(ok ? "READY=1\nSTATUS=calibration reloaded" : "READY=1\nSTATUS=calibration reload failed");
    }
    const auto now = std::chrono::steady_clock::now();
    if (a.quiet || now - last < std::chrono::seconds(1) || !p->latest(*snap)) continue;
    const double dt = std::chrono::duration<double>(now - last).count();
    std::uint64_t clients = 0;
    for (const auto& o : p->outputs()->outputs()) clients += o->counters().clients;
    fmt::print(stderr, "{}rate {:7.1f} Hz | wake-up p99 {:>9} max {:>9} | worst cycle {:>9} | overruns {} | stale {} | faulted {} | clients {}{}",
               tty ? "\r" : "", static_cast<double>(snap->loop.cycles - last_cycles) / dt,
               fmt_ns(p->stats().latency.percentile(0.99)), fmt_ns(snap->loop.worst_latency_ns),
               fmt_ns(snap->loop.worst_cycle_ns), snap->loop.overruns, snap->stale_channels, snap->faulted_channels,
               clients, tty ? "   " : "\n");
    last_cycles = snap->loop.cycles;
    last = now;
  }
  notifier.notify("STOPPING=1");
  p->stop();  // joins the loop, stops the recorder, the outputs send what is queued
  if (*web) (*web)->stop();
  print_rt_log(p->log(), tty);
#if OSTEON_HAVE_DDS
  if (dds) {
    dds->stop();
    const auto c = dds->counters();
    fmt::print(stderr, "osteon: output dds: {} published, {} skipped, {} decimated, {} write errors, {} deadlines missed; "
               "thread CPU {:.1f} ms ({:.2f}% of {:.1f} s)\n", c.published, c.skipped, c.decimated, c.write_errors,
               c.deadlines_missed, static_cast<double>(c.thread_cpu_ns) * 1e-6,
               c.thread_wall_ns > 0 ? 100.0 * static_cast<double>(c.thread_cpu_ns) / static_cast<double>(c.thread_wall_ns) : 0.0,
               static_cast<double>(c.thread_wall_ns) * 1e-9);
  }
#endif
  if (auto* rec = p->recorder()) {
    const auto rc = rec->counters();
    fmt::print(stderr, "osteon: recording {}: {} cycles, {} items, {} lost, {:.1f} MB{}\n", a.record, rc.cycles, rc.items, rc.lost,
               static_cast<double>(rc.bytes) / 1048576.0, rc.truncated ? " (stopped at the size limit)" : "");
  }
  if (!a.stats.empty())
    if (const int rc = write_text(a.stats, p->stats_json()); rc != 0) return rc;
  if (!a.quiet && tty) fmt::print(stderr, "\n");
  for (const auto& o : p->outputs()->outputs()) {
    const auto c = o->counters();
    fmt::print(stderr, "osteon: output {}: {} published, {} sent, {} dropped, {} send errors\n", o->kind(), c.published,
               c.sent, c.dropped, c.send_errors);
  }
  const auto& stats = p->stats();
  const std::uint64_t total = stats.latency.total();
  fmt::print(stderr, "osteon: {} cycles, {} overruns, {} readings; wake-up latency p50 {} p99 {} p99.9 {} max {}; worst cycle {}\n",
             stats.cycles.load(), stats.overruns.load(), stats.readings.load(), fmt_ns(stats.latency.percentile(0.5)),
             fmt_ns(stats.latency.percentile(0.99)), fmt_ns(stats.latency.percentile(0.999)),
             fmt_ns(stats.worst_latency_ns.load()), fmt_ns(stats.worst_cycle_ns.load()));
  fmt::print(stderr, "osteon: reading -> pose hand-off: p50 {} max {}\n", fmt_ns(stats.handoff.percentile(0.5)),
             fmt_ns(stats.worst_handoff_ns.load()));
  fmt::print(stderr, "osteon: wake-up latency histogram (cycles per bucket):\n");
  for (std::size_t k = 0; k < stats.latency.buckets.size(); ++k) {
    const std::uint64_t n = stats.latency.buckets[k].load();
    if (n == 0) continue;
    const int bar = static_cast<int>(std::ceil(50.0 * static_cast<double>(n) / static_cast<double>(total)));
    fmt::print(stderr, "  {:>9} .. {:>9}  {:>9}  {}\n", fmt_ns(std::int64_t{1} << k), fmt_ns(std::int64_t{2} << k), n,
               std::string(static_cast<std::size_t>(bar), '#'));
  }
  const osteon::SkeletonModel& model = p->model();
  for (std::size_t b = 0; b < model.bone_count; ++b) {
    const auto& bp = p->state().bones[b];
    if (b < 3 || !a.quiet)
      fmt::print(stderr, "  {:<12} position [{:8.4f} {:8.4f} {:8.4f}]  rotation [{:7.4f} {:7.4f} {:7.4f} {:7.4f}]{}\n",
                 model.bone_names[b], bp.position.x, bp.position.y, bp.position.z, bp.orientation.w, bp.orientation.x,
                 bp.orientation.y, bp.orientation.z, bp.flags ? " (flags)" : "");
  }
  return seccomp_fatal ? 1 : 0;
}

int run_replay_cmd(const std::string& dir, const std::string& config, double speed, const RunArgs& a, bool strict) {
  auto replay = osteon::Replay::open(dir);
  if (!replay) return report(replay.error());
  auto factory = osteon::replay_transports(**replay);
  auto m = osteon::load_mannequin(config, *factory);
  if (!m) return report(m.error());
  auto state = std::make_unique<osteon::PoseState>(*m->model);
  auto sink = osteon::OutputsSink::create(m->outputs.merged_over(a.outputs), *m->model);
  if (!sink) return report(sink.error());
  osteon::PoseSink* sinks[] = {sink->get()};
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  auto n = osteon::run_replay(*m, **replay, *state, sinks, {.speed = speed}, g_stop);
  (*sink)->stop();
  if (!n) return report(n.error());
  const std::uint64_t incomplete = (*replay)->incomplete_cycles();
  // Always said (even with -q): these cycles replay without the items the recorder lost.
  if (incomplete > 0)
    fmt::print(stderr, "osteon: {} of {} cycles incomplete (items lost while recording; they replay without them), the first at {} ns\n",
               incomplete, *n, (*replay)->first_incomplete_wake_ns());
  if (!a.quiet) {
    fmt::print(stderr, "osteon: replayed {} cycles of {} through {}\n", *n, dir, config);
    for (const auto& o : (*sink)->outputs()) {
      const auto c = o->counters();
      fmt::print(stderr, "osteon: output {}: {} published, {} sent, {} dropped\n", o->kind(), c.published, c.sent, c.dropped);
    }
  }
  return strict && incomplete > 0 ? 3 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"osteon: a patient mannequin drives the virtual skeleton"};
  app.require_subcommand(1);
  // The cycle's fast path: the build this CPU runs, of those compiled in (rt_core's step.hpp).
  std::string fast_path = std::string("Fast path: ") + osteon::fast_variant().name + " (compiled:";
  for (const auto& v : osteon::fast_step_variants()) fast_path += std::string(" ") + v.name;
  fast_path += ")";
  app.set_version_flag("--version", std::string("osteon 0.1.0\n") + osteon::kOutputsBuildSummary + "\n" + OSTEON_DDS_SUMMARY +
                                        "\n" + fast_path);

  FramesArgs fa;
  auto* frames = app.add_subcommand("frames", "compute every bone's local frame from a labelled anatomy");
  add_input_options(frames, fa);
  frames->add_option("-o,--output", fa.out, "write the JSON here instead of stdout");
  frames->add_option("--bones", fa.bones,
                     "comma-separated bones that must be computed (a partial anatomy skips the bones it lacks regions for)");
  fa.partial = true;

  FramesArgs ea;
  std::string poses;
  auto* exp = app.add_subcommand("export", "write the skinned skeleton as glTF 2.0 binary (.glb)");
  add_input_options(exp, ea);
  std::string exp_recording, exp_config;
  auto* exp_poses = exp->add_option("--poses", poses, "recorded poses (JSON lines) to add as an animation");
  auto* exp_rec = exp->add_option("--recording", exp_recording, "a recording (osteon run --record DIR), replayed through --config")
                      ->excludes(exp_poses);
  exp->add_option("--config", exp_config, "the mannequin config to replay --recording through")->needs(exp_rec);
  exp_rec->needs("--config");
  exp->add_option("-o,--output", ea.out, "the .glb to write")->required();

  FramesArgs fg;
  auto* fig = app.add_subcommand("figure", "draw the frames as an SVG (front and side views)");
  add_input_options(fig, fg);
  fig->add_option("-o,--output", fg.out, "the .svg to write ('-': stdout)")->required();

  std::string gen_dir, gen_format = "obj";
  std::size_t gen_vertices = 24000;
  double gen_jitter = 0.0, gen_scale = 1.0;
  std::uint32_t gen_seed = 1;
  auto* gen = app.add_subcommand("generate", "write the built-in generic model (mesh + manifest) to a folder");
  gen->add_option("-o,--output", gen_dir, "output folder")->required();
  gen->add_option("--vertices", gen_vertices, "approximate total vertex count")->check(CLI::Range(100, 50000000));
  gen->add_option("--format", gen_format, "mesh format")->check(CLI::IsMember({"obj", "ply", "stl"}));
  gen->add_option("--jitter", gen_jitter, "move each region centre by up to this much per axis (metres)");
  gen->add_option("--scale", gen_scale, "uniform scale of the patient");
  gen->add_option("--seed", gen_seed, "random seed for --jitter");

  RunArgs ra;
  std::string config;
  auto* demo = app.add_subcommand("demo", "the built-in generic skeleton driven by an in-process mock mannequin, walking");
  demo->add_option("--seconds", ra.seconds, "stop after this many seconds (default: until Ctrl-C)");
  demo->add_flag("-q,--quiet", ra.quiet, "no live status");
  auto add_output_flags = [&](CLI::App* sc) {
    sc->add_option("--poses", ra.outputs.poses, "write one JSON line per cycle (seq, t, bones) to FILE");
    sc->add_option("--igtl", ra.outputs.igtl, "serve OpenIGTLink TDATA on [HOST:]PORT (default host 127.0.0.1)");
    sc->add_option("--udp", ra.outputs.udp, "send the UDP pose stream (docs/udp-pose-stream.md) to HOST:PORT");
    sc->add_option("--shm", ra.outputs.shm, "publish to POSIX shared memory /osteon-NAME (osteon_client.h)");
  };
  add_output_flags(demo);
  auto add_dds_flags = [&](CLI::App* sc) {
    sc->add_flag("--dds", ra.outputs.dds.enabled, "publish on DDS: osteon/skeleton, osteon/description, ROS 2's rt/tf and rt/tf_static");
    sc->add_option_function<std::uint32_t>("--dds-domain", [&](const std::uint32_t& v) { ra.outputs.dds.domain = v; },
                                          "DDS domain id (default 0; overrides [outputs.dds] domain)")
        ->check(CLI::Range(0, 232));
    sc->add_option("--dds-partition", ra.outputs.dds.partition, "DDS partition (default: none, as ROS 2)");
    sc->add_option("--dds-id", ra.outputs.dds.mannequin_id, "the mannequin's id on DDS (demo: demo; run: the config's file name)");
  };
  add_dds_flags(demo);
  auto add_record_flags = [&](CLI::App* sc) {
    sc->add_option("--record", ra.record, "keep the raw input traffic in DIR (docs/recording.md)");
    sc->add_option("--record-max-mb", ra.record_max_mb, "stop recording at this size (MB, all logs)")->check(CLI::PositiveNumber);
  };
  add_record_flags(demo);
  auto add_web_flag = [&](CLI::App* sc) {
    sc->add_option("--web", ra.web, "serve the operator page on [ADDR:]PORT (default address 127.0.0.1; README, \"The operator page\")");
  };
  add_web_flag(demo);
  auto* run = app.add_subcommand("run", "run the real-time loop on a mannequin config");
  run->add_option("config", config, "mannequin config (TOML, osteon-mannequin/1)")->required();
  run->add_option("--seconds", ra.seconds, "stop after this many seconds (default: until SIGINT/SIGTERM)");
  run->add_flag("-q,--quiet", ra.quiet, "no live status");
  run->add_option("--stats", ra.stats, "at exit, write the sources' counters and link state changes as JSON to FILE");
  run->add_flag("--test-stall-signal", ra.test_stall_signal,
                "tests only: SIGUSR2 makes the loop stall (checks a service manager's watchdog)");
  add_output_flags(run);
  add_dds_flags(run);
  add_record_flags(run);
  add_web_flag(run);
  auto add_seccomp_flag = [&](CLI::App* sc) {
    sc->add_option("--seccomp-rt", ra.seccomp,
                   "system-call allow-list on the loop thread: off, trap (count and refuse others) or kill "
                   "(over the config's [loop] seccomp; README, \"The real-time thread does only reads and the clock\")")
        ->check(CLI::IsMember({"off", "trap", "kill"}));
  };
  add_seccomp_flag(run);
  add_seccomp_flag(demo);
  std::string replay_dir;
  double replay_speed = 1.0;
  bool replay_afap = false;
  auto* replay = app.add_subcommand("replay", "feed a recording through a config's decoding and core");
  replay->add_option("dir", replay_dir, "the recording (osteon run --record DIR)")->required();
  replay->add_option("config", config, "mannequin config (TOML, osteon-mannequin/1)")->required();
  auto* speed_opt = replay->add_option("--speed", replay_speed, "play at this multiple of the recorded speed")->check(CLI::PositiveNumber);
  replay->add_flag("--as-fast-as-possible", replay_afap, "do not pace the cycles")->excludes(speed_opt);
  replay->add_flag("-q,--quiet", ra.quiet, "no summary");
  bool replay_strict = false;
  replay->add_flag("--strict", replay_strict, "exit with status 3 if the recording has incomplete cycles (items lost while recording)");
  add_output_flags(replay);
  osteon::BenchOptions bo;
  bool bench_json = false;
  std::string bench_svg;
  auto* bench = app.add_subcommand("bench", "osteon's loop wake-up latency against a bare clock_nanosleep loop, same run");
  bench->add_option("--seconds", bo.seconds, "seconds of each loop (default 10)")->check(CLI::Range(0.01, 86400.0));
  bench->add_option("--rate", bo.rate_hz, "loop rate in Hz (default 1000)")->check(CLI::Range(1.0, 20000.0));
  bench->add_flag("--json", bench_json, "print the result as JSON on stdout");
  bench->add_option("--svg", bench_svg, "draw the latency histogram (both loops) to FILE");
  double watch_seconds = 0.0;
  std::uint32_t watch_domain = 0;
  std::string watch_partition;
  bool watch_json = false;
  auto* watch = app.add_subcommand("watch", "every mannequin on a DDS domain, one line each, refreshed live");
  watch->add_option("--domain", watch_domain, "DDS domain id (default 0)")->check(CLI::Range(0, 232));
  watch->add_option("--partition", watch_partition, "only this partition (default: every partition)");
  watch->add_option("--seconds", watch_seconds, "stop after this many seconds (default: until Ctrl-C)");
  watch->add_flag("--json", watch_json, "one JSON object per mannequin per refresh (id, rate_hz, latency_ms, stale, clamped, deadlines_missed, alive)");
  auto* check = app.add_subcommand("check", "validate a mannequin config without touching hardware");
  check->add_option("config", config, "mannequin config")->required();
  bool check_print = false;
  check->add_flag("--print", check_print, "write the resolved config (includes, defaults, overrides applied) as TOML");
  bool zero = false;
  double settle = 0.3;
  auto* calibrate = app.add_subcommand("calibrate", "capture calibration from the mannequin");
  calibrate->add_option("config", config, "mannequin config (with a [calibration] file)")->required();
  calibrate->add_flag("--zero", zero, "the current pose is the neutral pose")->required();
  calibrate->add_option("--settle", settle, "seconds of readings before the capture");

  const auto reg_cmd = osteon::cli::add_register_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kBadInput;
  }
  try {
    for (const auto& [cmd, args] : {std::pair{frames, &fa}, std::pair{exp, &ea}, std::pair{fig, &fg}}) {
      if (*cmd && args->builtin == !args->anatomy.empty()) {
        fmt::print(stderr, "osteon: {}: give either ANATOMY.json or --builtin\n", cmd->get_name());
        return kBadInput;
      }
    }
    if (*reg_cmd.cmd) return reg_cmd.run();
    // kind = "mock" transports (the demo's) are the mock mannequin; the others the real drivers.
    osteon::MockMannequinTransports transports;
    if (*demo || *run) block_run_signals();  // before any thread starts
    if (*demo) {
      auto p = osteon::Pipeline::parse(osteon::demo_config_text(), "<built-in demo>", ".", &transports);
      if (!p) return report(p.error());
      ra.config_path = "<built-in demo> (examples/demo-mannequin.toml)";
      ra.dds_default_id = "demo";
      return run_mannequin(std::move(*p), ra);
    }
    if (*run) {
      auto p = osteon::Pipeline::load(config, &transports);
      if (!p) return report(p.error());
      ra.config_path = std::filesystem::absolute(config).string();
      ra.dds_default_id = std::filesystem::path(config).stem().string();
      return run_mannequin(std::move(*p), ra);
    }
    if (*bench) {
      auto m = osteon::parse_mannequin(osteon::demo_config_text(), "<built-in demo>", ".", true, &transports);
      if (!m) return report(m.error());
      std::signal(SIGINT, on_signal);
      std::signal(SIGTERM, on_signal);
      fmt::print(stderr, "osteon bench: {:.0f} s of each loop at {:.0f} Hz (the built-in demo mannequin)...\n", bo.seconds, bo.rate_hz);
      auto r = osteon::run_bench(*m, {}, bo, g_stop);
      if (bench_json)
        fmt::print("{}", osteon::bench_json(r));
      else
        fmt::print("{}", osteon::bench_text(r));
      if (!bench_svg.empty()) {
        std::ofstream out(bench_svg, std::ios::binary);
        out << osteon::bench_svg(r);
        if (!out) {
          fmt::print(stderr, "osteon: {}: cannot write\n", bench_svg);
          return kBadInput;
        }
        fmt::print(stderr, "osteon: wrote {}\n", bench_svg);
      }
      return 0;
    }
    if (*watch) {
#if OSTEON_HAVE_DDS
      std::signal(SIGINT, on_signal);
      std::signal(SIGTERM, on_signal);
      auto ok = osteon::run_watch({.domain = watch_domain, .partition = watch_partition, .seconds = watch_seconds,
                                   .refresh_s = 0.5, .json = watch_json}, g_stop);
      if (!ok) return report(ok.error());
      return 0;
#else
      (void)watch_domain;
      (void)watch_seconds;
      (void)watch_json;
      return report({osteon::ErrorKind::invalid, "watch: this osteon was built without DDS (OSTEON_WITH_DDS=OFF)"});
#endif
    }
    if (*replay) return run_replay_cmd(replay_dir, config, replay_afap ? 0.0 : replay_speed, ra, replay_strict);
    if (*check) {
      // Every error in one run; every override of an included rig listed.
      osteon::ConfigReport rep;
      auto m = osteon::load_mannequin(config, rep, false);
      if (!check_print || !m)
        for (const auto& o : rep.overrides) fmt::print("override: {} ({}:{})\n", o.what, o.file, o.line);
      if (!m) {
        for (const auto& e : rep.errors) fmt::print(stderr, "osteon: {}\n", e.message);
        if (rep.errors.size() > 1) fmt::print(stderr, "osteon: {}: {} errors\n", config, rep.errors.size());
        return kBadInput;
      }
      if (check_print) {
        fmt::print("{}", rep.resolved);
        return 0;
      }
      fmt::print("{}: ok: {} bones, {} channels, {} joints\n", config, m->model->bone_count, m->model->channel_count,
                 m->model->joint_count);
      return 0;
    }
    if (*calibrate) {
      auto m = osteon::load_mannequin(config, transports);
      if (!m) return report(m.error());
      if (m->calibration_file.empty()) {
        fmt::print(stderr, "osteon: {}: no [calibration] file to write\n", config);
        return kBadInput;
      }
      auto state = std::make_unique<osteon::PoseState>(*m->model);
      osteon::LoopStats stats;
      osteon::LoopOptions lo = m->loop;
      lo.priority = 0;
      lo.lock_memory = false;
      osteon::run_loop(*m, *state, lo, {}, stats, g_stop,
                               static_cast<std::uint64_t>(std::llround(settle * m->loop.rate_hz)));
      auto n = osteon::capture_zero(*m, *state, m->calibration_file);
      if (!n) return report(n.error());
      fmt::print(stderr, "osteon: {}: zero of {} channels written\n", m->calibration_file.string(), *n);
      return 0;
    }
    if (*frames) return run_frames(fa);
    if (*exp) return run_export(ea, poses, exp_recording, exp_config);
    if (*fig) return run_figure(fg);
    if (*gen) {
      osteon::GeneratorOptions go;
      go.target_vertices = gen_vertices;
      go.jitter = gen_jitter;
      go.scale = gen_scale;
      go.seed = gen_seed;
      const auto sk = osteon::generate_skeleton(go);
      auto written = osteon::write_skeleton(sk, gen_dir, "." + gen_format);
      if (!written) return report(written.error());
      fmt::print(stderr, "wrote {} ({} vertices, {} regions)\n", written->string(), sk.anatomy.mesh.vertices.size(),
                 sk.anatomy.regions.size());
      return 0;
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "osteon: internal error: {}\n", e.what());
    return 1;
  }
  return 0;
}
