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
  // 1. Readings, in arrival order (every sample counts for unwrapping rollovers).
  for (const Reading& r : readings) {
    ++cnt.readings;
    if (r.channel >= model.channel_count) {
      ++cnt.unknown_channel_readings;
      continue;
    }
    ChannelState& cs = st.channels[r.channel];
    if (cs.seen && r.t_ns < cs.last_ns) {  // older than what the channel has: never moves it back
      ++cnt.backward_readings;
      continue;
    }
    if ((r.flags & kReadingFault) != 0) {
      cs.faulted = true;
      continue;
    }
    if (!std::isfinite(r.value)) {
      ++cnt.rejected_readings;
      cs.faulted = true;
      continue;
    }
    calibrate(r.channel, cs, r.value, r.t_ns);
    if (cs.faulted) ++cnt.rejected_readings;  // its calibration overflowed (not finite)
  }

  // 2. Channel health: 1 stale, 2 faulted.
  std::array<std::uint8_t, kMaxChannels> health;
  cnt.stale_channels = 0;
  cnt.faulted_channels = 0;
  for (std::size_t c = 0; c < model.channel_count; ++c) {
    const ChannelState& cs = st.channels[c];
    std::uint8_t h = 0;
    if (!cs.seen || now_ns - cs.last_ns > model.channels[c].stale_timeout_ns) {
      h |= 1;
      ++cnt.stale_channels;
    }
    if (cs.faulted) {
      h |= 2;
      ++cnt.faulted_channels;
    }
    health[c] = h;
  }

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
  std::array<std::uint8_t, kMaxBones> flags{};
  cnt.clamped_dofs = 0;
  for (std::size_t j = 0; j < model.joint_count; ++j) {
    const JointDef& d = model.joints[j];
    std::uint8_t bf = 0;
    for (std::size_t k = 0; k < d.dofs; ++k) {
      const std::size_t i = d.first_dof + k;
      double v = d.neutral[k];
      if (has_input[i]) {
        if (bad[i] != 0) {
          if (!st.dof_stale[i]) {
            st.dof_stale[i] = 1;
            st.dof_stale_from[i] = st.dof_last_good[i];
            st.dof_stale_since[i] = now_ns;
          }
          if ((bad[i] & 1) != 0) bf |= kBoneStale;
          if ((bad[i] & 2) != 0) bf |= kBoneFaulted;
          if (d.stale == StalePolicy::hold) {
            v = st.dof_stale_from[i];
          } else {
            const double f = std::min(1.0, static_cast<double>(now_ns - st.dof_stale_since[i]) /
                                               static_cast<double>(d.return_time_ns));
            v = st.dof_stale_from[i] + f * (d.neutral[k] - st.dof_stale_from[i]);
          }
        } else {
          st.dof_stale[i] = 0;
          v = sum[i];
          st.dof_last_good[i] = v;
        }
      }
      if (v < d.lower[k]) {
        v = d.lower[k];
        bf |= kBoneClamped;
        ++cnt.clamped_dofs;
      } else if (v > d.upper[k]) {
        v = d.upper[k];
        bf |= kBoneClamped;
        ++cnt.clamped_dofs;
      }
      st.dof[i] = v;
    }
    flags[d.bone] = bf;
  }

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
