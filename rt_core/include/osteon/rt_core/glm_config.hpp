#pragma once
// The one place where GLM's configuration macros are set. GLM's macros change memory
// layout, so every osteon translation unit includes GLM through this header (or through a
// header that includes it), never with macros of its own. The same definitions are also
// PUBLIC compile definitions of osteon::rt_core, so consumers agree with the library.
#ifndef GLM_FORCE_RADIANS
#define GLM_FORCE_RADIANS
#endif
#ifndef GLM_FORCE_XYZW_ONLY
#define GLM_FORCE_XYZW_ONLY
#endif
#ifndef GLM_ENABLE_EXPERIMENTAL
#define GLM_ENABLE_EXPERIMENTAL
#endif
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
