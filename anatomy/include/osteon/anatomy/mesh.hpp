#pragma once
// Triangle meshes as stored in a file: vertices in file order, never merged or reordered.
#include <osteon/anatomy/error.hpp>
#include <osteon/rt_core/glm_config.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace osteon {

struct Mesh {
  std::vector<glm::dvec3> vertices;                  // file order; units of the file
  std::vector<std::array<std::uint32_t, 3>> triangles;  // indices into vertices (polygons fanned)
};

// Reads a Wavefront OBJ (tinyobjloader, double precision), PLY ascii/binary or STL
// ascii/binary (assimp, no post-processing) by extension (case-insensitive).
// Vertices come exactly as stored; for STL, facet f's corners are vertices 3f, 3f+1, 3f+2.
// Non-finite coordinates are refused with the file and the vertex index.
// Note: assimp stores coordinates as float, so PLY doubles are rounded to float precision.
[[nodiscard]] Result<Mesh> load_mesh(const std::filesystem::path& path);

// Writes an ascii OBJ (17 significant digits) or a binary little-endian PLY, by extension.
[[nodiscard]] Result<void> save_mesh(const Mesh& mesh, const std::filesystem::path& path);

}  // namespace osteon
