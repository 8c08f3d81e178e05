#pragma once
// The bridge: a mannequin config (TOML, docs/mannequin-config.md) turned into a running loop:
// anatomy -> frames -> SkeletonModel; transports + decoders -> readings; step -> pose -> outputs.
#include <osteon/drivers/gpio.hpp>
#include <osteon/drivers/hid.hpp>
#include <osteon/drivers/socketcan.hpp>
#include <osteon/firmware_bridge/can_decoder.hpp>
#include <osteon/firmware_bridge/cia406.hpp>
#include <osteon/firmware_bridge/hid_map.hpp>
#include <osteon/firmware_bridge/quadrature.hpp>
#include <osteon/rt_core/rig_config.hpp>
#include <osteon/rt_core/step.hpp>

#include <osteon/bridge/recording.hpp>
#include <osteon/bridge/rt_log.hpp>
#include <osteon/bridge/seccomp.hpp>
#include <osteon/bridge/snapshot.hpp>

#include <array>
#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace osteon {

inline constexpr std::string_view kMannequinFormat = "osteon-mannequin/1";

// ---- work budgets (README, "Work budgets"; docs/mannequin-config.md) ----
// The most one source handles in one cycle; what is over budget stays in the kernel's (or the
// mock's) queue for the next cycle. Keys of a [[transports]] table: max_frames and
// max_error_frames (kind "can", "cia406"; max_frames also "mock"), max_reports ("hid"),
// max_edges ("gpio"). The defaults are sized for the mannequins of examples/ at 1 kHz.
struct CanBudget {
  std::size_t frames = 64;          // data frames a cycle (a full 1 Mbit/s bus: ~9 a millisecond)
  std::uint32_t error_frames = 32;  // error frames + malformed datagrams a cycle (SocketCAN)
};
inline constexpr std::size_t kDefaultMaxReports = 32;  // HID reports a cycle (USB HS: 8 a millisecond)
inline constexpr std::size_t kDefaultMaxEdges = 256;   // GPIO edges a cycle (4 encoders: ~33 at 2 rev/s)
inline constexpr std::size_t kMaxFramesLimit = 256;    // config limits (the cycle's 1,024 readings)
inline constexpr std::uint32_t kMaxErrorFramesLimit = 1024;
inline constexpr std::size_t kMaxReportsLimit = 256;
inline constexpr std::size_t kMaxEdgesLimit = 4096;

// Reads every transport it owns without blocking and decodes into readings.
class Source {
 public:
  virtual ~Source() = default;
  // noexcept, no allocation, never blocks: appends at most out.size() readings.
  virtual std::size_t poll(std::span<Reading> out, std::int64_t now_ns) noexcept = 0;
  [[nodiscard]] virtual std::string describe() const = 0;
  [[nodiscard]] virtual LinkState state() const noexcept = 0;
  // The transport's link counters (received, dropped, errors, reconnects). noexcept, no
  // allocation: the cycle copies them into its snapshot.
  [[nodiscard]] virtual LinkCounters counters() const noexcept = 0;
  // The decoders' integrity counters (reference protocol: CRC mismatches, rolling-counter
  // repeats and skips). noexcept, no allocation: the cycle copies them into its snapshot.
  [[nodiscard]] virtual IntegrityCounters integrity() const noexcept { return {}; }
  // What it reads, for a recording: the stream kind and (CAN) the interface name in can.log.
  [[nodiscard]] virtual RecordedTransport stream() const = 0;
  // The transport's and decoders' counters as one JSON object (osteon run --stats); not from
  // the real-time thread: read after the loop stopped. stats_json(Mannequin...) parses it (text
  // that is not JSON appears there as {"invalid_json": TEXT}).
  [[nodiscard]] virtual std::string stats_json() const { return "{}"; }
  // From now on every raw item it reads goes to `r` as transport `index` (nullptr: stop).
  void attach_recorder(Recorder* r, std::uint16_t index) noexcept {
    recorder_ = r;
    index_ = index;
  }

 protected:
  Recorder* recorder_ = nullptr;
  std::uint16_t index_ = 0;
};

[[nodiscard]] std::string_view link_state_name(LinkState s) noexcept;

