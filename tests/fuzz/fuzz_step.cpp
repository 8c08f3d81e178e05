// The cycle on arbitrary readings: the built-in mannequin fed any channel, any value (NaN,
// Inf, huge), any flags and timestamps. The pose must stay finite, unit and rigid.
#include "fuzz_common.hpp"

#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/rt_core/rig_config.hpp>
#include <osteon/rt_core/step.hpp>

#include <cmath>
#include <cstring>
#include <memory>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto model = [] {
    auto sk = osteon::generate_skeleton({.target_vertices = 600});
    auto bones = osteon::to_bone_rest(*osteon::compute_frames(sk.anatomy, osteon::builtin_recipe()));
    auto rig = osteon::parse_rig_config(osteon::builtin_rig_text(), "builtin");
    return std::make_unique<osteon::SkeletonModel>(*osteon::build_skeleton_model(bones, *rig));
  }();
  auto st = std::make_unique<osteon::PoseState>(*model);
  std::vector<osteon::Reading> cycle;
  std::int64_t now = 0;
  std::size_t i = 0;
  // Records of 12 bytes: channel, flags, 8-byte value, 2-byte time step (0xFFFF ends a cycle).
  while (i + 12 <= size) {
    osteon::Reading r;
    r.channel = data[i];
    r.flags = data[i + 1];
    std::memcpy(&r.value, data + i + 2, 8);
    std::uint16_t dt = 0;
    std::memcpy(&dt, data + i + 10, 2);
    i += 12;
    r.t_ns = now;
    cycle.push_back(r);
    if (dt % 4 == 0 || i + 12 > size) {
      now += static_cast<std::int64_t>(dt) * 1000;
      osteon::step(*model, *st, cycle, now);
      cycle.clear();
      for (std::size_t b = 0; b < model->bone_count; ++b) {
        const auto& p = st->bones[b];
        OSTEON_FUZZ_CHECK(std::abs(glm::length(p.orientation) - 1.0) < 1e-9);
        for (int k = 0; k < 3; ++k) OSTEON_FUZZ_CHECK(std::isfinite(p.position[k]));
        const int parent = model->parent[b];
        if (parent >= 0) {
          const double len = glm::length(p.position - st->bones[static_cast<std::size_t>(parent)].position);
          OSTEON_FUZZ_CHECK(std::abs(len - glm::length(model->rest_local_position[b])) < 1e-9);
        }
      }
    }
  }
  return 0;
}
