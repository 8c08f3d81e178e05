#pragma once
// The rig section of a mannequin config (TOML): channels with calibration, and joints with
// their inputs. Documented in docs/rig-config.md. Errors carry file, line and key.
//
// Includes, defaults, templates (docs/mannequin-config.md): `rig = "builtin"` or `rig = "PATH"`
// takes the rig of another file; [[channels]] / [[joints]] of the including file replace the
// included one of the same name (channel `name`, joint `bone`) or extend the rig;
// `[channel_defaults]` and `[channel_templates.NAME]` (+ `template = "NAME"`) give channels
// the keys they do not set themselves.
#include <osteon/rt_core/skeleton_model.hpp>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace osteon {

// One included channel or joint replaced by the including file.
struct RigOverride {
  std::string what;  // "channel 'knee_l'", "joint of bone 'femur_l'"
  std::string file;  // the including file
  std::size_t line = 0;
};

struct RigIncludeOptions {
  std::filesystem::path base_dir;                  // a relative `rig = "PATH"`: first against this folder
  std::vector<std::filesystem::path> search_dirs;  // ... then against these, in order
  std::string_view builtin_text;                   // the rig of `rig = "builtin"` (empty: refused)
};

struct RigParse {
  RigConfig rig;                       // what parsed (entries with errors left out)
  std::vector<Error> errors;           // every error found: at most one per channel / joint
  std::vector<RigOverride> overrides;  // in file order
  std::string resolved_toml;           // the resolved [[channels]] and [[joints]], as TOML
};

[[nodiscard]] Result<RigConfig> parse_rig_config(std::string_view toml_text, const std::string& source);
// (A `rig = "PATH"` include against the file's folder; `rig = "builtin"` needs the bridge's
// parse_mannequin / load_mannequin, or parse_rig_config_all with the built-in text.)
[[nodiscard]] Result<RigConfig> load_rig_config(const std::filesystem::path& path);
// Every error at once, includes resolved.
[[nodiscard]] RigParse parse_rig_config_all(std::string_view toml_text, const std::string& source,
                                            const RigIncludeOptions& options);

}  // namespace osteon
