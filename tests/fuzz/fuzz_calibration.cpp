// The calibration file on arbitrary bytes.
#include "fuzz_common.hpp"

#include <osteon/rt_core/calibration.hpp>

#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto c = osteon::parse_calibration(text, "fuzz-cal.toml");
  if (c)
    for (const auto& e : c->entries) OSTEON_FUZZ_CHECK(std::isfinite(e.zero_offset));
  return 0;
}
