#include <osteon/anatomy/manifest.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>

namespace osteon {

namespace {
using nlohmann::json;

std::string read_text(const std::filesystem::path& p, bool& ok) {
  std::ifstream in(p, std::ios::binary);
  ok = static_cast<bool>(in);
  if (!ok) return {};
  std::ostringstream ss;
  ss << in.rdbuf();
  return std::move(ss).str();
}
}  // namespace

std::string_view unit_name(LengthUnit u) noexcept { return u == LengthUnit::millimetre ? "mm" : "m"; }
double metres_per_unit(LengthUnit u) noexcept { return u == LengthUnit::millimetre ? 1e-3 : 1.0; }

Result<void> validate_regions(Anatomy& anatomy) {
  const std::size_t n = anatomy.mesh.vertices.size();
  for (auto& [name, idx] : anatomy.regions) {
    if (std::adjacent_find(idx.begin(), idx.end(), std::greater_equal<>()) != idx.end()) {
      std::sort(idx.begin(), idx.end());  // labels as written may be in any order, with repeats
      idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
    }
    if (!idx.empty() && idx.back() >= n) {
      return fail(ErrorKind::invalid,
                  fmt::format("{}: region '{}': vertex index {} out of range (the meshes have {} "
                              "vertices)",
                              anatomy.source, name, idx.back(), n));
    }
  }
  return {};
}

namespace {
Result<Anatomy> parse_anatomy_impl(std::string_view text, const std::string& source,
                                   const std::filesystem::path& base_dir) {
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {  // parse_error, and out_of_range for number overflow
    return fail(ErrorKind::parse, fmt::format("{}: malformed JSON: {}", source, e.what()));
  }
  if (!doc.is_object()) return fail(ErrorKind::parse, fmt::format("{}: manifest must be a JSON object", source));
  auto fmt_it = doc.find("format");
  if (fmt_it == doc.end() || !fmt_it->is_string() || fmt_it->get<std::string>() != kAnatomyFormat) {
    return fail(ErrorKind::invalid,
                fmt::format("{}: key 'format' must be \"{}\"", source, kAnatomyFormat));
  }
  auto meshes_it = doc.find("meshes");
  if (meshes_it == doc.end() || !meshes_it->is_array() || meshes_it->empty()) {
    return fail(ErrorKind::invalid, fmt::format("{}: key 'meshes' must be a non-empty array of paths", source));
  }
  Anatomy anatomy;
  anatomy.source = source;
  if (auto u = doc.find("units"); u != doc.end()) {
    const std::string unit = u->is_string() ? u->get<std::string>() : std::string();
    if (unit == "mm") {
      anatomy.units = LengthUnit::millimetre;
    } else if (unit != "m") {
      return fail(ErrorKind::invalid,
                  fmt::format("{}: key 'units' must be \"m\" or \"mm\", not {}", source, u->dump()));
    }
  }
  for (const auto& m : *meshes_it) {
    if (!m.is_string()) return fail(ErrorKind::invalid, fmt::format("{}: key 'meshes': entries must be strings", source));
    const std::filesystem::path p = base_dir / m.get<std::string>();
    auto mesh = load_mesh(p);
    if (!mesh) return std::unexpected(mesh.error());
    const auto base = static_cast<std::uint32_t>(anatomy.mesh.vertices.size());
    if (anatomy.mesh.vertices.size() + mesh->vertices.size() > 0xFFFFFFFFu)
      return fail(ErrorKind::invalid, fmt::format("{}: more than 2^32 vertices", source));
    anatomy.mesh_files.push_back(p.string());
    anatomy.mesh_first_vertex.push_back(base);
    if (base == 0) {  // the first (often only) mesh: take it, no copy
      anatomy.mesh = std::move(*mesh);
      continue;
    }
    anatomy.mesh.vertices.insert(anatomy.mesh.vertices.end(), mesh->vertices.begin(), mesh->vertices.end());
    anatomy.mesh.triangles.reserve(anatomy.mesh.triangles.size() + mesh->triangles.size());
    for (const auto& t : mesh->triangles) anatomy.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  if (auto vc = doc.find("vertex_count"); vc != doc.end()) {
    if (!vc->is_number_unsigned())
      return fail(ErrorKind::invalid, fmt::format("{}: key 'vertex_count' must be a non-negative integer", source));
    const auto declared = vc->get<std::uint64_t>();
    if (declared != anatomy.mesh.vertices.size()) {
      return fail(ErrorKind::invalid,
                  fmt::format("{}: vertex count mismatch: manifest says {}, the meshes have {} (labels "
                              "made on another topology?)",
                              source, declared, anatomy.mesh.vertices.size()));
    }
  }
  auto regions_it = doc.find("regions");
  if (regions_it == doc.end() || !regions_it->is_object())
    return fail(ErrorKind::invalid, fmt::format("{}: key 'regions' must be an object", source));
  for (const auto& [name, list] : regions_it->items()) {
    if (!list.is_array())
      return fail(ErrorKind::invalid, fmt::format("{}: region '{}': must be an array of vertex indices", source, name));
    std::vector<std::uint32_t> idx;
    idx.reserve(list.size());
    for (std::size_t k = 0; k < list.size(); ++k) {
      const auto& v = list[k];
      const auto* u = v.get_ptr<const json::number_unsigned_t*>();  // non-negative integers only
      if (u == nullptr || *u > 0xFFFFFFFFull) {
        return fail(ErrorKind::invalid,
                    fmt::format("{}: region '{}': entry {} ({}) is not a vertex index", source, name, k,
                                v.dump()));
      }
      idx.push_back(static_cast<std::uint32_t>(*u));
    }
    anatomy.regions.emplace(name, std::move(idx));
  }
  if (auto ok = validate_regions(anatomy); !ok) return std::unexpected(ok.error());
  return anatomy;
}

}  // namespace

Result<Anatomy> parse_anatomy(std::string_view text, const std::string& source,
                              const std::filesystem::path& base_dir) {
  try {
    return parse_anatomy_impl(text, source, base_dir);
  } catch (const json::exception& e) {  // a type the checks above did not anticipate
    return fail(ErrorKind::invalid, fmt::format("{}: {}", source, e.what()));
  }
}

Result<Anatomy> load_anatomy(const std::filesystem::path& path) {
  bool ok = false;
  const std::string text = read_text(path, ok);
  if (!ok) return fail(ErrorKind::io, fmt::format("{}: cannot read manifest", path.string()));
  return parse_anatomy(text, path.string(), path.parent_path());
}

Result<void> save_manifest(const Anatomy& anatomy, const std::vector<std::string>& mesh_names,
                           const std::filesystem::path& path) {
  json doc;
  doc["format"] = kAnatomyFormat;
  doc["meshes"] = mesh_names;
  doc["vertex_count"] = anatomy.mesh.vertices.size();
  if (anatomy.units != LengthUnit::metre) doc["units"] = std::string(unit_name(anatomy.units));
  json regions = json::object();
  for (const auto& [name, idx] : anatomy.regions) regions[name] = idx;
  doc["regions"] = std::move(regions);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return fail(ErrorKind::io, fmt::format("{}: cannot open for writing", path.string()));
  out << doc.dump() << '\n';
  if (!out) return fail(ErrorKind::io, fmt::format("{}: write failed", path.string()));
  return {};
}

}  // namespace osteon
