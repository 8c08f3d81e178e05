#include <osteon/bridge/pipeline.hpp>

#include <osteon/rt_core/clock.hpp>

#include <fmt/format.h>

#include <chrono>
#include <csignal>
#include <pthread.h>
#include <exception>

namespace osteon {

namespace {
// No exception crosses the API: whatever escapes (allocation failure, a library's throw)
// becomes an internal error value.
template <class F>
auto guarded(std::string_view what, F&& f) noexcept -> decltype(f()) {
  try {
    return f();
  } catch (const std::exception& e) {
    return fail(ErrorKind::internal, fmt::format("{}: {}", what, e.what()));
  } catch (...) {
    return fail(ErrorKind::internal, fmt::format("{}: unknown exception", what));
  }
}
}  // namespace

Pipeline::Pipeline(Mannequin m) : m_(std::move(m)), state_(std::make_unique<PoseState>(*m_.active.load())) {
  latest_ = &m_.add_snapshot_reader();
}

std::unique_ptr<Pipeline> Pipeline::from(Mannequin m) { return std::unique_ptr<Pipeline>(new Pipeline(std::move(m))); }

Result<std::unique_ptr<Pipeline>> Pipeline::load(const std::filesystem::path& config, TransportFactory* transports) noexcept {
  return guarded("load " + config.string(), [&]() -> Result<std::unique_ptr<Pipeline>> {
    auto dev = transports == nullptr ? device_transports() : nullptr;
    auto m = load_mannequin(config, transports != nullptr ? *transports : *dev);
    if (!m) return std::unexpected(m.error());
    return from(std::move(*m));
  });
}

Result<std::unique_ptr<Pipeline>> Pipeline::parse(std::string_view text, const std::string& source,
                                                   const std::filesystem::path& base_dir,
                                                   TransportFactory* transports) noexcept {
  return guarded("parse " + source, [&]() -> Result<std::unique_ptr<Pipeline>> {
    auto m = parse_mannequin(text, source, base_dir, true, transports);
    if (!m) return std::unexpected(m.error());
    return from(std::move(*m));
  });
}

Pipeline::~Pipeline() { stop(); }

Result<void> Pipeline::not_running(std::string_view what) const {
  if (started_.load()) return fail(ErrorKind::invalid, fmt::format("{}: the pipeline's loop has already started", what));
  return {};
}

Result<void> Pipeline::add_outputs(const OutputFlags& flags) noexcept {
  return guarded("outputs", [&]() -> Result<void> {
    if (auto ok = not_running("add_outputs"); !ok) return ok;
    if (outputs_) return fail(ErrorKind::invalid, "add_outputs: outputs were already added");
    auto sink = OutputsSink::create(flags, *m_.model);
    if (!sink) return std::unexpected(sink.error());
    outputs_ = std::move(*sink);
    sinks_.push_back(outputs_.get());
    return {};
  });
}

Result<void> Pipeline::set_step_options(StepOptions options) noexcept {
  return guarded("set_step_options", [&]() -> Result<void> {
    if (auto ok = not_running("set_step_options"); !ok) return ok;
    if ((options.outputs & ~kOutputAll) != 0)
      return fail(ErrorKind::invalid, fmt::format("set_step_options: unknown output bits {:#x}", options.outputs & ~kOutputAll));
    for (const PoseSink* s : sinks_) options.outputs = static_cast<PoseOutputs>(options.outputs | s->pose_outputs());
    state_->configure(*m_.active.load(), options);
    return {};
  });
}

Result<void> Pipeline::add_sink(PoseSink& sink) noexcept {
  return guarded("add_sink", [&]() -> Result<void> {
    if (auto ok = not_running("add_sink"); !ok) return ok;
    sinks_.push_back(&sink);
    if (const PoseOutputs need = sink.pose_outputs(); (need & ~state_->options.outputs) != 0)
      state_->configure(*m_.active.load(),
                        {state_->options.path, static_cast<PoseOutputs>(state_->options.outputs | need)});
    return {};
  });
}

Result<void> Pipeline::record(RecorderOptions options) noexcept {
  return guarded("record", [&]() -> Result<void> {
    if (auto ok = not_running("record"); !ok) return ok;
    std::vector<RecordedTransport> streams;
    streams.reserve(m_.sources.size());
    for (const auto& s : m_.sources) streams.push_back(s->stream());
    auto r = Recorder::start(options, std::move(streams));
    if (!r) return std::unexpected(r.error());
    recorder_ = std::move(*r);
    for (std::size_t i = 0; i < m_.sources.size(); ++i)
      m_.sources[i]->attach_recorder(recorder_.get(), static_cast<std::uint16_t>(i));
    return {};
  });
}

Result<SnapshotChannel*> Pipeline::add_snapshot_reader() noexcept {
  return guarded("add_snapshot_reader", [&]() -> Result<SnapshotChannel*> {
    if (auto ok = not_running("add_snapshot_reader"); !ok) return std::unexpected(ok.error());
    return &m_.add_snapshot_reader();
  });
}

Result<void> Pipeline::on_loop_thread(std::function<void()> start, std::function<void()> stop) noexcept {
  return guarded("on_loop_thread", [&]() -> Result<void> {
    if (auto ok = not_running("on_loop_thread"); !ok) return ok;
    on_thread_start_ = std::move(start);
    on_thread_stop_ = std::move(stop);
    return {};
  });
}

Result<void> Pipeline::start(std::uint64_t max_cycles) noexcept { return start(m_.loop, max_cycles); }

Result<void> Pipeline::start(const LoopOptions& options, std::uint64_t max_cycles) noexcept {
  return guarded("start", [&]() -> Result<void> {
    if (started_.exchange(true)) return fail(ErrorKind::invalid, "start: the pipeline's loop has already started");
    running_.store(true, std::memory_order_release);
    LoopExtras extras;
    extras.recorder = recorder_.get();
    extras.log = &log_;
    extras.on_thread_start = on_thread_start_;
    extras.on_thread_stop = on_thread_stop_;
    // The loop's threads start with every asynchronous signal blocked (a thread inherits its
    // creator's mask): no handler ever runs on the real-time thread; the host's main thread takes
    // its signals (`osteon run`: a signalfd). The synchronous ones (a fault, the seccomp trap)
    // stay deliverable: blocking them would turn them into a kill.
    sigset_t block, old;
    sigfillset(&block);
    for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP, SIGSYS, SIGABRT}) sigdelset(&block, sig);
    pthread_sigmask(SIG_BLOCK, &block, &old);
    struct Restore {
      sigset_t* old;
      ~Restore() { pthread_sigmask(SIG_SETMASK, old, nullptr); }
    } restore{&old};
    loop_ = std::thread([this, options, max_cycles, extras] {
      // run_loop prints its warnings before the first cycle; keep them for the caller too.
      warnings_ = run_loop(m_, *state_, options, sinks_, stats_, stop_, max_cycles, extras, &ready_);
      running_.store(false, std::memory_order_release);
    });
    // Link state changes as they happen (polled every 2 ms off the real-time thread).
    watcher_ = std::thread([this] {
      std::vector<LinkState> last;
      last.reserve(m_.sources.size());
      for (const auto& s : m_.sources) last.push_back(s->state());
      while (running_.load(std::memory_order_acquire)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        for (std::size_t i = 0; i < m_.sources.size(); ++i) {
          const LinkState now = m_.sources[i]->state();
          if (now == last[i]) continue;
          link_events_.push_back({monotonic_ns(), i, now});
          last[i] = now;
        }
      }
    });
    // Back once the loop has set itself up (the warnings are known).
    while (!ready_.load(std::memory_order_acquire) && running_.load(std::memory_order_acquire))
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    return {};
  });
}

