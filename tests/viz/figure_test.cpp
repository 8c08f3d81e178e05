// osteon figure: the SVG's arrows (classes, data-bone) and its projections.
#include <osteon/viz/figure.hpp>

#include <osteon/anatomy/generator.hpp>

#include <gtest/gtest.h>

#include <regex>
#include <string>

namespace {

struct Arrow {
  double x1, y1, x2, y2;
};

// The <g id="..."> ... </g> of one view.
std::string view(const std::string& svg, const std::string& id) {
  const auto start = svg.find("<g id=\"" + id + "\">");
  EXPECT_NE(start, std::string::npos) << id;
  const auto end = svg.find("</g>", start);
  return svg.substr(start, end - start);
}

std::vector<std::pair<std::string, std::string>> arrows_of(const std::string& g) {  // (class, bone)
  std::vector<std::pair<std::string, std::string>> out;
  static const std::regex re(R"re(<line class="(axis-[xyz])" data-bone="([^"]+)")re");
  for (auto it = std::sregex_iterator(g.begin(), g.end(), re); it != std::sregex_iterator(); ++it)
    out.emplace_back((*it)[1], (*it)[2]);
  return out;
}

Arrow arrow(const std::string& g, const std::string& axis, const std::string& bone) {
  const std::regex re("<line class=\"axis-" + axis + "\" data-bone=\"" + bone +
                      R"re(" x1="([-0-9.]+)" y1="([-0-9.]+)" x2="([-0-9.]+)" y2="([-0-9.]+)")re");
  std::smatch m;
  EXPECT_TRUE(std::regex_search(g, m, re)) << axis << " " << bone;
  if (m.empty()) return {};
  return {std::stod(m[1]), std::stod(m[2]), std::stod(m[3]), std::stod(m[4])};
}

struct Figure : ::testing::Test {
  osteon::GeneratedSkeleton sk = osteon::generate_skeleton({.target_vertices = 4000});
  std::vector<osteon::BoneFrame> frames = *osteon::compute_frames(sk.anatomy, osteon::builtin_recipe());
  std::string svg = osteon::frames_svg(sk.anatomy, frames);
};

TEST_F(Figure, ThreeArrowsPerBoneInEachView) {
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  for (const char* id : {"front", "side"}) {
    const auto arrows = arrows_of(view(svg, id));
    EXPECT_EQ(arrows.size(), 3 * frames.size()) << id;
    for (const auto& f : frames)
      for (const char* cls : {"axis-x", "axis-y", "axis-z"})
        EXPECT_EQ(std::count(arrows.begin(), arrows.end(), std::pair<std::string, std::string>(cls, f.name)), 1)
            << id << " " << f.name << " " << cls;
  }
  // Sphere fits are circles, names are written, the legend states units and views.
  std::size_t fits = 0;
  for (const auto& f : frames) fits += f.fit ? 1u : 0u;
  const std::string front = view(svg, "front");
  std::size_t circles = 0;
  for (auto p = front.find("class=\"fit\""); p != std::string::npos; p = front.find("class=\"fit\"", p + 1)) ++circles;
  EXPECT_EQ(circles, fits);
  EXPECT_EQ(fits, 4u);
  EXPECT_NE(front.find(">thigh_l</text>"), std::string::npos);
  EXPECT_NE(svg.find("Units:"), std::string::npos);
  EXPECT_NE(svg.find("looking along -Z"), std::string::npos);
  EXPECT_NE(svg.find("looking along -X"), std::string::npos);
}

TEST_F(Figure, ProjectionsPutWorldAxesWhereTheLegendSays) {
  // hips: x = +X (patient's right), y = +Y (up), z = +Z (back).
  const std::string front = view(svg, "front"), side = view(svg, "side");
  const Arrow fx = arrow(front, "x", "hips"), fy = arrow(front, "y", "hips"), fz = arrow(front, "z", "hips");
  EXPECT_GT(fx.x2 - fx.x1, 10.0);  // front: +X to screen right
  EXPECT_NEAR(fx.y2, fx.y1, 0.11);
  EXPECT_LT(fy.y2 - fy.y1, -10.0);  // +Y up (SVG y grows downwards)
  EXPECT_NEAR(fy.x2, fy.x1, 0.11);
  EXPECT_NEAR(fz.x2, fz.x1, 0.11);  // +Z along the view direction: a point
  EXPECT_NEAR(fz.y2, fz.y1, 0.11);
  const Arrow sz = arrow(side, "z", "hips"), sx = arrow(side, "x", "hips");
  EXPECT_LT(sz.x2 - sz.x1, -10.0);  // side: -Z (the front) to screen right, so +Z points left
  EXPECT_NEAR(sx.x2, sx.x1, 0.11);
  // thigh_l's x is -X: to screen left in the front view; its y points down.
  const Arrow tx = arrow(front, "x", "thigh_l"), ty = arrow(front, "y", "thigh_l");
  EXPECT_LT(tx.x2 - tx.x1, -10.0);
  EXPECT_GT(ty.y2 - ty.y1, 10.0);
  // The left side (-X) is drawn left of the right side in the front view.
  EXPECT_LT(arrow(front, "x", "thigh_l").x1, arrow(front, "x", "thigh_r").x1);
}

TEST_F(Figure, SmallAndScaledToTheModel) {
  EXPECT_LT(svg.size(), 200'000u);
  // Doubling the patient's size leaves the drawing the same size (arrows scale with the model).
  const auto big = osteon::generate_skeleton({.target_vertices = 4000, .scale = 2.0});
  const auto big_frames = *osteon::compute_frames(big.anatomy, osteon::builtin_recipe());
  const std::string svg2 = osteon::frames_svg(big.anatomy, big_frames);
  const Arrow a = arrow(view(svg, "front"), "x", "hips"), b = arrow(view(svg2, "front"), "x", "hips");
  EXPECT_NEAR(a.x2 - a.x1, b.x2 - b.x1, 0.2);
}

// The scale bar is 0.1 m whatever the manifest's units: a millimetre copy of the model (vertices
// times 1000, "units": "mm") draws the same figure with the same bar, and says millimetres.
TEST_F(Figure, ScaleBarIsATenthOfAMetreInEitherUnit) {
  const std::regex bar(R"re(<g id="legend" class="legend">\n<line x1="([-0-9.]+)" y1="[-0-9.]+" x2="([-0-9.]+)")re");
  const auto bar_px = [&](const std::string& s) {
    std::smatch m;
    EXPECT_TRUE(std::regex_search(s, m, bar));
    return m.empty() ? 0.0 : std::stod(m[2]) - std::stod(m[1]);
  };
  osteon::Anatomy mm = sk.anatomy;
  for (auto& v : mm.mesh.vertices) v *= 1000.0;
  mm.units = osteon::LengthUnit::millimetre;
  const auto mm_frames = *osteon::compute_frames(mm, osteon::builtin_recipe());
  const std::string svg_mm = osteon::frames_svg(mm, mm_frames);
  const double px = bar_px(svg);
  EXPECT_GT(px, 10.0);
  EXPECT_NEAR(bar_px(svg_mm), px, 0.11);
  EXPECT_NE(svg.find(">0.1 m</text>"), std::string::npos);
  EXPECT_NE(svg_mm.find(">0.1 m</text>"), std::string::npos);
  EXPECT_NE(svg.find("metres"), std::string::npos);
  EXPECT_NE(svg_mm.find("millimetres"), std::string::npos);
}

}  // namespace
