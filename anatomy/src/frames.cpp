#include <osteon/anatomy/frames.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

namespace osteon {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

struct Ctx {
  const Anatomy& anatomy;
  const BoneRecipe& bone;
  [[nodiscard]] std::unexpected<Error> err(ErrorKind k, std::string_view what) const {
    return fail(k, fmt::format("{}: bone '{}': {}", anatomy.source, bone.name, what));
  }
  [[nodiscard]] std::unexpected<Error> region_err(ErrorKind k, std::string_view region,
                                                  std::string_view what) const {
    return fail(k, fmt::format("{}: bone '{}': region '{}': {}", anatomy.source, bone.name, region, what));
  }
};

// The union of the named regions' vertex indices (a vertex in two regions counts once).
Result<std::vector<std::uint32_t>> pooled(const Ctx& c, const std::vector<std::string>& names) {
  std::vector<std::uint32_t> out;
  for (const auto& n : names) {
    auto it = c.anatomy.regions.find(n);
    if (it == c.anatomy.regions.end()) return c.region_err(ErrorKind::invalid, n, "missing from the manifest");
    if (it->second.empty()) return c.region_err(ErrorKind::invalid, n, "is empty");
    out.insert(out.end(), it->second.begin(), it->second.end());
  }
  if (names.size() > 1) {
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "+" : "") + v[i];
  return s;
}

glm::dvec3& axis_ref(Frame& f, Axis a) { return a == Axis::x ? f.x : (a == Axis::y ? f.y : f.z); }

// Every region bone `b`'s frame uses, in the order its definition does (centre, primary target:
// the target bones' centre regions or the target regions, secondary from, to), each once.
std::vector<std::string> bone_regions(const BoneRecipe& b, const std::vector<BoneRecipe>& bones,
                                      const std::map<std::string, std::size_t, std::less<>>& index) {
  std::vector<std::string> out;
  const auto add = [&](const std::vector<std::string>& names) {
    for (const auto& n : names)
      if (std::find(out.begin(), out.end(), n) == out.end()) out.push_back(n);
  };
  add(b.centre.regions);
  if (b.primary_target.kind == TargetKind::barycentre) {
    add(b.primary_target.names);
  } else {
    for (const auto& t : b.primary_target.names) add(bones[index.find(t)->second].centre.regions);
  }
  add(b.secondary_from());
  add(b.secondary_to());
  return out;
}

// "region 'a' (missing from the manifest), region 'b' (empty)".
std::string describe_missing(const Anatomy& anatomy, const std::vector<std::string>& missing) {
  std::string s;
  for (const auto& r : missing)
    s += fmt::format("{}region '{}' ({})", s.empty() ? "" : ", ", r,
                     anatomy.regions.contains(r) ? "empty" : "missing from the manifest");
  return s;
}

}  // namespace

