#pragma once
// The 64-bone, 128-channel test model of the benchmarks (tests/bench/step_bench.cpp,
// tests/dds/dds_bench.cpp): a root and 3 chains of 21.
#include <osteon/rt_core/skeleton_model.hpp>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace osteon::test {

inline std::unique_ptr<osteon::SkeletonModel> model64() {
  // 64 bones: a root and 3 chains of 21, every bone with a joint cycling hinge / universal /
  // ball, 128 DOFs, each fed by its own channel.
  std::vector<osteon::BoneRest> bones;
  osteon::RigConfig rig;
  rig.source = "model64";
  for (int i = 0; i < 64; ++i) {
    osteon::BoneRest b;
    b.name = "b" + std::to_string(i);
    if (i > 0) b.parent = "b" + std::to_string(i <= 3 ? 0 : i - 3);
    b.frame.centre = {0.1 * (i % 3), 0.05 * i, 0.0};
    bones.push_back(b);
  }
  std::size_t ch = 0;
  for (int i = 0; i < 64; ++i) {
    osteon::JointConfig j;
    j.bone = "b" + std::to_string(i);
    const int dofs = i % 3 == 0 ? 1 : (i % 3 == 1 ? 2 : 3);
    j.type = static_cast<osteon::JointType>(dofs);
    if (dofs == 1) j.axes = {{1, 0, 0}};
    if (dofs == 2) j.axes = {{0, 0, 1}, {1, 0, 0}};
    if (ch + static_cast<std::size_t>(dofs) > osteon::kMaxChannels) {
      j.type = osteon::JointType::hinge;
      j.axes = {{1, 0, 0}};
    }
    for (int k = 0; k < static_cast<int>(j.type) && ch < osteon::kMaxChannels; ++k) {
      rig.channels.push_back({"c" + std::to_string(ch), {}});
      j.inputs.push_back({"c" + std::to_string(ch), static_cast<std::size_t>(k), 1.0});
      ++ch;
    }
    rig.joints.push_back(j);
  }
  auto m = osteon::build_skeleton_model(bones, rig);
  if (!m) throw std::runtime_error(m.error().message);
  return std::make_unique<osteon::SkeletonModel>(std::move(*m));
}

}  // namespace osteon::test
