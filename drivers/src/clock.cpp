#include "clock.hpp"

#include <cstring>

namespace osteon::detail {

const char* errno_name(int err) noexcept {
  const char* name = strerrorname_np(err);
  return name != nullptr ? name : "unknown errno";
}

}  // namespace osteon::detail