Result<FrameSet> compute_available_frames(const Anatomy& anatomy, const Recipe& recipe,
                                          const FrameOptions& options) {
  const auto& bones = recipe.bones;
  std::map<std::string, std::size_t, std::less<>> index;
  for (std::size_t i = 0; i < bones.size(); ++i) index.emplace(bones[i].name, i);
  for (const auto& r : options.required_bones)
    if (!index.contains(r))
      return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': not in the recipe", recipe.source, r));

  // Partial anatomies: which bones have every region they use; whose centres are needed.
  const bool partial = options.allow_partial;
  std::vector<char> computable(bones.size(), 1), centre_needed(bones.size(), 1);
  FrameSet result;
  if (partial) {
    const auto present = [&](const std::string& r) {
      const auto it = anatomy.regions.find(r);
      return it != anatomy.regions.end() && !it->second.empty();
    };
    for (std::size_t i = 0; i < bones.size(); ++i) {
      std::vector<std::string> missing;
      for (const auto& r : bone_regions(bones[i], bones, index))
        if (!present(r)) missing.push_back(r);
      if (missing.empty()) continue;
      computable[i] = 0;
      result.skipped.push_back({bones[i].name, std::move(missing)});
    }
    std::fill(centre_needed.begin(), centre_needed.end(), 0);
    for (std::size_t i = 0; i < bones.size(); ++i) {
      if (!computable[i]) continue;
      centre_needed[i] = 1;
      if (bones[i].primary_target.kind != TargetKind::barycentre)
        for (const auto& t : bones[i].primary_target.names) centre_needed[index.find(t)->second] = 1;
    }
    for (const auto& r : options.required_bones) {
      const auto it = std::find_if(result.skipped.begin(), result.skipped.end(),
                                   [&](const SkippedBone& s) { return s.bone == r; });
      if (it != result.skipped.end())
        return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': cannot be computed: {}", anatomy.source, r,
                                                    describe_missing(anatomy, it->missing)));
    }
    if (result.skipped.size() == bones.size()) {
      std::string why;
      for (const auto& sb : result.skipped)
        why += fmt::format("{}bone '{}': {}", why.empty() ? "" : "; ", sb.bone, describe_missing(anatomy, sb.missing));
      return fail(ErrorKind::invalid, fmt::format("{}: no bone can be computed ({})", anatomy.source, why));
    }
  }

  // Robust mode needs the repaired positions once, whichever bones ask for it.
  const bool any_robust = std::any_of(bones.begin(), bones.end(), [&](const BoneRecipe& b) {
    return b.robust.value_or(options.robust);
  });
  RepairResult repair;
  if (any_robust) repair = repair_misregistered(anatomy.mesh, options.repair);

  // Model scale for relative tolerances: the diagonal of the bounding box of all vertices.
  glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
  for (const auto& v : anatomy.mesh.vertices) {
    lo = glm::min(lo, v);
    hi = glm::max(hi, v);
  }
  const double scale = anatomy.mesh.vertices.empty() ? 1.0 : std::max(glm::length(hi - lo), 1e-300);

  std::vector<BoneFrame> out(bones.size());
  // Pass 1: every centre (centres depend on regions only).
  for (std::size_t i = 0; i < bones.size(); ++i) {
    if (!centre_needed[i]) continue;
    const BoneRecipe& b = bones[i];
    const Ctx c{anatomy, b};
    BoneFrame& f = out[i];
    f.name = b.name;
    f.parent = b.parent;
    f.parent_index = b.parent ? static_cast<int>(index.find(*b.parent)->second) : -1;
    f.robust = b.robust.value_or(options.robust);
    const std::span<const glm::dvec3> pts =
        f.robust ? std::span<const glm::dvec3>(repair.positions) : std::span<const glm::dvec3>(anatomy.mesh.vertices);
    auto idx = pooled(c, b.centre.regions);
    if (!idx) return std::unexpected(idx.error());
    if (b.centre.kind == CentreKind::barycentre) {
      f.frame.centre = barycentre(pts, *idx);
    } else {
      const std::string region = join(b.centre.regions);
      auto fit = f.robust ? fit_sphere_robust(pts, *idx) : fit_sphere(pts, *idx);
      if (!fit) {
        switch (fit.error()) {
          case SphereFitError::too_few_points:
            return c.region_err(ErrorKind::geometry, region,
                                fmt::format("sphere fit needs at least 4 points, the region has {}", idx->size()));
          case SphereFitError::coplanar:
            return c.region_err(ErrorKind::geometry, region, "sphere fit on coplanar (or collinear) points");
          case SphereFitError::did_not_converge:
            return c.region_err(ErrorKind::geometry, region, "sphere fit did not converge");
        }
      }
      if (fit->cap_half_angle_deg < recipe.min_cap_half_angle_deg) {
        return c.region_err(ErrorKind::geometry, region,
                            fmt::format("sphere fit cap half-angle {:.1f} deg is under the {:.1f} deg "
                                        "threshold: too small a cap to fit",
                                        fit->cap_half_angle_deg, recipe.min_cap_half_angle_deg));
      }
      f.frame.centre = fit->centre;
      f.fit = *fit;
    }
  }
  // Pass 2: axes.
  const double min_sin = std::sin(recipe.min_secondary_angle_deg / kDeg);
  for (std::size_t i = 0; i < bones.size(); ++i) {
    if (!computable[i]) continue;
    const BoneRecipe& b = bones[i];
    const Ctx c{anatomy, b};
    BoneFrame& f = out[i];
    const std::span<const glm::dvec3> pts =
        f.robust ? std::span<const glm::dvec3>(repair.positions) : std::span<const glm::dvec3>(anatomy.mesh.vertices);
    glm::dvec3 target(0.0);
    switch (b.primary_target.kind) {
      case TargetKind::bone:
        target = out[index.find(b.primary_target.names[0])->second].frame.centre;
        break;
      case TargetKind::midpoint: {
        for (const auto& n : b.primary_target.names) target += out[index.find(n)->second].frame.centre;
        target /= static_cast<double>(b.primary_target.names.size());
        break;
      }
      case TargetKind::barycentre: {
        auto idx = pooled(c, b.primary_target.names);
        if (!idx) return std::unexpected(idx.error());
        target = barycentre(pts, *idx);
        break;
      }
    }
    const glm::dvec3 pvec = target - f.frame.centre;
    const double plen = glm::length(pvec);
    if (!(plen > 1e-9 * scale))
      return c.err(ErrorKind::geometry, "primary axis target coincides with the bone's centre");
    const glm::dvec3 primary = pvec / plen;

    auto from = pooled(c, b.secondary_from());
    if (!from) return std::unexpected(from.error());
    auto to = pooled(c, b.secondary_to());
    if (!to) return std::unexpected(to.error());
    const glm::dvec3 svec = barycentre(pts, *to) - barycentre(pts, *from);
    const double slen = glm::length(svec);
    const std::string sdesc = fmt::format("secondary axis {} (regions {} -> {})", axis_name(b.secondary.axis),
                                          join(b.secondary_from()), join(b.secondary_to()));
    if (!(slen > 1e-9 * scale)) return c.err(ErrorKind::geometry, sdesc + " has zero length");
    // Gram-Schmidt: project into the plane whose normal is the primary axis, then normalise.
    glm::dvec3 sperp = svec - glm::dot(svec, primary) * primary;
    const double sperp_len = glm::length(sperp);
    if (!(sperp_len > min_sin * slen)) {
      const double ang = std::asin(std::clamp(sperp_len / slen, 0.0, 1.0)) * kDeg;
      return c.err(ErrorKind::geometry,
                   fmt::format("{} is (anti)parallel to the primary axis {} ({:.3f} deg apart, minimum {} deg)",
                               sdesc, axis_name(b.primary_axis), ang, recipe.min_secondary_angle_deg));
    }
    sperp /= sperp_len;
    // A second projection removes the rounding of the first (orthogonality to 1e-16).
    sperp -= glm::dot(sperp, primary) * primary;
    sperp = glm::normalize(sperp);
    axis_ref(f.frame, b.primary_axis) = primary;
    axis_ref(f.frame, b.secondary.axis) = sperp;
    switch (b.cross) {  // right-handed completion
      case Axis::x: f.frame.x = glm::cross(f.frame.y, f.frame.z); break;
      case Axis::y: f.frame.y = glm::cross(f.frame.z, f.frame.x); break;
      case Axis::z: f.frame.z = glm::cross(f.frame.x, f.frame.y); break;
    }
    axis_ref(f.frame, b.cross) = glm::normalize(axis_ref(f.frame, b.cross));

    // Bookkeeping for robust mode: how many of this bone's vertices were repaired.
    std::set<std::uint32_t> used;
    auto add = [&](const std::vector<std::string>& names) {
      for (const auto& n : names)
        if (auto it = anatomy.regions.find(n); it != anatomy.regions.end()) used.insert(it->second.begin(), it->second.end());
    };
    add(b.centre.regions);
    if (b.primary_target.kind == TargetKind::barycentre) add(b.primary_target.names);
    add(b.secondary.from);
    add(b.secondary.to);
    f.region_vertices = used.size();
    if (f.robust && repair.has_connectivity)
      for (auto v : used) f.repaired_vertices += repair.flagged[v];
  }
  if (!partial) {
    result.bones = std::move(out);
    return result;
  }
  // The computed bones only; each one's parent_index the nearest computed ancestor.
  std::vector<int> new_index(bones.size(), -1);
  for (std::size_t i = 0; i < bones.size(); ++i) {
    if (!computable[i]) continue;
    int up = bones[i].parent ? static_cast<int>(index.find(*bones[i].parent)->second) : -1;
    while (up >= 0 && !computable[static_cast<std::size_t>(up)]) {
      const auto& p = bones[static_cast<std::size_t>(up)].parent;
      up = p ? static_cast<int>(index.find(*p)->second) : -1;
    }
    out[i].parent_index = up >= 0 ? new_index[static_cast<std::size_t>(up)] : -1;
    new_index[i] = static_cast<int>(result.bones.size());
    result.bones.push_back(std::move(out[i]));
  }
  return result;
}

