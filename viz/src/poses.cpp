// Recorded poses (JSON lines) for the glTF animation.
#include <osteon/viz/gltf_export.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

namespace osteon {

namespace {
using nlohmann::json;

bool read_vec(const json& j, std::size_t n, double* out) {
  if (!j.is_array() || j.size() != n) return false;
  for (std::size_t i = 0; i < n; ++i) {
    if (!j[i].is_number()) return false;
    out[i] = j[i].get<double>();
    if (!std::isfinite(out[i])) return false;
  }
  return true;
}

Result<PoseRecord> parse_record(const std::string& line, const std::string& where) {
  json j;
  try {
    j = json::parse(line);
  } catch (const json::exception& e) {
    return fail(ErrorKind::parse, fmt::format("{}: malformed JSON: {}", where, e.what()));
  }
  if (!j.is_object()) return fail(ErrorKind::parse, fmt::format("{}: each line must be a JSON object", where));
  PoseRecord r;
  if (!j.contains("t") || !j["t"].is_number() || !std::isfinite(j["t"].get<double>()))
    return fail(ErrorKind::invalid, fmt::format("{}: key 't' must be a number (seconds)", where));
  r.t = j["t"].get<double>();
  if (j.contains("seq")) {
    if (!j["seq"].is_number_integer()) return fail(ErrorKind::invalid, fmt::format("{}: key 'seq' must be an integer", where));
    r.seq = j["seq"].get<std::int64_t>();
  }
  if (!j.contains("bones") || !j["bones"].is_array())
    return fail(ErrorKind::invalid, fmt::format("{}: key 'bones' must be an array", where));
  for (const json& b : j["bones"]) {
    if (!b.is_object() || !b.contains("name") || !b["name"].is_string())
      return fail(ErrorKind::invalid, fmt::format("{}: every bone needs a string 'name'", where));
    RecordedBonePose p;
    p.name = b["name"].get<std::string>();
    double pos[3];
    double rot[4];
    if (!b.contains("position") || !read_vec(b["position"], 3, pos))
      return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': 'position' must be [x, y, z]", where, p.name));
    if (!b.contains("rotation") || !read_vec(b["rotation"], 4, rot))
      return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': 'rotation' must be [w, x, y, z]", where, p.name));
    const glm::dquat q(rot[0], rot[1], rot[2], rot[3]);
    const double len = glm::length(q);
    if (!(len > 1e-9)) return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': zero rotation quaternion", where, p.name));
    p.position = glm::dvec3(pos[0], pos[1], pos[2]);
    p.orientation = q / len;
    r.bones.push_back(std::move(p));
  }
  return r;
}
}  // namespace

Result<std::vector<PoseRecord>> parse_poses(std::string_view text, const std::string& source) {
  std::vector<PoseRecord> records;
  std::istringstream in{std::string(text)};
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = fmt::format("{}:{}", source, n);
    auto r = parse_record(line, where);
    if (!r) return std::unexpected(r.error());
    if (!records.empty() && !(r->t > records.back().t))
      return fail(ErrorKind::invalid, fmt::format("{}: time {} does not increase (previous {})", where, r->t, records.back().t));
    records.push_back(std::move(*r));
  }
  if (records.empty()) return fail(ErrorKind::invalid, fmt::format("{}: no poses", source));
  return records;
}

Result<std::vector<PoseRecord>> load_poses(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot read poses", path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_poses(ss.str(), path.string());
}

}  // namespace osteon
