// Registration on patients whose truth is known: the template's own parts, warped as people
// differ, posed in a scanner frame in millimetres, resampled dense and noised
// (synthetic_patient.hpp); the truth regions ride through the warp.
#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/geometry.hpp>
#include <osteon/registration/register.hpp>
#include <osteon/registration/template.hpp>

#include "synthetic_patient.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>
#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace osteon::registration {
namespace {

namespace fs = std::filesystem;
using osteon::testing::make_patient;
using osteon::testing::PatientPart;
using osteon::testing::WarpOptions;

#ifdef OSTEON_REGISTRATION_SMALL
constexpr std::size_t kDense = 2500;
#else
constexpr std::size_t kDense = 20000;
#endif

fs::path template_path() { return fs::path(OSTEON_SOURCE_DIR) / "data/template/template.json"; }

const Template& the_template() {
  static const Template t = [] {
    auto r = load_template(template_path());
    EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().message);
    return r ? std::move(*r) : Template{};
  }();
  return t;
}

struct TempDir {
  fs::path dir;
  explicit TempDir(const std::string& name) {
    dir = fs::temp_directory_path() / fmt::format("osteon-registration-{}-{}", name, ::getpid());
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

// The patient's parts written as PLY files named by part, and their inputs.
std::vector<PatientInput> write_parts(const std::vector<PatientPart>& parts, const fs::path& dir) {
  std::vector<PatientInput> in;
  for (const auto& p : parts) {
    const fs::path f = dir / (p.part + ".ply");
    EXPECT_TRUE(save_mesh(p.mesh, f).has_value());
    in.push_back({f, {}});
  }
  return in;
}

glm::dvec3 centre_of(const std::vector<glm::dvec3>& pts, const std::vector<std::uint32_t>& idx) {
  glm::dvec3 c(0.0);
  for (auto i : idx) c += pts[i];
  return c / static_cast<double>(idx.size());
}

TEST(Registration, FemurWarpedDense) {
  const auto& T = the_template();
  ASSERT_FALSE(T.parts.empty());
  WarpOptions w;
  w.seed = 3;
  w.min_vertices = kDense;
  if (std::getenv("NOWARP")) { w.smooth_fraction = 0; w.stretch = 0; w.femur_anteversion_deg = 0; w.noise_sigma = 0; w.jitter = 0; }
  if (std::getenv("NOJIT")) { w.jitter = 0; }
  if (std::getenv("NOANT")) { w.femur_anteversion_deg = 0; }
  if (std::getenv("NOSTR")) { w.stretch = 0; }
  const auto parts = make_patient(T.anatomy, {"femur_r"}, w);
  TempDir tmp("femur");
  const auto inputs = write_parts(parts, tmp.dir);
  auto reg = register_patient(T, inputs);
  ASSERT_TRUE(reg.has_value()) << reg.error().message;
  fmt::print("{}", report_summary(*reg));
  const auto& truth = parts[0].truth;
  const auto& verts = reg->anatomy.mesh.vertices;
  for (const auto& name : {"femur_condyle_medial_r", "femur_condyle_lateral_r", "femur_head_r"}) {
    ASSERT_TRUE(reg->anatomy.regions.contains(name)) << name;
    const auto a = centre_of(verts, reg->anatomy.regions.at(name));
    const auto b = centre_of(parts[0].mesh.vertices, truth.at(name));
    fmt::print("{}: {} vertices (truth {}), barycentre off by {:.3f} mm\n", name, reg->anatomy.regions.at(name).size(),
               truth.at(name).size(), glm::length(a - b));
  }
  auto fa = fit_sphere(verts, reg->anatomy.regions.at("femur_head_r"));
  auto fb = fit_sphere(parts[0].mesh.vertices, truth.at("femur_head_r"));
  ASSERT_TRUE(fa && fb);
  fmt::print("head sphere centre off by {:.3f} mm\n", glm::length(fa->centre - fb->centre));
  auto recipe = parse_recipe(R"({"format": "osteon-recipe/1", "bones": [
    {"name": "thigh_r", "parent": null, "side": "right", "centre": {"sphere_fit": ["femur_head_r"]},
     "primary": {"axis": "y", "to": {"barycentre": ["femur_condyle_medial_r", "femur_condyle_lateral_r"]}},
     "secondary": {"axis": "x", "from": ["femur_condyle_lateral_r"], "to": ["femur_condyle_medial_r"]}, "cross": "z"}]})", "t");
  ASSERT_TRUE(recipe) << recipe.error().message;
  auto ta = osteon::testing::truth_anatomy(parts);
  auto f1 = compute_frames(reg->anatomy, *recipe);
  auto f2 = compute_frames(ta, *recipe);
  ASSERT_TRUE(f1 && f2);
  const auto& A = (*f1)[0].frame; const auto& B = (*f2)[0].frame;
  auto ang = [](glm::dvec3 a, glm::dvec3 b) { return std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0)) * 180 / std::numbers::pi; };
  fmt::print("thigh: centre {:.3f} mm, x {:.3f} y {:.3f} z {:.3f} deg\n", glm::length(A.centre - B.centre), ang(A.x, B.x), ang(A.y, B.y), ang(A.z, B.z));
}

}  // namespace
}  // namespace osteon::registration
