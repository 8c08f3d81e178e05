#pragma once
// The bone frames' analytic ground truth on the generated skeleton: the seed's rules written out
// by hand per bone, from the generator's analytic region centres (the exact barycentre of each
// region's vertices, the exact centre of each head's sphere). Independent of the recipe
// machinery on purpose. Used by frames_test.cpp (the plain estimators, to 1e-11 on clean
// meshes) and robust_test.cpp (robust mode under misregistration).
#include <osteon/anatomy/generator.hpp>
#include <osteon/rt_core/frame.hpp>

#include <glm/glm.hpp>

#include <map>
#include <string>

namespace osteon::test {

inline std::map<std::string, osteon::Frame> analytic_frames(const osteon::GeneratedSkeleton& sk) {
  auto C = [&](const std::string& n) { return sk.region(n).centre; };
  auto N = [&](const std::string& n) { return static_cast<double>(sk.anatomy.regions.at(n).size()); };
  auto pool = [&](const std::string& a, const std::string& b) { return (N(a) * C(a) + N(b) * C(b)) / (N(a) + N(b)); };
  auto perp = [](glm::dvec3 v, const glm::dvec3& y) { return glm::normalize(v - glm::dot(v, y) * y); };
  std::map<std::string, osteon::Frame> f;
  auto yx = [&](const std::string& name, glm::dvec3 c, glm::dvec3 target, glm::dvec3 xraw) {
    osteon::Frame fr;
    fr.centre = c;
    fr.y = glm::normalize(target - c);
    fr.x = perp(xraw, fr.y);
    fr.z = glm::cross(fr.x, fr.y);
    f[name] = fr;
  };
  for (const std::string s : {"l", "r"}) {
    osteon::Frame sh;
    sh.centre = C("clavicle_sternal_" + s);
    sh.y = glm::normalize(C("clavicle_acromial_" + s) - sh.centre);
    sh.z = perp(C("scapula_superior_" + s) - C("scapula_inferior_" + s), sh.y);
    sh.x = glm::cross(sh.y, sh.z);
    f["shoulder_" + s] = sh;
  }
  const glm::dvec3 chest_c = pool("lumbar_spine", "ribs");
  yx("hips", C("pelvis"), C("l4_body"), C("ilium_r") - C("ilium_l"));
  yx("lower_spine", C("l4_body"), chest_c, C("ilium_r") - C("ilium_l"));
  yx("chest", chest_c, 0.5 * (f["shoulder_l"].centre + f["shoulder_r"].centre), C("ribs_r") - C("ribs_l"));
  for (const std::string s : {"l", "r"}) {
    const double sign = s == "l" ? 1.0 : -1.0;  // the right side's X is the opposite direction
    const auto hm = C("humerus_condyle_medial_" + s), hl = C("humerus_condyle_lateral_" + s);
    const auto fm = C("femur_condyle_medial_" + s), fl = C("femur_condyle_lateral_" + s);
    yx("upper_arm_" + s, C("humerus_head_" + s), pool("humerus_condyle_medial_" + s, "humerus_condyle_lateral_" + s),
       sign * (hm - hl));
    yx("forearm_" + s, C("ulna_trochlea_" + s), C("ulna_head_" + s), sign * (hl - hm));
    yx("thigh_" + s, C("femur_head_" + s), pool("femur_condyle_medial_" + s, "femur_condyle_lateral_" + s),
       sign * (fl - fm));
    yx("shin_" + s, C("tibia_intercondylar_" + s), C("tibia_malleolus_" + s), sign * (fl - fm));
  }
  return f;
}

}  // namespace osteon::test
