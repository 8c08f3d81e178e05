#pragma once
// The cycle's stages (readings -> calibration -> channel health -> channel-to-DOF map -> stale
// policy -> limits -> forward kinematics -> outputs -> flags), written once and shared by the
// reference path (step.cpp) and the fast path (step_fast.cpp, which is compiled once per
// instruction set on x86-64). Private to rt_core.
//
// Everything here has internal linkage (an unnamed namespace): the fast path's translation unit
// is compiled twice, for baseline x86-64 and for AVX2 + FMA, and an inline function with
// external linkage could have its AVX2 copy picked by the linker for every caller (rt_core's
// CMakeLists checks the AVX2 object for such symbols).
#include <osteon/rt_core/step.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>

namespace osteon {
namespace {  // NOLINT(cert-dcl59-cpp,google-build-namespaces): internal linkage on purpose, see above

// calibrate(channel, state, raw, t_ns) updates one channel from one reading (the reference's
// calibrate_reading, or the fast path's); kinematics(model, state) is the forward kinematics.
template <class Calibrate, class Kinematics>
StepStatus run_step(const SkeletonModel& model, PoseState& st, std::span<const Reading> readings, std::int64_t now_ns,
                    Calibrate calibrate, Kinematics kinematics) noexcept {
  StepCounters& cnt = st.counters;
  ++cnt.cycles;
  cnt.readings += readings.size();
  // Counted in locals (kept in registers: the channel state's stores cannot alias them).
  std::uint64_t unknown = 0, backward = 0, rejected = 0;
  const std::size_t channels = model.channel_count;
  // 1. Readings, in arrival order (every sample counts for unwrapping rollovers).
  for (const Reading& r : readings) {
    if (r.channel >= channels) {
      ++unknown;
      continue;
    }
    ChannelState& cs = st.channels[r.channel];
    if (cs.seen && r.t_ns < cs.last_ns) {  // older than what the channel has: never moves it back
      ++backward;
      continue;
    }
    if ((r.flags & kReadingFault) != 0) {
      cs.faulted = true;
      continue;
    }
    if (!std::isfinite(r.value)) {
      ++rejected;
      cs.faulted = true;
      continue;
    }
    calibrate(r.channel, cs, r.value, r.t_ns);
    rejected += cs.faulted ? 1 : 0;  // its calibration overflowed (not finite)
  }
  cnt.unknown_channel_readings += unknown;
  cnt.backward_readings += backward;
  cnt.rejected_readings += rejected;

  // 2. Channel health: 1 stale, 2 faulted.
  std::array<std::uint8_t, kMaxChannels> health;
  std::uint32_t stale_channels = 0, faulted_channels = 0;
  for (std::size_t c = 0; c < channels; ++c) {
    const ChannelState& cs = st.channels[c];
    const bool stale = !cs.seen || now_ns - cs.last_ns > model.channels[c].stale_timeout_ns;
    stale_channels += stale ? 1 : 0;
    faulted_channels += cs.faulted ? 1 : 0;
    health[c] = static_cast<std::uint8_t>((stale ? 1 : 0) | (cs.faulted ? 2 : 0));
  }
  cnt.stale_channels = stale_channels;
  cnt.faulted_channels = faulted_channels;

  // 3. Channel angles -> DOF values (terms sorted by DOF), 4. stale policy, limits.
  std::array<double, kMaxDofs> sum;
  std::array<std::uint8_t, kMaxDofs> bad;
  std::array<std::uint8_t, kMaxDofs> has_input;
  std::fill_n(sum.begin(), model.dof_count, 0.0);
  std::fill_n(bad.begin(), model.dof_count, std::uint8_t{0});
  std::fill_n(has_input.begin(), model.dof_count, std::uint8_t{0});
  for (std::size_t t = 0; t < model.term_count; ++t) {
    const TransmissionTerm& term = model.terms[t];
    sum[term.dof] += term.gain * st.channels[term.channel].filtered;
    bad[term.dof] |= health[term.channel];
    has_input[term.dof] = 1;
  }
  // Per DOF, in one flat loop over the model's per-DOF constants (SkeletonModel::fast).
  const FastKinematics& f = model.fast;
  std::array<std::uint8_t, kMaxBones> flags{};
  std::uint32_t clamped_dofs = 0;
  for (std::size_t i = 0; i < model.dof_count; ++i) {
    double v = f.dof_neutral[i];
    std::uint8_t bf = 0;
    if (has_input[i]) {
      if (bad[i] != 0) {
        if (!st.dof_stale[i]) {
          st.dof_stale[i] = 1;
          st.dof_stale_from[i] = st.dof_last_good[i];
          st.dof_stale_since[i] = now_ns;
        }
        bf = static_cast<std::uint8_t>(((bad[i] & 1) != 0 ? kBoneStale : 0) | ((bad[i] & 2) != 0 ? kBoneFaulted : 0));
        if (f.dof_hold[i] != 0) {
          v = st.dof_stale_from[i];
        } else {
          const double r = std::min(1.0, static_cast<double>(now_ns - st.dof_stale_since[i]) / f.dof_return_time_ns[i]);
          v = st.dof_stale_from[i] + r * (f.dof_neutral[i] - st.dof_stale_from[i]);
        }
      } else {
        st.dof_stale[i] = 0;
        v = sum[i];
        st.dof_last_good[i] = v;
      }
    }
    // The limits, without a branch (a NaN stays NaN, as no comparison holds).
    const bool low = v < f.dof_lower[i], high = v > f.dof_upper[i];
    v = low ? f.dof_lower[i] : high ? f.dof_upper[i] : v;
    clamped_dofs += low || high ? 1 : 0;
    flags[f.dof_bone[i]] |= static_cast<std::uint8_t>(bf | (low || high ? kBoneClamped : 0));
    st.dof[i] = v;
  }
  cnt.clamped_dofs = clamped_dofs;

  const double dt = st.first ? 0.0 : static_cast<double>(now_ns - st.last_step_ns) * 1e-9;
  kinematics(model, st);
  compute_outputs(model, st, dt);
  for (std::size_t b = 0; b < model.bone_count; ++b) st.bones[b].flags = flags[b];
  st.last_step_ns = now_ns;
  st.first = false;
  const bool degraded = cnt.stale_channels != 0 || cnt.faulted_channels != 0 || cnt.clamped_dofs != 0;
  return degraded ? StepStatus::degraded : StepStatus::ok;
}

}  // namespace
}  // namespace osteon
