#pragma once
// Registration of the template onto a patient's bone meshes (CT or MRI segmentations: any
// units of metres or millimetres, the scanner's frame, 100 to 100k vertices, noise, holes, cut
// scans, STL triangle soups), then the template's regions carried onto the patient's vertices.
// Per patient mesh (one or several template parts registered together):
//   1. welding: unique positions (an STL repeats each about six times), normals, open edges;
//   2. units: metres or millimetres from the size against the part's (a factor of 1000 apart);
//   3. similarity: trimmed ICP (Umeyama's closed form) from several starts (principal axes in
//      every proper signed permutation; more starts, shifted along the part, for a partial
//      scan), the best kept; the other side's part is tried too, so a left femur named femur_r
//      is refused as such, and, when the fit is loose, the template's parts of like shape (a
//      humerus given as a femur);
//   4. non-rigid: optimal-step non-rigid ICP (Amberg, Romdhani, Vetter 2007): an affine
//      transform per template vertex, a stiffness term over the template's edges lowered step
//      by step, correspondences to the patient's nearest points (open edges, far points and
//      opposed normals rejected), plus a symmetric term (each patient point pulls the closest
//      point of the deformed surface, so vertices cannot slide along it), each step one sparse
//      Cholesky solve (Eigen); a coarse template part is subdivided once first;
//   5. local fit: a region that is a small part of its bone is placed again by an affine ICP
//      of its own patch of the template (local_fit.hpp);
//   6. transfer: each patient vertex takes the regions of the closest point of the deformed
//      template's surface (in a region when every corner of the triangle it leans on is), and
//      its part for the skin.
// A region whose template vertices mostly found no patient surface (a cut scan) is left out and
// reported. Memory is linear in the vertex counts.
#include <osteon/anatomy/manifest.hpp>
#include <osteon/registration/template.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace osteon::registration {

struct PatientInput {
  std::filesystem::path mesh;       // OBJ, PLY or STL (osteon::load_mesh)
  std::vector<std::string> parts;   // template parts it holds; empty: the file's stem
};

struct RegisterOptions {
  // A region is kept when at least this fraction of its template vertices found patient surface.
  double min_region_coverage = 0.6;
  // Refused as "does not resemble": the similarity's RMS residual over this fraction of the
  // part's RMS radius.
  double max_relative_rms = 0.06;
  // Refused as the other side: the other side's part fits with an RMS under this fraction of
  // the named part's.
  double other_side_ratio = 0.8;
  // Refused as another part: a part of like shape fits a whole scan with an RMS under this
  // fraction of the named part's.
  double other_part_ratio = 0.75;
  std::size_t coarse_points = 400;   // patient points of the multi-start stage
  std::size_t fine_points = 4000;    // patient points of the final similarity
  bool local_fit = true;             // small regions again from an affine fit of their own patch
  std::uint32_t seed = 1;            // subsampling (results are deterministic for a seed)
  // Meshes registered at once, each on its own thread (0: one per core). The cycle never runs
  // this: it is load time.
  unsigned threads = 0;
  // Progress lines for a long run; called from the workers, one call at a time.
  std::function<void(std::string_view)> progress;
};

struct RegionReport {
  std::string name;
  std::size_t vertices = 0;  // patient vertices (all indices, duplicates of an STL included)
  double coverage = 0.0;     // fraction of its template vertices that found patient surface
  bool kept = false;
};

struct PartReport {
  std::string mesh;                   // the patient file as given
  std::vector<std::string> parts;
  std::size_t vertices = 0;           // as stored
  std::size_t unique_vertices = 0;    // after welding
  std::string units;                  // "m" or "mm", decided from the size
  double scale = 1.0;                 // residual scale after the unit factor (patient / template)
  double similarity_rms = 0.0;        // after the similarity stage, patient units
  double relative_rms = 0.0;          // that over the placed part's RMS radius
  double rms = 0.0;                   // final: patient vertices to the deformed template, patient units
  double p95 = 0.0;
  double other_side_rms = -1.0;       // the other side's similarity RMS (-1: no other side)
  int starts = 0;                     // similarity starts tried
  int iterations = 0;                 // ICP + non-rigid iterations
  double seconds = 0.0;
  std::vector<RegionReport> regions;
  std::string verdict;                // "ok", or "partial: ..." naming the regions left out
};

struct Registration {
  Anatomy anatomy;                    // the patient's meshes, labelled (patient units)
  std::string units;                  // "m" or "mm"
  std::vector<std::pair<std::string, std::vector<std::pair<std::uint32_t, std::uint32_t>>>> skin;
  std::vector<PartReport> parts;
  struct LeftOut {
    std::string region;
    std::string reason;  // "not covered by the scan (FILE)" or "part P was not given"
  };
  std::vector<LeftOut> left_out;      // regions of the given parts that are not in `anatomy`
  double seconds = 0.0;
};

// Registers every input. Errors (ErrorKind::invalid, ::io, ::parse, ::geometry) name the patient
// file and why: unreadable or empty, a part the template lacks, a mesh that does not resemble
// its part (naming the part it looks like, or "the other side"), units that differ between the
// files.
[[nodiscard]] Result<Registration> register_patient(const Template& tmpl, const std::vector<PatientInput>& inputs,
                                                    const RegisterOptions& options = {});

// Writes `out` (an osteon-anatomy/1 manifest: mesh paths relative to its folder, "units", the
// regions as indices into the patient's own vertices, "skin" ranges per bone).
[[nodiscard]] Result<void> save_registration(const Registration& reg, const std::filesystem::path& out);

// The report as JSON ({"units", "seconds", "parts": [...]}) and as a readable table.
[[nodiscard]] std::string report_to_json(const Registration& reg);
[[nodiscard]] std::string report_summary(const Registration& reg);

}  // namespace osteon::registration
