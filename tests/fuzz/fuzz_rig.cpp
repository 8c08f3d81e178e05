// The rig (mannequin config's channels and joints) on arbitrary TOML, then the model build and
// a few cycles of step on the built-in 13 bones with readings taken from the same bytes.
#include "fuzz_common.hpp"

#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/rt_core/rig_config.hpp>
#include <osteon/rt_core/step.hpp>

#include <cmath>
#include <cstring>
#include <memory>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<osteon::BoneRest> bones = [] {
    auto sk = osteon::generate_skeleton({.target_vertices = 600});
    return osteon::to_bone_rest(*osteon::compute_frames(sk.anatomy, osteon::builtin_recipe()));
  }();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto rig = osteon::parse_rig_config(text, "fuzz-rig.toml");
  if (!rig) return 0;
  auto model = osteon::build_skeleton_model(bones, *rig);
  if (!model) return 0;
  auto st = std::make_unique<osteon::PoseState>(*model);
  std::vector<osteon::Reading> readings;
  for (std::size_t i = 0; i + 10 <= size && readings.size() < 256; i += 10) {
    osteon::Reading r;
    r.channel = static_cast<std::uint16_t>(data[i] % (model->channel_count + 1));
    r.flags = data[i + 1] & 1;
    std::memcpy(&r.value, data + i + 2, sizeof(double));
    readings.push_back(r);
  }
  for (int cycle = 1; cycle <= 4; ++cycle) {
    for (auto& r : readings) r.t_ns = cycle * 1'000'000;
    osteon::step(*model, *st, readings, cycle * 1'000'000);
    for (std::size_t b = 0; b < model->bone_count; ++b) {
      const auto& p = st->bones[b];
      OSTEON_FUZZ_CHECK(std::abs(glm::length(p.orientation) - 1.0) < 1e-9);
      OSTEON_FUZZ_CHECK(std::isfinite(p.position.x) && std::isfinite(p.position.y) && std::isfinite(p.position.z));
    }
  }
  return 0;
}