bool Pipeline::wait(int timeout_ms) noexcept {
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms < 0 ? 0 : timeout_ms);
  while (running_.load(std::memory_order_acquire)) {
    if (timeout_ms >= 0 && std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

void Pipeline::stop() noexcept {
  stop_.store(true, std::memory_order_relaxed);
  if (loop_.joinable()) loop_.join();
  if (watcher_.joinable()) watcher_.join();
  running_.store(false, std::memory_order_release);
  try {
    if (recorder_) recorder_->stop();
  } catch (...) {  // NOLINT(bugprone-empty-catch): the recorder reports its own write errors in its counters
  }
  if (outputs_) outputs_->stop();
}

std::size_t Pipeline::cycle(std::int64_t wake_ns) noexcept {
  if (started_.load(std::memory_order_relaxed)) return 0;  // the loop thread owns the cycle
  return run_cycle(m_, *state_, readings_, wake_ns, sinks_, recorder_.get());
}

void Pipeline::wait_for_outputs() {
  for (auto* s : sinks_) s->wait_for_room();
}

bool Pipeline::latest(CycleSnapshot& out) noexcept {
  std::lock_guard lock(latest_mutex_);  // readers only: the cycle never waits on it
  latest_->take();
  if (latest_->published() == 0) return false;
  out = latest_->front();
  return true;
}

std::string Pipeline::stats_json() const { return osteon::stats_json(m_, stats_, link_events_); }

Result<void> Pipeline::reload_calibration() noexcept {
  return guarded("reload_calibration", [&]() -> Result<void> {
    std::lock_guard lock(reload_mutex_);  // not the cycle's: it only loads the active model
    return osteon::reload_calibration(m_);
  });
}

Result<std::size_t> Pipeline::capture_zero(const CycleSnapshot& snapshot) noexcept {
  return guarded("capture_zero", [&]() -> Result<std::size_t> {
    std::lock_guard lock(reload_mutex_);
    if (m_.calibration_file.empty())
      return fail(ErrorKind::invalid, fmt::format("{}: no [calibration] file to write", m_.source));
    auto n = osteon::capture_zero(m_, snapshot, m_.calibration_file);
    if (!n) return std::unexpected(n.error());
    if (auto ok = osteon::reload_calibration(m_); !ok) return std::unexpected(ok.error());
    return *n;
  });
}

}  // namespace osteon
