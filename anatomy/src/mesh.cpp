#include <osteon/anatomy/mesh.hpp>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>

namespace osteon {
namespace {

std::string lower_extension(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool read_whole_file(const std::filesystem::path& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size < 0) return false;
  // 32-bit size_t (armhf): a file larger than the address space cannot be held.
  if (static_cast<std::uintmax_t>(size) > out.max_size()) return false;
  out.resize(static_cast<std::size_t>(size));
  in.seekg(0, std::ios::beg);
  in.read(out.data(), static_cast<std::streamsize>(out.size()));
  return static_cast<bool>(in) || in.eof();
}

// tinyobjloader silently reads a malformed coordinate as 0, and its number parser is not
// correctly rounded (0.30000000000000004 comes back as 0.3). A cheap pass over the 'v' lines
// alone (std::from_chars, correctly rounded) turns the first into an error with the line
// number and gives the exact doubles; tinyobjloader still parses everything else.
Result<void> read_obj_vertex_lines(const std::filesystem::path& path, std::string_view text,
                                   std::vector<glm::dvec3>& out) {
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    ++line_no;
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    std::size_t i = 0;
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i + 1 >= line.size() || line[i] != 'v' || (line[i + 1] != ' ' && line[i + 1] != '\t'))
      continue;
    i += 2;
    glm::dvec3 xyz(0.0);
    for (int k = 0; k < 3; ++k) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      const char* first = line.data() + i;
      const char* last = line.data() + line.size();
      double value = 0.0;
      auto [ptr, ec] = std::from_chars(first, last, value);
      if (ec != std::errc() || ptr == first ||
          (ptr != last && *ptr != ' ' && *ptr != '\t' && *ptr != '\r')) {
        return fail(ErrorKind::parse, fmt::format("{}:{}: malformed vertex coordinate {} in '{}'",
                                                  path.string(), line_no, k + 1,
                                                  std::string(line.substr(0, 80))));
      }
      if (!std::isfinite(value)) {
        return fail(ErrorKind::invalid, fmt::format("{}:{}: non-finite vertex coordinate (NaN/Inf)",
                                                    path.string(), line_no));
      }
      xyz[k] = value;
      i = static_cast<std::size_t>(ptr - line.data());
    }
    out.push_back(xyz);
  }
  return {};
}

Result<Mesh> load_obj(const std::filesystem::path& path) {
  std::string text;
  if (!read_whole_file(path, text))
    return fail(ErrorKind::io, fmt::format("{}: cannot read mesh file", path.string()));
  std::vector<glm::dvec3> exact;
  if (auto ok = read_obj_vertex_lines(path, text, exact); !ok) return std::unexpected(ok.error());

  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  config.mtl_search_path = "";  // materials are irrelevant; never read side files
  tinyobj::ObjReader reader;
  if (!reader.ParseFromString(text, "", config)) {
    std::string err = reader.Error();
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    return fail(ErrorKind::parse, fmt::format("{}: malformed OBJ: {}", path.string(), err));
  }
  const auto& attrib = reader.GetAttrib();
  Mesh mesh;
  const std::size_t nv = attrib.vertices.size() / 3;
  if (nv != exact.size()) {
    return fail(ErrorKind::parse, fmt::format("{}: malformed OBJ: {} vertex lines but the parser read {}",
                                              path.string(), exact.size(), nv));
  }
  mesh.vertices = std::move(exact);
  for (const auto& shape : reader.GetShapes()) {
    const auto& idx = shape.mesh.indices;
    std::size_t offset = 0;
    for (const auto fv : shape.mesh.num_face_vertices) {
      const std::size_t n = fv;
      if (offset + n > idx.size()) break;
      for (std::size_t k = 0; k < n; ++k) {
        const int vi = idx[offset + k].vertex_index;
        if (vi < 0 || static_cast<std::size_t>(vi) >= nv) {
          return fail(ErrorKind::invalid,
                      fmt::format("{}: face refers to vertex {} of {}", path.string(), vi + 1, nv));
        }
      }
      for (std::size_t k = 1; k + 1 < n; ++k) {
        mesh.triangles.push_back({static_cast<std::uint32_t>(idx[offset].vertex_index),
                                  static_cast<std::uint32_t>(idx[offset + k].vertex_index),
                                  static_cast<std::uint32_t>(idx[offset + k + 1].vertex_index)});
      }
      offset += n;
    }
  }
  return mesh;
}

