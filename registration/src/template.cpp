#include <osteon/registration/template.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace osteon::registration {

const TemplatePart* Template::find(std::string_view part) const noexcept {
  for (const auto& p : parts)
    if (p.name == part) return &p;
  return nullptr;
}

const TemplatePart* Template::other_side(std::string_view part) const noexcept {
  if (part.size() < 3 || part[part.size() - 2] != '_') return nullptr;
  const char side = part.back();
  if (side != 'l' && side != 'r') return nullptr;
  std::string other(part);
  other.back() = side == 'l' ? 'r' : 'l';
  return find(other);
}

std::string Template::part_names() const {
  std::string s;
  for (const auto& p : parts) s += (s.empty() ? "" : ", ") + p.name;
  return s;
}

Result<Template> load_template(const std::filesystem::path& manifest) {
  auto anatomy = load_anatomy(manifest);
  if (!anatomy) return std::unexpected(anatomy.error());
  Template t;
  t.anatomy = std::move(*anatomy);
  const std::string src = manifest.string();
  // The keys osteon::load_anatomy leaves to others: "units" and "skin".
  std::ifstream in(manifest, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  nlohmann::json doc = nlohmann::json::parse(ss.str(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return fail(ErrorKind::parse, fmt::format("{}: malformed JSON", src));
  if (auto u = doc.find("units"); u != doc.end()) {
    if (u->is_string() && *u == "m") {
      t.metres_per_unit = 1.0;
    } else if (u->is_string() && *u == "mm") {
      t.metres_per_unit = 1e-3;
    } else {
      return fail(ErrorKind::invalid, fmt::format("{}: key 'units' must be \"m\" or \"mm\"", src));
    }
  }
  const auto& A = t.anatomy;
  const auto total = static_cast<std::uint32_t>(A.mesh.vertices.size());
  for (std::size_t i = 0; i < A.mesh_files.size(); ++i) {
    TemplatePart p;
    p.name = std::filesystem::path(A.mesh_files[i]).stem().string();
    if (t.find(p.name) != nullptr)
      return fail(ErrorKind::invalid, fmt::format("{}: part '{}': two meshes have that name", src, p.name));
    p.first_vertex = A.mesh_first_vertex[i];
    const std::uint32_t end = i + 1 < A.mesh_first_vertex.size() ? A.mesh_first_vertex[i + 1] : total;
    p.vertex_count = end - p.first_vertex;
    t.parts.push_back(std::move(p));
  }
  for (std::size_t ti = 0; ti < A.mesh.triangles.size(); ++ti) {
    const auto v = A.mesh.triangles[ti][0];
    auto it = std::upper_bound(A.mesh_first_vertex.begin(), A.mesh_first_vertex.end(), v);
    const auto mi = static_cast<std::size_t>(it - A.mesh_first_vertex.begin()) - 1;
    t.parts[mi].triangles.push_back(static_cast<std::uint32_t>(ti));
  }
  if (auto skin = doc.find("skin"); skin != doc.end()) {
    if (!skin->is_object()) return fail(ErrorKind::invalid, fmt::format("{}: key 'skin' must be an object", src));
    for (auto& p : t.parts) {
      for (const auto& [bone, ranges] : skin->items()) {
        if (!ranges.is_array()) return fail(ErrorKind::invalid, fmt::format("{}: skin '{}': must be an array", src, bone));
        for (const auto& r : ranges) {
          if (!r.is_array() || r.size() != 2 || !r[0].is_number_unsigned() || !r[1].is_number_unsigned())
            return fail(ErrorKind::invalid, fmt::format("{}: skin '{}': ranges are [first, last] pairs", src, bone));
          if (r[0].get<std::uint64_t>() <= p.first_vertex && p.first_vertex <= r[1].get<std::uint64_t>()) p.bone = bone;
        }
      }
    }
  }
  if (t.parts.empty()) return fail(ErrorKind::invalid, fmt::format("{}: the template has no parts", src));
  return t;
}

std::filesystem::path generic_template_path() {
  if (const char* dir = std::getenv("OSTEON_TEMPLATE_DIR"); dir != nullptr && *dir != '\0')
    return std::filesystem::path(dir) / "template.json";
  const std::filesystem::path installed = std::filesystem::path(OSTEON_TEMPLATE_INSTALL_DIR) / "template.json";
  std::error_code ec;
  if (std::filesystem::is_regular_file(installed, ec)) return installed;
  return std::filesystem::path(OSTEON_TEMPLATE_SOURCE_DIR) / "template.json";
}

}  // namespace osteon::registration