Result<std::vector<BoneFrame>> compute_frames(const Anatomy& anatomy, const Recipe& recipe,
                                              const FrameOptions& options) {
  auto f = compute_available_frames(anatomy, recipe, options);
  if (!f) return std::unexpected(f.error());
  return std::move(f->bones);
}

namespace {
std::string num(double v) { return fmt::format("{:.17g}", v); }
std::string vec(const glm::dvec3& v) { return fmt::format("[{}, {}, {}]", num(v.x), num(v.y), num(v.z)); }
std::string json_string(std::string_view s) {
  std::string o = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') o += '\\';
    o += ch;
  }
  return o + "\"";
}
}  // namespace

std::string frames_to_json(const std::vector<BoneFrame>& bones) {
  std::string s = "{\"bones\": [\n";
  for (std::size_t i = 0; i < bones.size(); ++i) {
    const auto& b = bones[i];
    s += fmt::format("  {{\"name\": {}, \"parent\": {}, \"centre\": {}, \"x\": {}, \"y\": {}, \"z\": {}",
                     json_string(b.name), b.parent ? json_string(*b.parent) : "null", vec(b.frame.centre),
                     vec(b.frame.x), vec(b.frame.y), vec(b.frame.z));
    if (b.fit) {
      s += fmt::format(", \"fit\": {{\"radius\": {}, \"rms\": {}, \"max_residual\": {}, \"cap_half_angle_deg\": {}, "
                       "\"points\": {}, \"outliers\": {}}}",
                       num(b.fit->radius), num(b.fit->rms), num(b.fit->max_residual),
                       num(b.fit->cap_half_angle_deg), b.fit->points, b.fit->outliers);
    }
    if (b.robust)
      s += fmt::format(", \"robust\": {{\"region_vertices\": {}, \"repaired_vertices\": {}}}", b.region_vertices,
                       b.repaired_vertices);
    s += i + 1 < bones.size() ? "},\n" : "}\n";
  }
  s += "]}\n";
  return s;
}

