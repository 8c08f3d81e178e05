#pragma once
// Compile-time capacities of the real-time core. A model beyond them is refused at load,
// never truncated. Every per-cycle buffer is a fixed array of these sizes.
#include <cstddef>

namespace osteon {

inline constexpr std::size_t kMaxBones = 64;
inline constexpr std::size_t kMaxJoints = 64;
inline constexpr std::size_t kMaxChannels = 128;
inline constexpr std::size_t kMaxDofsPerJoint = 3;
inline constexpr std::size_t kMaxDofs = kMaxJoints * kMaxDofsPerJoint;
inline constexpr std::size_t kMaxTransmissionTerms = 2 * kMaxDofs;  // channel -> DOF gains

}  // namespace osteon
