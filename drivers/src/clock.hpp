#pragma once
// The drivers' clock reads are osteon's one clock helper (osteon/rt_core/clock.hpp).
#include <osteon/rt_core/clock.hpp>

namespace osteon::detail {

using osteon::monotonic_ns;
using osteon::realtime_ns;
using osteon::timespec_ns;

// The name of an errno value ("EAFNOSUPPORT"), or its number when glibc has no name.
const char* errno_name(int err) noexcept;

}  // namespace osteon::detail