std::string frames_to_json(const FrameSet& frames) {
  std::string s = frames_to_json(frames.bones);
  if (frames.skipped.empty()) return s;
  s.resize(s.size() - 2);  // "}\n": the object continues
  s += ",\n\"skipped\": [\n";
  for (std::size_t i = 0; i < frames.skipped.size(); ++i) {
    const auto& sb = frames.skipped[i];
    std::string missing;
    for (const auto& r : sb.missing) missing += (missing.empty() ? "" : ", ") + json_string(r);
    s += fmt::format("  {{\"bone\": {}, \"missing\": [{}]}}{}\n", json_string(sb.bone), missing,
                     i + 1 < frames.skipped.size() ? "," : "");
  }
  s += "]}\n";
  return s;
}

std::vector<BoneRest> to_bone_rest(const std::vector<BoneFrame>& bones, double metres_per_unit) {
  std::vector<BoneRest> out;
  out.reserve(bones.size());
  for (const auto& b : bones) {
    std::optional<std::string> parent;
    if (b.parent && std::any_of(bones.begin(), bones.end(), [&](const BoneFrame& o) { return o.name == *b.parent; }))
      parent = b.parent;
    else if (b.parent_index >= 0 && static_cast<std::size_t>(b.parent_index) < bones.size())
      parent = bones[static_cast<std::size_t>(b.parent_index)].name;
    Frame f = b.frame;
    f.centre *= metres_per_unit;
    out.push_back({b.name, std::move(parent), f});
  }
  return out;
}

std::string skipped_summary(const std::vector<SkippedBone>& skipped) {
  std::string s;
  for (const auto& sb : skipped) {
    std::string missing;
    for (const auto& r : sb.missing) missing += (missing.empty() ? "" : ", ") + r;
    s += fmt::format("skipped {}: missing region{} {}\n", sb.bone, sb.missing.size() == 1 ? "" : "s", missing);
  }
  return s;
}

std::string frames_summary(const std::vector<BoneFrame>& bones) {
  std::string s = fmt::format("{:<14} {:<14} {:>28}  {}\n", "bone", "parent", "centre", "fit / robust");
  for (const auto& b : bones) {
    std::string extra;
    if (b.fit)
      extra = fmt::format("sphere r={:.5g} rms={:.3g} max={:.3g} cap={:.1f}deg", b.fit->radius, b.fit->rms,
                          b.fit->max_residual, b.fit->cap_half_angle_deg);
    if (b.robust) extra += fmt::format("{}repaired {}/{} vertices", extra.empty() ? "" : "; ", b.repaired_vertices,
                                       b.region_vertices);
    s += fmt::format("{:<14} {:<14} [{:8.4f} {:8.4f} {:8.4f}]  {}\n", b.name, b.parent.value_or("-"),
                     b.frame.centre.x, b.frame.centre.y, b.frame.centre.z, extra);
  }
  return s;
}

}  // namespace osteon