// A kind = "mock" transport of a config: a mannequin simulated in process, sending the
// reference protocol (docs/protocol.md) on an in-process CAN bus named "mock0". The bridge only
// describes it; a transport factory that can simulate it (osteon::hil_mocks'
// MockMannequinTransports: `osteon demo`, the tests) builds it.
struct MockMannequinSpec {
  std::vector<std::string> joints;  // the protocol's joints, in order: the rig's channel names
  std::vector<double> zero_counts;  // each joint's 12-bit absolute encoder: count at angle 0
  std::vector<double> directions;   // +1 / -1
  bool fd = false;                  // one CAN FD frame instead of classic frames
  std::filesystem::path keyframes;  // CSV keyframes (mock_mannequin.hpp); empty: a walking gait
};

// Where the sources get their transports: the real drivers (default, device_transports()), a
// replay (replay_transports()), or the mocks of osteon::hil_mocks. The seam through which tests,
// replay and the demo plug in from outside: the bridge itself knows no mock.
// `index`: the transport's position in the config's [[transports]].
class TransportFactory {
 public:
  virtual ~TransportFactory() = default;
  virtual Result<std::unique_ptr<CanTransport>> can(std::size_t index, const SocketCanOptions& o) = 0;
  virtual Result<std::unique_ptr<HidTransport>> hid(std::size_t index, const HidOptions& o) = 0;
  virtual Result<std::unique_ptr<GpioTransport>> gpio(std::size_t index, const GpioOptions& o) = 0;
  // Default: refused (the real drivers cannot simulate a mannequin).
  virtual Result<std::unique_ptr<CanTransport>> mock(std::size_t index, const MockMannequinSpec& spec);
};
// The real drivers: SocketCAN, hidapi (hidraw), libgpiod.
[[nodiscard]] std::unique_ptr<TransportFactory> device_transports();
// Replay transports: each hands out what the recording's transport of the same index read in
// the current cycle. Fails when a config transport does not match the recording's.
[[nodiscard]] std::unique_ptr<TransportFactory> replay_transports(Replay& replay);

struct LoopOptions {
  double rate_hz = 1000.0;
  int priority = 80;  // SCHED_FIFO priority; 0: leave the scheduler alone
  int cpu = -1;       // CPU affinity; -1: any
  bool lock_memory = true;
  // The system-call allow-list on the loop's thread (seccomp.hpp; `[loop] seccomp`, `--seccomp-rt`):
  // installed after the thread's set-up, before its first cycle.
  SeccompMode seccomp = SeccompMode::off;
};

// The DDS output (README, "DDS"; a build with OSTEON_WITH_DDS): `--dds` and its `--dds-*` flags,
// or the config's [outputs.dds] table. Empty / unset fields take the defaults given here.
struct DdsFlags {
  bool enabled = false;                 // --dds, or an [outputs.dds] table
  std::optional<std::uint32_t> domain;  // --dds-domain N    domain = N        (default 0)
  std::string partition;                // --dds-partition P partition = "P"   (default: none, as ROS 2)
  std::string mannequin_id;             // --dds-id ID       mannequin_id = "ID" (demo: "demo"; run: the config's file name)
  std::string world_frame;              //                   world_frame = "F" (default "world")
  double rate_hz = 0.0;                 //                   rate_hz = R       (default: every cycle)
  double liveliness_ms = 0.0;           //                   liveliness_ms = L (default 500)
  // These, with every set field of `flags` in place of its own.
  [[nodiscard]] DdsFlags merged_over(const DdsFlags& flags) const {
    DdsFlags r = *this;
    r.enabled = enabled || flags.enabled;
    if (flags.domain) r.domain = flags.domain;
    for (auto [mine, theirs] : {std::pair{&r.partition, &flags.partition}, std::pair{&r.mannequin_id, &flags.mannequin_id},
                                std::pair{&r.world_frame, &flags.world_frame}})
      if (!theirs->empty()) *mine = *theirs;
    if (flags.rate_hz > 0) r.rate_hz = flags.rate_hz;
    if (flags.liveliness_ms > 0) r.liveliness_ms = flags.liveliness_ms;
    return r;
  }
};