// assimp 5.2's PLY reader loops forever on some malformed headers (found by the fuzzer:
// tests/fuzz/regressions/) and allocates whatever a header's element counts say. So the header
// is checked first: known keywords and types only, an end_header line, and element counts that
// the file's size can hold. The body itself is left to assimp.
Result<void> check_ply_header(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(65536, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const auto file_size = std::filesystem::file_size(path);
  auto bad = [&](std::size_t line, std::string_view what) {
    return fail(ErrorKind::parse, fmt::format("{}:{}: malformed PLY header: {}", path.string(), line, what));
  };
  auto type_size = [](std::string_view t) -> int {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
    if (t == "double" || t == "float64") return 8;
    return 0;
  };
  std::istringstream lines(head);
  std::string line;
  std::size_t n = 0;
  bool binary = false, ended = false;
  std::uint64_t min_body = 0, elem_count = 0, elem_bytes = 0;
  while (std::getline(lines, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // (assimp hangs on a header line with a control character in it, such as "end_header\v"
    // followed by the body: found by the fuzzer) Tabs are whitespace; nothing else below 0x20.
    for (const char ch : line)
      if (static_cast<unsigned char>(ch) < 0x20 && ch != '\t') return bad(n, "a control character in a header line");
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (n == 1) {
      if (kw != "ply") return bad(n, "the first line must be 'ply'");
      continue;
    }
    if (kw == "comment" || kw == "obj_info" || kw.empty()) continue;
    if (kw == "format") {
      std::string f, v;
      ls >> f >> v;
      if (f != "ascii" && f != "binary_little_endian" && f != "binary_big_endian") return bad(n, "unknown format");
      binary = f != "ascii";
    } else if (kw == "element") {
      min_body += elem_count * elem_bytes;
      std::string name;
      long long count = -1;
      // (a count that does not parse leaves the stream failed and count 0: refused, as assimp
      // hangs on such a line, found by the fuzzer)
      if (!(ls >> name >> count) || name.empty() || count < 0 || count > 0x7FFFFFFF)
        return bad(n, "element needs a name and a count");
      elem_count = static_cast<std::uint64_t>(count);
      elem_bytes = 0;
    } else if (kw == "property") {
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct, it, name;
        ls >> ct >> it >> name;
        if (type_size(ct) == 0 || type_size(it) == 0 || name.empty()) return bad(n, "unknown list property types");
        elem_bytes += binary ? static_cast<std::uint64_t>(type_size(ct)) : 2;
      } else {
        std::string name;
        ls >> name;
        if (type_size(t) == 0 || name.empty()) return bad(n, fmt::format("unknown property type '{}'", t));
        elem_bytes += binary ? static_cast<std::uint64_t>(type_size(t)) : 2;
      }
    } else if (kw == "end_header") {
      std::string rest;
      if (ls >> rest) return bad(n, "end_header must be alone on its line");
      ended = true;
      break;
    } else {
      return bad(n, fmt::format("unknown keyword '{}'", kw.substr(0, 40)));
    }
  }
  if (!ended) return bad(n, "no end_header line in the first 64 KiB");
  min_body += elem_count * elem_bytes;
  if (min_body > file_size)
    return fail(ErrorKind::parse, fmt::format("{}: PLY header declares more data ({} bytes at least) than the file "
                                              "holds ({} bytes): truncated?",
                                              path.string(), min_body, file_size));
  return {};
}

Result<Mesh> load_with_assimp(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return fail(ErrorKind::io, fmt::format("{}: cannot read mesh file", path.string()));
  if (lower_extension(path) == ".ply") {
    if (auto ok = check_ply_header(path); !ok) return std::unexpected(ok.error());
  }
  Assimp::Importer importer;
  // No post-processing flags: vertices stay exactly as stored, nothing is joined or sorted.
  const aiScene* scene = importer.ReadFile(path.string(), 0);
  if (scene == nullptr) {
    return fail(ErrorKind::parse,
                fmt::format("{}: malformed mesh: {}", path.string(), importer.GetErrorString()));
  }
  Mesh mesh;
  std::size_t nv = 0, nf = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    nv += scene->mMeshes[m]->mNumVertices;
    nf += scene->mMeshes[m]->mNumFaces;
  }
  mesh.vertices.reserve(nv);
  mesh.triangles.reserve(nf);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& v = am->mVertices[i];
      mesh.vertices.emplace_back(static_cast<double>(v.x), static_cast<double>(v.y),
                                 static_cast<double>(v.z));
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      for (unsigned k = 0; k < face.mNumIndices; ++k) {
        if (face.mIndices[k] >= am->mNumVertices) {
          return fail(ErrorKind::invalid, fmt::format("{}: face {} refers to vertex {} of {}",
                                                      path.string(), f, face.mIndices[k],
                                                      am->mNumVertices));
        }
      }
      for (unsigned k = 1; k + 1 < face.mNumIndices; ++k) {
        mesh.triangles.push_back(
            {base + face.mIndices[0], base + face.mIndices[k], base + face.mIndices[k + 1]});
      }
    }
  }
  return mesh;
}

}  // namespace

