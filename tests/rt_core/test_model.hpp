#pragma once
// The built-in 13-bone mannequin as a SkeletonModel, and helpers to drive it.
#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/rt_core/rig_config.hpp>
#include <osteon/rt_core/step.hpp>

#include "../anatomy/test_util.hpp"
#include "model64.hpp"  // model64(): the benchmarks' second model

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace osteon::test {

inline std::vector<BoneRest> builtin_bones(double jitter = 0.0) {
  const auto sk = generate_skeleton({.target_vertices = 4000, .jitter = jitter});
  auto frames = compute_frames(sk.anatomy, builtin_recipe());
  if (!frames) throw std::runtime_error(frames.error().message);
  return to_bone_rest(*frames);
}

inline std::unique_ptr<SkeletonModel> builtin_model(double jitter = 0.0) {
  auto rig = parse_rig_config(builtin_rig_text(), "<builtin rig>");
  if (!rig) throw std::runtime_error(rig.error().message);
  auto m = build_skeleton_model(builtin_bones(jitter), *rig);
  if (!m) throw std::runtime_error(m.error().message);
  return std::make_unique<SkeletonModel>(std::move(*m));
}

// The raw value a channel must read for a calibrated angle (radians), inverse of calibrate.
inline double raw_for(const ChannelCalibration& c, double angle) {
  const double turns = angle * c.gear_ratio / (2.0 * std::numbers::pi) * c.direction;
  switch (c.kind) {
    case ChannelKind::absolute: {
      const double counts = c.zero_offset + turns * c.counts_per_rev;
      return counts - c.counts_per_rev * std::floor(counts / c.counts_per_rev);
    }
    case ChannelKind::incremental: {
      const double m = std::ldexp(1.0, static_cast<int>(c.counter_bits));
      const double counts = c.zero_offset + turns * c.counts_per_rev;
      return counts - m * std::floor(counts / m);
    }
    case ChannelKind::angle:
      return c.zero_offset + angle * c.gear_ratio * c.direction;
  }
  return 0.0;
}


}  // namespace osteon::test