// The outputs of a run: `osteon run`'s flags, or a config's [outputs.*] tables (a flag given
// on the command line overrides its table: merged_over).
struct OutputFlags {
  std::string poses;  // --poses FILE            [outputs.poses] path = "FILE"
  std::string igtl;   // --igtl [HOST:]PORT      [outputs.igtl] port = N (host = "...", or address = "[HOST:]PORT")
  std::string udp;    // --udp HOST:PORT         [outputs.udp] host = "...", port = N (or address = "HOST:PORT")
  std::string shm;    // --shm NAME              [outputs.shm] name = "NAME"
  DdsFlags dds;       // --dds [--dds-*]         [outputs.dds] (DdsFlags)
  // These, with every non-empty field of `flags` in place of its own.
  [[nodiscard]] OutputFlags merged_over(const OutputFlags& flags) const {
    OutputFlags r = *this;
    for (auto [mine, theirs] : {std::pair{&r.poses, &flags.poses}, std::pair{&r.igtl, &flags.igtl},
                                std::pair{&r.udp, &flags.udp}, std::pair{&r.shm, &flags.shm}})
      if (!theirs->empty()) *mine = *theirs;
    r.dds = dds.merged_over(flags.dds);
    return r;
  }
};

struct Mannequin {
  std::string source;
  OutputFlags outputs;  // the config's [outputs.*] (paths resolved against the config's folder)
  std::unique_ptr<SkeletonModel> model;
  // What the loop steps with: model, or a recalibrated copy installed by SIGHUP (swapped
  // atomically between cycles). The hand-over is epoch based (acquire_model / release_model on
  // the cycle's side, reload_calibration / reclaim_models on the reloading thread's): a cycle
  // announces the epoch it started in, and a replaced copy is freed, by the reloading thread,
  // once no cycle that started before its replacement is still running.
  std::atomic<const SkeletonModel*> active{nullptr};
  struct InstalledModel {
    std::unique_ptr<SkeletonModel> model;
    std::uint64_t replaced_in = 0;  // the epoch in which it stopped being active; 0: still active
  };
  std::vector<InstalledModel> retired;              // the installed copies not yet freed
  std::atomic<std::uint64_t> model_epoch{1};        // advanced by each install
  std::atomic<std::uint64_t> cycle_epoch{0};        // the epoch the running cycle started in; 0: none runs
  std::unique_ptr<std::mutex> reload_mutex = std::make_unique<std::mutex>();  // one reload at a time
  std::vector<std::unique_ptr<Source>> sources;
  LoopOptions loop;
  std::filesystem::path calibration_file;  // may be empty
  // The cycle's snapshot: filled once per cycle in `snapshot`, then copied into every reader's
  // triple buffer (readers are added before the loop starts: add_snapshot_reader).
  std::unique_ptr<CycleSnapshot> snapshot = std::make_unique<CycleSnapshot>();
  std::vector<std::unique_ptr<SnapshotChannel>> snapshot_readers;
  std::string web_listen;  // [web] listen = "ADDR:PORT" (empty: no operator page)

  Mannequin() = default;
  Mannequin(Mannequin&& o) noexcept
      : source(std::move(o.source)),
        outputs(std::move(o.outputs)),
        model(std::move(o.model)),
        active(o.active.load()),
        retired(std::move(o.retired)),
        model_epoch(o.model_epoch.load()),
        cycle_epoch(o.cycle_epoch.load()),
        reload_mutex(std::move(o.reload_mutex)),
        sources(std::move(o.sources)),
        loop(o.loop),
        calibration_file(std::move(o.calibration_file)),
        snapshot(std::move(o.snapshot)),
        snapshot_readers(std::move(o.snapshot_readers)),
        web_listen(std::move(o.web_listen)) {}
  // A new reader of the cycle's snapshots (load time, before the loop runs): one thread takes
  // from it (SnapshotChannel::take / front).
  SnapshotChannel& add_snapshot_reader() {
    snapshot_readers.push_back(std::make_unique<SnapshotChannel>());
    return *snapshot_readers.back();
  }
  Mannequin& operator=(Mannequin&&) = delete;
};

// What `osteon check` shows of a config: every error found in one run (each with its file, line
// and key as fields, also inside an included rig file), the included channels and joints it
// overrides, and the resolved config (`--print`: includes, defaults and overrides applied).
struct ConfigReport {
  std::vector<Error> errors;
  std::vector<RigOverride> overrides;
  std::string resolved;  // TOML that parses to the same mannequin (empty when there were errors)
};

// Where a relative `rig = "PATH"` is looked for after the config's own folder: the installed
// examples (${datadir}/osteon/examples), then the source tree's examples/ (a build).
[[nodiscard]] std::vector<std::filesystem::path> rig_search_dirs();

