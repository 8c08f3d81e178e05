// The registration's outputs: the patient's labelled manifest and the report (JSON and table).
#include <osteon/registration/register.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <fstream>

namespace osteon::registration {

namespace {
using nlohmann::ordered_json;

// `mesh` as seen from the folder of `out`.
std::string relative_to(const std::filesystem::path& mesh, const std::filesystem::path& out) {
  std::error_code ec;
  const auto m = std::filesystem::weakly_canonical(std::filesystem::absolute(mesh, ec), ec);
  auto dir = std::filesystem::absolute(out, ec).parent_path();
  dir = std::filesystem::weakly_canonical(dir, ec);
  const auto rel = m.lexically_relative(dir);
  return rel.empty() ? m.string() : rel.generic_string();
}

double round_sig(double v) { return std::stod(fmt::format("{:.6g}", v)); }
}  // namespace

Result<void> save_registration(const Registration& reg, const std::filesystem::path& out) {
  ordered_json doc;
  doc["format"] = kAnatomyFormat;
  doc["units"] = reg.units;
  ordered_json meshes = ordered_json::array();
  for (const auto& m : reg.anatomy.mesh_files) meshes.push_back(relative_to(m, out));
  doc["meshes"] = std::move(meshes);
  doc["vertex_count"] = reg.anatomy.mesh.vertices.size();
  ordered_json regions = ordered_json::object();
  for (const auto& [name, idx] : reg.anatomy.regions) regions[name] = idx;
  doc["regions"] = std::move(regions);
  ordered_json skin = ordered_json::object();
  for (const auto& [bone, ranges] : reg.skin) {
    ordered_json r = ordered_json::array();
    for (const auto& [a, b] : ranges) r.push_back({a, b});
    skin[bone] = std::move(r);
  }
  doc["skin"] = std::move(skin);
  // Write whole or not at all: a temporary beside it, renamed over it.
  const auto tmp = std::filesystem::path(out.string() + ".tmp");
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return fail(ErrorKind::io, fmt::format("{}: cannot open for writing", out.string()));
    f << doc.dump() << '\n';
    f.close();
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      return fail(ErrorKind::io, fmt::format("{}: write failed", out.string()));
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, out, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp, ec);
    return fail(ErrorKind::io, fmt::format("{}: cannot write: {}", out.string(), why));
  }
  return {};
}

std::string report_to_json(const Registration& reg) {
  ordered_json doc;
  doc["units"] = reg.units;
  doc["seconds"] = round_sig(reg.seconds);
  ordered_json parts = ordered_json::array();
  for (const auto& p : reg.parts) {
    ordered_json j;
    j["mesh"] = p.mesh;
    j["parts"] = p.parts;
    j["vertices"] = p.vertices;
    j["unique_vertices"] = p.unique_vertices;
    j["units"] = p.units;
    j["scale"] = round_sig(p.scale);
    j["similarity_rms"] = round_sig(p.similarity_rms);
    j["relative_rms"] = round_sig(p.relative_rms);
    j["rms"] = round_sig(p.rms);
    j["p95"] = round_sig(p.p95);
    if (p.other_side_rms >= 0.0) j["other_side_rms"] = round_sig(p.other_side_rms);
    j["starts"] = p.starts;
    j["iterations"] = p.iterations;
    j["seconds"] = round_sig(p.seconds);
    ordered_json regions = ordered_json::array();
    for (const auto& r : p.regions)
      regions.push_back({{"name", r.name}, {"vertices", r.vertices}, {"coverage", round_sig(r.coverage)}, {"kept", r.kept}});
    j["regions"] = std::move(regions);
    j["verdict"] = p.verdict;
    parts.push_back(std::move(j));
  }
  doc["parts"] = std::move(parts);
  ordered_json left = ordered_json::array();
  for (const auto& l : reg.left_out) left.push_back({{"region", l.region}, {"reason", l.reason}});
  doc["left_out"] = std::move(left);
  return doc.dump(2) + "\n";
}

std::string report_summary(const Registration& reg) {
  std::string s = fmt::format("{:<28} {:>8} {:>7} {:>10} {:>10} {:>6} {:>7}  {}\n", "mesh (parts)", "vertices",
                              "scale", "rms", "p95", "iter", "time", "verdict");
  for (const auto& p : reg.parts) {
    std::string name = std::filesystem::path(p.mesh).filename().string();
    std::string parts;
    for (const auto& x : p.parts) parts += (parts.empty() ? "" : ",") + x;
    if (name.find(parts) == std::string::npos) name += " (" + parts + ")";
    s += fmt::format("{:<28} {:>8} {:>7.4f} {:>7.3g} {:<2} {:>7.3g} {:<2} {:>6} {:>6.2f}s  {}\n", name, p.vertices,
                     p.scale, p.rms, p.units, p.p95, p.units, p.iterations, p.seconds, p.verdict);
  }
  for (const auto& l : reg.left_out) s += fmt::format("left out: {}: {}\n", l.region, l.reason);
  s += fmt::format("{} meshes in {:.2f} s; units {}\n", reg.parts.size(), reg.seconds, reg.units);
  return s;
}

}  // namespace osteon::registration
