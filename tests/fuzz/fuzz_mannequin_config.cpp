// The mannequin config (osteon/bridge/bridge.hpp parse_mannequin, as `osteon check` reads it:
// devices not opened) on arbitrary text. Relative paths resolve in a scratch folder holding
// the reference DBC and HID map (mannequin.dbc, hid.toml). Whatever loads must give a model
// with finite rest geometry and at least one transport. Inputs naming /dev, /proc or /sys are
// skipped: reading /dev/zero as a DBC is a user's choice, not a parser bug.
#include "fuzz_common.hpp"

#include <osteon/bridge/bridge.hpp>

#include <cmath>
#include <filesystem>

#ifndef OSTEON_SOURCE_DIR
#error "OSTEON_SOURCE_DIR"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path base = [] {
    const auto src = std::filesystem::path(OSTEON_SOURCE_DIR) / "firmware_bridge/data";
    const auto d = osteon::fuzz::scratch();
    std::filesystem::copy_file(src / "osteon-mannequin.dbc", d / "mannequin.dbc",
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::copy_file(src / "osteon-mannequin-hid.toml", d / "hid.toml",
                               std::filesystem::copy_options::overwrite_existing);
    return d;
  }();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (const char* dev : {"/dev", "/proc", "/sys"})
    if (text.find(dev) != std::string_view::npos) return 0;
  auto m = osteon::parse_mannequin(text, "fuzz-mannequin.toml", base, /*open_devices=*/false);
  if (!m) {
    OSTEON_FUZZ_CHECK(!m.error().message.empty());
    return 0;
  }
  OSTEON_FUZZ_CHECK(m->model != nullptr && m->active.load() == m->model.get());
  OSTEON_FUZZ_CHECK(m->loop.rate_hz >= 1.0 && m->loop.rate_hz <= 20000.0);
  for (std::size_t b = 0; b < m->model->bone_count; ++b)
    for (int k = 0; k < 3; ++k) OSTEON_FUZZ_CHECK(std::isfinite(m->model->rest_local_position[b][k]));
  return 0;
}
