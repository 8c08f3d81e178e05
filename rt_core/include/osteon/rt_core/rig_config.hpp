#pragma once
// The rig section of a mannequin config (TOML): channels with calibration, and joints with
// their inputs. Documented in docs/rig-config.md. Errors carry file, line and key.
#include <osteon/rt_core/skeleton_model.hpp>

#include <filesystem>
#include <string>
#include <string_view>

namespace osteon {

[[nodiscard]] Result<RigConfig> parse_rig_config(std::string_view toml_text, const std::string& source);
[[nodiscard]] Result<RigConfig> load_rig_config(const std::filesystem::path& path);

}  // namespace osteon
