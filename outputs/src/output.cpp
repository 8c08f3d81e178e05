#include "threaded_output.hpp"

#include <osteon/outputs/pose_frame.hpp>
#include <osteon/rt_core/clock.hpp>

#include <cmath>
#include <ctime>
#include <system_error>

namespace osteon {

void fill_pose_frame(const SkeletonModel& model, const PoseState& state, std::uint64_t seq,
                     std::int64_t t_ns, std::int64_t t_ns_first, std::int64_t wall_ns_first,
                     PoseFrame& out) noexcept {
  out.seq = seq;
  out.t_ns = t_ns;
  out.t_ns_first = t_ns_first;
  out.wall_ns_first = wall_ns_first;
  const std::size_t n = model.bone_count < kMaxBones ? model.bone_count : kMaxBones;
  out.bone_count = static_cast<std::uint32_t>(n);
  for (std::size_t i = 0; i < n; ++i) {
    const BonePose& b = state.bones[i];
    PoseFrameBone& o = out.bones[i];
    o.position = {b.position.x, b.position.y, b.position.z};
    o.rotation = {b.orientation.w, b.orientation.x, b.orientation.y, b.orientation.z};
    o.flags = b.flags;
  }
}

void PoseFrameSource::fill(const SkeletonModel& model, const PoseState& state, std::int64_t t_ns,
                           PoseFrame& out) noexcept {
  if (next_seq_ == 0) {
    wall_ns_first_ = realtime_ns();
    t_ns_first_ = t_ns;
  }
  fill_pose_frame(model, state, next_seq_++, t_ns, t_ns_first_, wall_ns_first_, out);
}

RateDecimator::RateDecimator(double rate_hz) noexcept {
  if (rate_hz > 0.0 && std::isfinite(rate_hz)) period_ns_ = std::llround(1e9 / rate_hz);
}

bool RateDecimator::accept(std::int64_t t_ns) noexcept {
  if (period_ns_ <= 0) return true;
  if (first_) {
    first_ = false;
    next_ns_ = t_ns + period_ns_;
    return true;
  }
  if (t_ns < next_ns_) return false;
  next_ns_ += period_ns_;
  if (next_ns_ <= t_ns) next_ns_ = t_ns + period_ns_;  // a gap: restart the schedule
  return true;
}

Result<void> OutputSet::start() {
  for (std::size_t i = 0; i < outputs_.size(); ++i) {
    if (auto r = outputs_[i]->start(); !r) {
      for (std::size_t j = 0; j < i; ++j) outputs_[j]->stop();
      return r;
    }
  }
  return {};
}

namespace detail {

Result<void> ThreadedOutput::start() {
  if (worker_.joinable()) return {};
  if (auto r = open(); !r) return r;
  stopping_.store(false, std::memory_order_relaxed);
  try {
    worker_ = std::thread([this] { run(); });
  } catch (const std::system_error& e) {
    close();
    return fail(ErrorKind::io, std::string(kind()) + " output: cannot start its worker thread: " + e.what());
  }
  return {};
}

void ThreadedOutput::stop() noexcept {
  if (!worker_.joinable()) return;
  stopping_.store(true, std::memory_order_release);
  worker_.join();
}

bool ThreadedOutput::publish(const PoseFrame& frame) noexcept {
  if (!decimator_.accept(frame.t_ns)) {
    add(decimated_);
    return false;
  }
  if (!ring_.push(frame)) {
    add(dropped_);
    return false;
  }
  add(published_);
  return true;
}

OutputCounters ThreadedOutput::counters() const noexcept {
  constexpr auto kRelaxed = std::memory_order_relaxed;
  return {published_.load(kRelaxed), decimated_.load(kRelaxed),   dropped_.load(kRelaxed),
          sent_.load(kRelaxed),      send_errors_.load(kRelaxed), clients_.load(kRelaxed)};
}

void ThreadedOutput::run() noexcept {
  for (;;) {
    // Read the flag before draining: every frame pushed before stop() is handled.
    const bool stopping = stopping_.load(std::memory_order_acquire);
    std::size_t n = 0;
    while (PoseFrame* f = ring_.front()) {
      handle(*f);
      ring_.pop();
      if (++n % 16 == 0) poll();
    }
    poll();
    if (stopping) break;
    if (n == 0) {
      idle();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  idle();
  close();
}

}  // namespace detail
}  // namespace osteon