Result<Mesh> load_mesh(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".obj" && ext != ".ply" && ext != ".stl") {
    return fail(ErrorKind::invalid,
                fmt::format("{}: unsupported mesh format '{}' (expected .obj, .ply or .stl)", path.string(), ext));
  }
  std::error_code ec;
  // Refuse devices, FIFOs and folders up front: /dev/zero or a pipe named in a manifest must
  // not hang the loader.
  if (!std::filesystem::is_regular_file(path, ec))
    return fail(ErrorKind::io, fmt::format("{}: cannot read mesh file (missing, or not a regular file)", path.string()));
  Result<Mesh> mesh;
  if (ext == ".obj") {
    mesh = load_obj(path);
  } else if (ext == ".ply" || ext == ".stl") {
    mesh = load_with_assimp(path);
  } else {
    return fail(ErrorKind::invalid,
                fmt::format("{}: unsupported mesh format '{}' (expected .obj, .ply or .stl)",
                            path.string(), ext));
  }
  if (!mesh) return mesh;
  if (mesh->vertices.empty())
    return fail(ErrorKind::invalid, fmt::format("{}: mesh has no vertices", path.string()));
  for (std::size_t i = 0; i < mesh->vertices.size(); ++i) {
    const glm::dvec3& v = mesh->vertices[i];
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) {
      return fail(ErrorKind::invalid, fmt::format("{}: vertex {} has a non-finite coordinate (NaN/Inf)",
                                                  path.string(), i));
    }
  }
  return mesh;
}

namespace {

template <class T>
void put_le(std::string& out, T value) {
  static_assert(std::endian::native == std::endian::little, "PLY writer assumes little endian");
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

}  // namespace

Result<void> save_mesh(const Mesh& mesh, const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  std::string out;
  if (ext == ".obj") {
    out.reserve(mesh.vertices.size() * 64 + mesh.triangles.size() * 24);
    out += "# written by osteon\n";
    for (const auto& v : mesh.vertices) out += fmt::format("v {:.17g} {:.17g} {:.17g}\n", v.x, v.y, v.z);
    for (const auto& t : mesh.triangles) out += fmt::format("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
  } else if (ext == ".ply") {
    out += fmt::format(
        "ply\nformat binary_little_endian 1.0\ncomment written by osteon\nelement vertex {}\n"
        "property double x\nproperty double y\nproperty double z\nelement face {}\n"
        "property list uchar uint vertex_indices\nend_header\n",
        mesh.vertices.size(), mesh.triangles.size());
    for (const auto& v : mesh.vertices) {
      put_le(out, v.x);
      put_le(out, v.y);
      put_le(out, v.z);
    }
    for (const auto& t : mesh.triangles) {
      put_le(out, static_cast<std::uint8_t>(3));
      for (auto i : t) put_le(out, i);
    }
  } else if (ext == ".stl") {
    // Binary STL: one facet per triangle, corners copied (STL stores no shared vertices).
    out.append(80, '\0');
    put_le(out, static_cast<std::uint32_t>(mesh.triangles.size()));
    for (const auto& t : mesh.triangles) {
      const glm::dvec3 n = glm::cross(mesh.vertices[t[1]] - mesh.vertices[t[0]],
                                      mesh.vertices[t[2]] - mesh.vertices[t[0]]);
      const double len = glm::length(n);
      const glm::dvec3 u = len > 0.0 ? n / len : glm::dvec3(0.0);
      for (int k = 0; k < 3; ++k) put_le(out, static_cast<float>(u[k]));
      for (auto i : t)
        for (int k = 0; k < 3; ++k) put_le(out, static_cast<float>(mesh.vertices[i][k]));
      put_le(out, static_cast<std::uint16_t>(0));
    }
  } else {
    return fail(ErrorKind::invalid, fmt::format("{}: unsupported mesh format '{}'", path.string(), ext));
  }
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return fail(ErrorKind::io, fmt::format("{}: cannot open for writing", path.string()));
  f.write(out.data(), static_cast<std::streamsize>(out.size()));
  if (!f) return fail(ErrorKind::io, fmt::format("{}: write failed", path.string()));
  return {};
}

}  // namespace osteon
