#pragma once
// Robust mode: vertices that registration placed grossly wrong disagree with their mesh
// neighbours. A misplaced vertex makes all of its edges long, while a good vertex next to one
// has only one or two long edges: a vertex whose median incident edge length exceeds
// `threshold` times the median of its neighbours' medians is flagged. Its position is then
// repaired as the mean of its good neighbours, and detection repeats on the repaired mesh. Meshes whose
// vertices are not shared (STL) are welded by exact position for the adjacency only; the
// vertex indexing never changes.
#include <osteon/anatomy/mesh.hpp>

#include <cstdint>
#include <vector>

namespace osteon {

struct RepairOptions {
  double threshold = 1.5;  // in units of the neighbours' typical (median) edge length
  int passes = 3;          // detect + repair rounds
};

struct RepairResult {
  std::vector<glm::dvec3> positions;   // same indexing as mesh.vertices
  std::vector<std::uint8_t> flagged;   // 1 where a vertex was judged misplaced
  std::size_t flagged_count = 0;
  std::size_t unrepaired_count = 0;    // flagged but with no good neighbour: left as is
  bool has_connectivity = false;       // false: no triangles, nothing could be judged
};

[[nodiscard]] RepairResult repair_misregistered(const Mesh& mesh, const RepairOptions& options = {});

}  // namespace osteon