// Loads and validates the whole config (anatomy, rig, calibration, transports); opens the
// transports unless `open_devices` is false (`osteon check`). Errors carry file, line and key;
// the first is returned, all of them go to `report` (if given).
[[nodiscard]] Result<Mannequin> load_mannequin(const std::filesystem::path& config, bool open_devices = true);
[[nodiscard]] Result<Mannequin> load_mannequin(const std::filesystem::path& config, ConfigReport& report,
                                               bool open_devices = false);
[[nodiscard]] Result<Mannequin> parse_mannequin(std::string_view text, const std::string& source,
                                                const std::filesystem::path& base_dir, bool open_devices = true,
                                                TransportFactory* transports = nullptr, ConfigReport* report = nullptr);
[[nodiscard]] Result<Mannequin> load_mannequin(const std::filesystem::path& config, TransportFactory& transports);
// CiA 406 (CANopen) absolute encoders on one CAN interface, by configuration only: NMT "start
// remote node" when the bus comes up (and whenever a node reports boot-up or pre-operational),
// the heartbeat as freshness, the position from TPDO1. (Exposed for tests with a mock bus.)
[[nodiscard]] std::unique_ptr<Source> make_cia406_source(std::string what, std::unique_ptr<CanTransport> link,
                                                         const std::vector<Cia406Config>& nodes,
                                                         std::string interface = "can0", const CanBudget& budget = {});

// Reloads the calibration file into a copy of the model and installs it for the next cycle,
// then frees the replaced copies that no cycle can still use (reclaim_models). Any thread but
// the cycle's; reloads are serialised.
[[nodiscard]] Result<void> reload_calibration(Mannequin& m);
// The cycle's side of the model hand-over: the model to step with, held until release_model.
// Wait-free (two atomic loads and a store), never allocates or frees. One cycle at a time.
[[nodiscard]] const SkeletonModel& acquire_model(Mannequin& m) noexcept;
void release_model(Mannequin& m) noexcept;
// Frees the replaced model copies that no running cycle can use (not on the cycle's thread).
// Returns how many it freed.
std::size_t reclaim_models(Mannequin& m);
// The models alive: the loaded one and the installed copies not yet freed (at most 3 while a
// loop runs, 2 when none does: the loaded one and the active copy).
[[nodiscard]] std::size_t live_models(const Mannequin& m);
// Captures the current readings as the neutral pose ("this is zero") and writes the
// calibration file atomically.
[[nodiscard]] Result<std::size_t> capture_zero(const Mannequin& m, const PoseState& state, const std::filesystem::path& file);

// The operator page's address (`--web [ADDR:]PORT`, [web] listen = "ADDR:PORT"): ADDR a numeric
// IPv4 address or a bracketed IPv6 one ("[::1]"), 127.0.0.1 when left out; PORT 0..65535 (0: any
// free port, given on stderr). Errors say what is wrong with `text`.
struct WebListen {
  std::string address = "127.0.0.1";
  std::uint16_t port = 0;
};
[[nodiscard]] Result<WebListen> parse_web_listen(std::string_view text);
// capture_zero from a cycle's snapshot (the operator page: the daemon's own live readings, off
// the real-time thread): each channel seen and not faulted gets the zero that makes its current
// reading read 0. Writes the file atomically.
[[nodiscard]] Result<std::size_t> capture_zero(const Mannequin& m, const CycleSnapshot& snapshot,
                                               const std::filesystem::path& file);

// The reference protocol's DBC and HID report map (firmware_bridge/data), built in.
[[nodiscard]] std::string_view reference_dbc_text() noexcept;
[[nodiscard]] std::string_view reference_hid_map_text() noexcept;

// ---- the loop ----

// Wake-up latency histogram: bucket k counts latencies in [2^k, 2^(k+1)) ns (k = 0..39).
struct LatencyHistogram {
  std::array<std::atomic<std::uint64_t>, 40> buckets{};
  void add(std::int64_t ns) noexcept;
  [[nodiscard]] std::int64_t percentile(double p) const noexcept;  // upper edge of the bucket
  [[nodiscard]] std::uint64_t total() const noexcept;
};

