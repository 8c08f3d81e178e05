// Which vertex moves with which bone: manifest skin ranges, else recipe regions, else the
// nearest bone centre.
#include <osteon/viz/gltf_export.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <limits>

namespace osteon {

Result<std::optional<SkinRanges>> load_skin_ranges(const std::filesystem::path& path) {
  const std::string source = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot read manifest", source));
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return fail(ErrorKind::parse, fmt::format("{}: malformed JSON: {}", source, e.what()));
  }
  if (!doc.is_object() || !doc.contains("skin")) return std::optional<SkinRanges>{};
  const auto& skin = doc["skin"];
  if (!skin.is_object())
    return fail(ErrorKind::invalid, fmt::format("{}: key 'skin' must be an object of bone -> [[first, last], ...]", source));
  SkinRanges out;
  for (const auto& [bone, ranges] : skin.items()) {
    const auto bad = [&] {
      return fail(ErrorKind::invalid,
                  fmt::format("{}: skin bone '{}': must be an array of [first, last] vertex index pairs", source, bone));
    };
    if (!ranges.is_array()) return bad();
    auto& list = out[bone];
    for (const auto& r : ranges) {
      if (!r.is_array() || r.size() != 2 || !r[0].is_number_unsigned() || !r[1].is_number_unsigned()) return bad();
      const auto first = r[0].get<std::uint64_t>();
      const auto last = r[1].get<std::uint64_t>();
      if (first > last || last > std::numeric_limits<std::uint32_t>::max())
        return fail(ErrorKind::invalid, fmt::format("{}: skin bone '{}': bad range [{}, {}]", source, bone, first, last));
      list.emplace_back(static_cast<std::uint32_t>(first), static_cast<std::uint32_t>(last));
    }
  }
  return std::optional<SkinRanges>{std::move(out)};
}

Result<std::vector<std::uint16_t>> assign_vertices(const Anatomy& anatomy, const Recipe& recipe,
                                                   const std::vector<BoneFrame>& frames, const SkinRanges* skin) {
  constexpr std::uint16_t kNone = std::numeric_limits<std::uint16_t>::max();
  if (frames.empty() || frames.size() >= kNone)
    return fail(ErrorKind::invalid, fmt::format("{}: {} bones cannot be skinned", anatomy.source, frames.size()));
  const std::size_t n = anatomy.mesh.vertices.size();
  std::vector<std::uint16_t> bone_of(n, kNone);
  const auto index_of = [&](std::string_view name) -> std::optional<std::uint16_t> {
    for (std::size_t i = 0; i < frames.size(); ++i)
      if (frames[i].name == name) return static_cast<std::uint16_t>(i);
    return std::nullopt;
  };

  if (skin != nullptr) {
    for (const auto& [bone, ranges] : *skin) {
      const auto b = index_of(bone);
      if (!b) return fail(ErrorKind::invalid, fmt::format("{}: skin: unknown bone '{}'", anatomy.source, bone));
      for (const auto& [first, last] : ranges) {
        if (last >= n)
          return fail(ErrorKind::invalid, fmt::format("{}: skin bone '{}': range [{}, {}] beyond the mesh's {} vertices",
                                                      anatomy.source, bone, first, last, n));
        for (std::size_t v = first; v <= last; ++v) {
          if (bone_of[v] != kNone && bone_of[v] != *b)
            return fail(ErrorKind::invalid, fmt::format("{}: skin: vertex {} given to both '{}' and '{}'", anatomy.source,
                                                        v, frames[bone_of[v]].name, bone));
          bone_of[v] = *b;
        }
      }
    }
  }

  // Regions, by priority: centre, then primary target, then secondary axis; recipe order within.
  const auto claim = [&](std::uint16_t b, const std::vector<std::string>& regions) {
    for (const auto& r : regions) {
      const auto it = anatomy.regions.find(r);
      if (it == anatomy.regions.end()) continue;
      for (const std::uint32_t v : it->second)
        if (bone_of[v] == kNone) bone_of[v] = b;
    }
  };
  for (int pass = 0; pass < 3; ++pass) {
    for (const BoneRecipe& br : recipe.bones) {
      const auto b = index_of(br.name);
      if (!b) continue;
      if (pass == 0) claim(*b, br.centre.regions);
      if (pass == 1 && br.primary_target.kind == TargetKind::barycentre) claim(*b, br.primary_target.names);
      if (pass == 2) {
        claim(*b, br.secondary_from());
        claim(*b, br.secondary_to());
      }
    }
  }

  for (std::size_t v = 0; v < n; ++v) {
    if (bone_of[v] != kNone) continue;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t b = 0; b < frames.size(); ++b) {
      const glm::dvec3 d = anatomy.mesh.vertices[v] - frames[b].frame.centre;
      const double d2 = glm::dot(d, d);
      if (d2 < best) {
        best = d2;
        bone_of[v] = static_cast<std::uint16_t>(b);
      }
    }
  }
  return bone_of;
}

}  // namespace osteon
