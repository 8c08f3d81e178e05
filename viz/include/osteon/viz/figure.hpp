#pragma once
// An SVG figure of the bone frames: front and side orthographic views of the patient's vertices
// (subsampled dots), every bone's rotation centre, its x/y/z axes as red/green/blue arrows
// (`<line class="axis-x|axis-y|axis-z" data-bone="NAME">`), its name, and sphere fits as circles.
//
// Views (world frame of the anatomy: +X the patient's right, +Y up, +Z the patient's back):
//   front (`<g id="front">`): the X/Y plane seen looking along -Z (from behind the patient):
//                              +X to screen right, +Y up;
//   side  (`<g id="side">`):  the Z/Y plane seen looking along -X (from the patient's right):
//                              -Z (the patient's front) to screen right, +Y up.
#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/manifest.hpp>

#include <string>
#include <vector>

namespace osteon {

struct FigureOptions {
  std::size_t max_dots = 1500;  // vertices drawn per view (evenly subsampled)
  double height_px = 640.0;     // drawing height of the model in each view
};

[[nodiscard]] std::string frames_svg(const Anatomy& anatomy, const std::vector<BoneFrame>& frames,
                                     const FigureOptions& options = {});

}  // namespace osteon
