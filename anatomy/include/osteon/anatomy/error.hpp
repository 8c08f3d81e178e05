#pragma once
// Load-time errors live in rt_core (shared by every module); this header keeps the old path.
#include <osteon/rt_core/error.hpp>