struct LoopStats {
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> overruns{0};
  std::atomic<std::int64_t> worst_latency_ns{0};
  std::atomic<std::int64_t> worst_cycle_ns{0};
  std::atomic<std::uint32_t> stale_channels{0};
  std::atomic<std::uint32_t> faulted_channels{0};
  std::atomic<std::uint64_t> readings{0};
  std::atomic<std::uint64_t> backward_readings{0};  // readings older than their channel's last (ignored)
  LatencyHistogram latency;
  // Reading -> pose hand-off: from the earliest reading's timestamp of a cycle to the moment
  // its pose was handed to the sinks.
  LatencyHistogram handoff;
  std::atomic<std::int64_t> worst_handoff_ns{0};
  // clock_nanosleep failures other than EINTR (the cycle re-anchors its schedule on the clock and
  // goes on; the first and every 1000th are logged).
  std::atomic<std::uint64_t> sleep_errors{0};
  // The loop's seccomp filter (LoopOptions::seccomp): installed on its thread, or why not.
  std::atomic<bool> seccomp_installed{false};
  std::atomic<bool> seccomp_failed{false};
  std::atomic<SeccompMode> seccomp_mode{SeccompMode::off};  // the mode the loop was started with
};

// Optional extras of a run: a recorder, the real-time log, raw sample buffers (the bench).
struct LoopExtras {
  Recorder* recorder = nullptr;
  RtLog* log = nullptr;
  std::span<std::int64_t> latency_samples;  // wake-up latency of cycle k, while k < size
  std::span<std::int64_t> handoff_samples;  // reading -> hand-off of the k-th cycle with readings
  // Called on the loop's thread after its set-up (scheduler, affinity, memory lock), before the
  // first cycle, and after the last one (tests: a per-thread seccomp filter). May be empty.
  std::function<void()> on_thread_start;
  std::function<void()> on_thread_stop;
};

// Called once per cycle from the real-time thread after step: must not block or allocate.
// Every output reads the cycle's snapshot (snapshot.hpp): the cycle fills it once, then hands
// it to each sink (in the cycle: the per-cycle outputs copy it into their own lossless rings)
// and to each snapshot reader (latest-value consumers on other threads).
class PoseSink {
 public:
  virtual ~PoseSink() = default;
  virtual void publish(const CycleSnapshot& snapshot) noexcept = 0;
  // Not real-time (the replay): waits until the next publish will not drop for lack of room.
  virtual void wait_for_room() {}
  // The optional per-bone outputs this sink reads from the PoseState beside the snapshot
  // (step.hpp: kOutputMatrices...); the world pose is always there. A Pipeline requests the
  // union of its sinks' needs once, when the sink is added (load time).
  [[nodiscard]] virtual PoseOutputs pose_outputs() const noexcept { return kOutputWorldPose; }
};

// Runs the loop until `stop` is set or `max_cycles` (0: no limit) cycles ran. Prints one-line
// warnings for what it could not get (SCHED_FIFO, mlockall, affinity), then sets `ready` (if
// given) and starts the cycles. Returns the warnings.
std::vector<std::string> run_loop(Mannequin& m, PoseState& state, const LoopOptions& options,
                                  std::span<PoseSink* const> sinks, LoopStats& stats, const std::atomic<bool>& stop,
                                  std::uint64_t max_cycles = 0, const LoopExtras& extras = {},
                                  std::atomic<bool>* ready = nullptr);

// One cycle, as the loop, the replay, the tests and an embedding host run it: poll every
// source at `wake`, step, publish to the sinks, fill the cycle snapshot (with `stats`, the
// loop's statistics, when a loop runs it) and hand it to every snapshot reader. Returns the
// number of readings. noexcept, no allocation. The one cycle function of osteon.
std::size_t run_cycle(Mannequin& m, PoseState& state, std::span<Reading> buffer, std::int64_t wake,
                      std::span<PoseSink* const> sinks, Recorder* recorder, const LoopStats* stats = nullptr,
                      std::int64_t latency_ns = 0) noexcept;
// The sources' counters and link state changes as JSON (`osteon run --stats`; not real-time).
struct LinkEvent {
  std::int64_t t_ns = 0;
  std::size_t source = 0;
  LinkState state = LinkState::closed;
};
[[nodiscard]] std::string stats_json(const Mannequin& m, const LoopStats& stats, std::span<const LinkEvent> link_events);

struct ReplayOptions {
  double speed = 1.0;  // 0: as fast as possible
};
// Feeds a recording through the mannequin's sources (built with replay_transports) cycle by
// cycle at the recorded wake times. Returns the cycles replayed; errors name file and line.
[[nodiscard]] Result<std::uint64_t> run_replay(Mannequin& m, Replay& replay, PoseState& state,
                                               std::span<PoseSink* const> sinks, const ReplayOptions& options,
                                               const std::atomic<bool>& stop);

}  // namespace osteon
