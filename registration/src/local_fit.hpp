#pragma once
// Local refinement of a region: a patch of the template around it (every vertex within a
// radius of the region), placed by the similarity but NOT by the non-rigid stage, fitted to the
// scan by an affine ICP of its own (point-to-point, the patch's 12 parameters by least squares).
// The non-rigid stage matches the scan's shape everywhere, but along a bone whose shape does not
// show a twist (a shaft) it spreads the twist, and its vertices keep a residual slide along the
// surface at the ends; the patch, fitted as one affine piece to its own anatomy (a condyle
// pair, a head and neck), keeps the template's material layout there.
#include "surface.hpp"

#include <optional>
#include <vector>

namespace osteon::registration::detail {

struct LocalTarget {
  const Points* points = nullptr;                   // the patient, template units, scan frame
  const std::vector<std::uint8_t>* boundary = nullptr;
  const PointIndex* index = nullptr;                // over *points
};

// `placed`: the template's vertices after the similarity. Returns them with the patch's
// vertices moved by the fitted affine map (the others unchanged); nothing when the patch found
// too little scan to fit (the caller keeps the non-rigid result).
[[nodiscard]] std::optional<Points> fit_patch_affine(const Points& placed, const std::vector<std::uint32_t>& patch,
                                                     const LocalTarget& target, double max_distance,
                                                     int iterations = 30);

}  // namespace osteon::registration::detail
