#include <osteon/registration/register.hpp>

#include "local_fit.hpp"
#include "nonrigid.hpp"
#include "similarity.hpp"
#include "surface.hpp"
#include "transfer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <system_error>
#include <thread>

namespace osteon::registration {

using namespace detail;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr std::size_t kSubdivideBelow = 700;  // template vertices
constexpr double kShapeTolerance = 0.12;
constexpr double kQuestionAbove = 0.015;
constexpr std::size_t kMaxPieces = 64;        // parts of one mesh: placed piece by piece up to this many pieces
constexpr int kPartRounds = 8;               // parts of one mesh: assignment and fit rounds
constexpr double kPatchFraction = 0.6;        // local fit: the patch's radius over the part's principal spread
constexpr double kMaxPatchShare = 0.6;        // local fit only for a region whose patch is at most this share      // relative similarity residual above which other parts are tried      // parts compared with a scan: principal spread ratios this close

// The template parts one patient mesh holds, as one surface.
struct Group {
  std::vector<const TemplatePart*> parts;
  Points vertices;                                   // template units and frame
  Triangles triangles;                               // over `vertices`
  std::vector<std::uint32_t> triangle_part;          // index into `parts`
  std::vector<std::vector<std::uint16_t>> vertex_regions;  // region ids of each vertex, ascending
  std::vector<std::string> region_names;             // id -> template region
  std::vector<std::vector<std::uint32_t>> region_vertices;  // id -> local vertices
  std::size_t coarse_vertex_count = 0;               // before the subdivision (the template's own)
  std::size_t coarse_triangle_count = 0;
  Samples samples;
  std::unique_ptr<PointIndex> index;                 // over samples.points
  Principal principal;
  double rms_radius = 0.0;                           // template units
  double length = 0.0;                               // sqrt of the largest principal variance
};

std::unique_ptr<Group> make_group(const Template& tmpl, const std::vector<const TemplatePart*>& parts, std::uint32_t seed) {
  auto g = std::make_unique<Group>();
  g->parts = parts;
  const auto& A = tmpl.anatomy;
  std::map<std::uint32_t, std::uint32_t> local;  // template vertex -> local
  for (std::size_t pi = 0; pi < parts.size(); ++pi) {
    const auto& p = *parts[pi];
    for (std::uint32_t v = 0; v < p.vertex_count; ++v) {
      local.emplace(p.first_vertex + v, static_cast<std::uint32_t>(g->vertices.size()));
      g->vertices.push_back(to_eigen(A.mesh.vertices[p.first_vertex + v]));
    }
    for (auto ti : p.triangles) {
      const auto& t = A.mesh.triangles[ti];
      g->triangles.push_back({local.at(t[0]), local.at(t[1]), local.at(t[2])});
      g->triangle_part.push_back(static_cast<std::uint32_t>(pi));
    }
  }
  g->vertex_regions.resize(g->vertices.size());
  for (const auto& [name, idx] : A.regions) {
    std::vector<std::uint32_t> mine;
    for (auto v : idx)
      if (auto it = local.find(v); it != local.end()) mine.push_back(it->second);
    if (mine.empty()) continue;
    const auto id = static_cast<std::uint16_t>(g->region_names.size());
    g->region_names.push_back(name);
    for (auto v : mine) g->vertex_regions[v].push_back(id);
    g->region_vertices.push_back(std::move(mine));
  }
  g->coarse_vertex_count = g->vertices.size();
  g->coarse_triangle_count = g->triangles.size();
  // A coarse part is subdivided once, so that its flat facets can follow a smooth scan; a
  // finer one (a scapula, the rib cage) is fine enough as it is, and costs more to solve.
  if (g->vertices.size() < kSubdivideBelow) subdivide(g->vertices, g->triangles, g->vertex_regions, g->triangle_part);
  for (std::size_t v = g->coarse_vertex_count; v < g->vertices.size(); ++v)
    for (auto r : g->vertex_regions[v]) g->region_vertices[r].push_back(static_cast<std::uint32_t>(v));
  g->samples = sample_surface(g->vertices, g->triangles, 4000, seed);
  g->index = std::make_unique<PointIndex>(g->samples.points);
  g->principal = principal_axes(g->samples.points);
  g->rms_radius = std::sqrt(std::max(g->principal.variances.sum(), 0.0));
  g->length = std::sqrt(std::max(g->principal.variances(0), 0.0));
  return g;
}

std::string joined(const std::vector<std::string>& v, std::string_view sep = ",") {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : std::string(sep)) + x;
  return s;
}

struct Fit {
  MultiStartResult ms;
  double relative = 0.0;  // rms over the placed template's RMS radius
};

double coverage_of(const Group& g, const Similarity& T, const PointIndex& patient_index, double tol) {
  std::size_t near = 0, count = 0;
  for (std::size_t i = 0; i < g.samples.points.size(); i += 4, ++count) {
    const auto hit = patient_index.nearest(T.apply(g.samples.points[i]));
    if (hit.squared_distance <= tol * tol) ++near;
  }
  return count > 0 ? static_cast<double>(near) / static_cast<double>(count) : 0.0;
}

Fit fit_group(const Group& g, const Points& coarse, const Points& fine, const Principal& patient_pc,
              const PointIndex& patient_index, bool allow_extended, bool* extended_used) {
  IcpTarget target{&g.samples.points, g.index.get(), 0.5, 2.0, 0.9};
  Fit f;
  f.ms = multi_start(target, coarse, fine, starts(g.principal, patient_pc, 1.0, false));
  const double tol = 3.0 * f.ms.best.rms + 0.02 * g.length * f.ms.best.T.s;
  if (extended_used) *extended_used = false;
  if (allow_extended && coverage_of(g, f.ms.best.T, patient_index, tol) < 0.85) {
    // Part of the bone only (or a bad start): shifted and turned starts too.
    auto more = multi_start(target, coarse, fine, starts(g.principal, patient_pc, 1.0, true));
    more.starts += f.ms.starts;
    more.iterations += f.ms.iterations;
    if (more.best.rms < f.ms.best.rms) {
      f.ms = more;
    } else {
      f.ms.starts = more.starts;
      f.ms.iterations = more.iterations;
    }
    if (extended_used) *extended_used = true;
  }
  f.relative = f.ms.best.rms / std::max(g.rms_radius * f.ms.best.T.s, 1e-300);
  return f;
}

// A quick similarity fit on the coarse points only (for comparing a scan with other parts).
double quick_rms(const Group& g, const Points& coarse, const Principal& patient_pc) {
  IcpTarget target{&g.samples.points, g.index.get(), 0.5, 2.0, 0.9};
  std::vector<IcpResult> tried;
  for (const auto& s : starts(g.principal, patient_pc, 1.0, false)) tried.push_back(icp_similarity(target, coarse, s, 8));
  std::sort(tried.begin(), tried.end(), [](const IcpResult& a, const IcpResult& b) { return a.rms < b.rms; });
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < std::min<std::size_t>(2, tried.size()); ++i)
    best = std::min(best, icp_similarity(target, coarse, tried[i].T, 30).rms);
  return best;
}

// How elongated and how flat: the second and third principal spreads over the first.
Eigen::Vector2d shape_of(const Principal& p) {
  const double v0 = std::max(p.variances(0), 1e-300);
  return {std::sqrt(std::max(p.variances(1), 0.0) / v0), std::sqrt(std::max(p.variances(2), 0.0) / v0)};
}

// A scan in the template's units: metres or millimetres decided from its size against the
// group's (a factor of 1000 apart, far more than people differ), its points scaled, indexed,
// subsampled for the similarity.
struct Scan {
  bool mm = false;
  double u = 1.0;  // patient units per template unit
  Points P;
  std::unique_ptr<PointIndex> index;
  Points coarse, fine;
  Principal pc;
};

Scan scan_in_template_units(const Surface& surface, const Group& g, const Template& tmpl, const RegisterOptions& opt) {
  Scan sc;
  const Principal raw = principal_axes(surface.points);
  const double ratio = std::sqrt(std::max(raw.variances(0), 0.0)) / std::max(g.length * tmpl.metres_per_unit, 1e-300);
  sc.mm = ratio > std::sqrt(1000.0);
  sc.u = (sc.mm ? 1000.0 : 1.0) * tmpl.metres_per_unit;
  sc.P.resize(surface.points.size());
  for (std::size_t i = 0; i < sc.P.size(); ++i) sc.P[i] = surface.points[i] / sc.u;
  sc.index = std::make_unique<PointIndex>(sc.P);
  for (auto i : subsample(sc.P.size(), opt.coarse_points, opt.seed)) sc.coarse.push_back(sc.P[i]);
  for (auto i : subsample(sc.P.size(), opt.fine_points, opt.seed + 1)) sc.fine.push_back(sc.P[i]);
  sc.pc = principal_axes(sc.P);
  return sc;
}

struct Input {
  std::string file;
  std::vector<std::string> part_names;
  Mesh mesh;
  Surface surface;
  std::size_t origin = 0;                  // the input (file) it comes from
  std::vector<std::uint32_t> to_original;  // a piece of it: vertex -> the file's vertex (empty: all of it)
};

// A mesh holding several parts as separate pieces (connected components: a segmentation exports
// one shell per bone) is split into one mesh per part, so that each part is registered exactly
// as a file of its own would be. Which piece is which part comes from the parts' arrangement (a
// similarity of them all together). Empty when the pieces do not give every part its own (one
// shell for two parts): then the parts are registered together.
std::vector<Input> split_by_pieces(const Template& tmpl, const Input& x, const RegisterOptions& opt) {
  std::vector<Input> out;
  const auto comp = components(x.surface.points.size(), x.surface.triangles);
  std::size_t ncomp = 0;
  for (auto c : comp) ncomp = std::max<std::size_t>(ncomp, c + 1);
  if (ncomp < x.part_names.size() || ncomp > kMaxPieces) return out;
  // The parts placed together first (their arrangement says which piece is which: lumbar levels
  // differ by size and shape only, and a similarity of one piece has its own scale), then each
  // piece goes to the part most of its points are nearest to.
  std::vector<const TemplatePart*> parts;
  for (const auto& name : x.part_names) parts.push_back(tmpl.find(name));
  const auto group = make_group(tmpl, parts, opt.seed);
  const Group& g = *group;
  const Scan sc = scan_in_template_units(x.surface, g, tmpl, opt);
  const Points& P = sc.P;
  const Fit fit = fit_group(g, sc.coarse, sc.fine, sc.pc, *sc.index, true, nullptr);
  if (!(fit.relative <= opt.max_relative_rms)) return out;  // no arrangement to trust: together
  const Similarity& T = fit.ms.best.T;
  std::vector<std::vector<std::size_t>> votes(ncomp, std::vector<std::size_t>(parts.size(), 0));
  std::vector<std::size_t> size(ncomp, 0);
  for (std::size_t i = 0; i < P.size(); ++i) {
    const auto hit = g.index->nearest(T.inverse(P[i]));
    ++votes[comp[i]][g.triangle_part[g.samples.triangle[hit.index]]];
    ++size[comp[i]];
  }
  std::vector<std::uint32_t> owner(ncomp, 0xFFFFFFFFu);
  std::vector<std::size_t> owned(x.part_names.size(), 0);
  for (std::size_t c = 0; c < ncomp; ++c) {
    if (size[c] < 50) continue;  // a speck: no part's
    const auto bk = static_cast<std::size_t>(std::max_element(votes[c].begin(), votes[c].end()) - votes[c].begin());
    owner[c] = static_cast<std::uint32_t>(bk);
    owned[bk] += size[c];
  }
  if (std::any_of(owned.begin(), owned.end(), [](std::size_t n) { return n == 0; })) return out;
  for (std::size_t k = 0; k < x.part_names.size(); ++k) {
    Input sub;
    sub.file = x.file;
    sub.part_names = {x.part_names[k]};
    sub.origin = x.origin;
    std::vector<std::uint32_t> local(x.mesh.vertices.size(), 0xFFFFFFFFu);
    for (std::size_t j = 0; j < x.mesh.vertices.size(); ++j) {
      if (owner[comp[x.surface.unique_of[j]]] != k) continue;
      local[j] = static_cast<std::uint32_t>(sub.mesh.vertices.size());
      sub.mesh.vertices.push_back(x.mesh.vertices[j]);
      sub.to_original.push_back(static_cast<std::uint32_t>(j));
    }
    for (const auto& t : x.mesh.triangles)
      if (local[t[0]] != 0xFFFFFFFFu && local[t[1]] != 0xFFFFFFFFu && local[t[2]] != 0xFFFFFFFFu)
        sub.mesh.triangles.push_back({local[t[0]], local[t[1]], local[t[2]]});
    sub.surface = weld(sub.mesh);
    out.push_back(std::move(sub));
  }
  return out;
}

// One patient mesh registered: its report and, per unique position, its regions and part.
struct Registered {
  PartReport rep;
  std::vector<std::string> region_names;                  // of its group
  std::vector<std::vector<std::uint16_t>> point_regions;  // per unique position: kept regions
  std::vector<std::string> point_bone;                    // per unique position
  std::vector<std::string> left_out;
};

Result<Registered> register_one(const Template& tmpl, const Input& x, const RegisterOptions& opt,
                                const std::function<void(const std::string&)>& say) {
const auto t0 = Clock::now();
  PartReport rep;
  rep.mesh = x.file;
  rep.parts = x.part_names;
  rep.vertices = x.mesh.vertices.size();
  rep.unique_vertices = x.surface.points.size();
  say(fmt::format("{} ({}): {} vertices, {} unique", x.file, joined(x.part_names), rep.vertices, rep.unique_vertices));
  std::vector<const TemplatePart*> parts;
  for (const auto& p : x.part_names) parts.push_back(tmpl.find(p));
  const auto group = make_group(tmpl, parts, opt.seed);
  const Group& g = *group;

  // Units: a factor of 1000 between metres and millimetres dwarfs people's differences.
  const Scan sc = scan_in_template_units(x.surface, g, tmpl, opt);
  rep.units = sc.mm ? "mm" : "m";
  const double u = sc.u;
  const Points& P = sc.P;
  const PointIndex& pindex = *sc.index;
  const Points& coarse = sc.coarse;
  const Points& fine = sc.fine;
  const Principal& pc = sc.pc;

  // Similarity from several starts.
  bool extended = false;
  say(fmt::format("{}: similarity", x.file));
  const Fit fit = fit_group(g, coarse, fine, pc, pindex, true, &extended);
  const Similarity& T = fit.ms.best.T;
  rep.starts = fit.ms.starts;
  rep.iterations = fit.ms.iterations;
  rep.scale = T.s;
  rep.similarity_rms = fit.ms.best.rms * u;
  rep.relative_rms = fit.relative;
  say(fmt::format("{}: similarity: {} starts{}, scale {:.4f}, residual {:.3g} {} ({:.2f} % of the part's size)", x.file,
                  rep.starts, extended ? " (partial scan: shifted starts too)" : "", T.s, rep.similarity_rms,
                  rep.units, 100.0 * fit.relative));
  if (!(fit.relative <= opt.max_relative_rms)) {  // (NaN included)
    // Name what it does look like.
    std::string best_name;
    double best_rel = fit.relative;
    for (const auto& other : tmpl.parts) {
      if (std::find(parts.begin(), parts.end(), &other) != parts.end()) continue;
      const auto og = make_group(tmpl, {&other}, opt.seed);
      const Fit of = fit_group(*og, coarse, fine, pc, pindex, false, nullptr);
      if (of.relative < best_rel) {
        best_rel = of.relative;
        best_name = other.name;
      }
    }
    const std::string looks = best_name.empty() || best_rel > opt.max_relative_rms
                                  ? std::string("nothing in the template fits it better")
                                  : fmt::format("it looks like {} ({:.1f} %)", best_name, 100.0 * best_rel);
    return fail(ErrorKind::geometry,
                fmt::format("{}: does not resemble {}: after the best similarity its surface is {:.1f} % of the "
                            "part's size away (at most {:.1f} % is accepted); {}",
                            x.file, joined(x.part_names, "+"), 100.0 * fit.relative, 100.0 * opt.max_relative_rms,
                            looks));
  }
  // A scan that another part of like shape fits clearly better is not the named part (a
  // humerus given as a femur, a femur named tibia_r). A partial scan's shape is not its
  // part's, so it rarely finds a part of like shape to compare with. A scan that fits its part
  // as closely as a correct long bone does (measured: 1.0-1.5 % under the warps of the tests)
  // is not questioned, which keeps a whole patient's cost down.
  if (fit.relative > kQuestionAbove) {
    const Eigen::Vector2d ps = shape_of(pc);
    double named_quick = -1.0;
    for (const auto& other : tmpl.parts) {
      if (std::find(parts.begin(), parts.end(), &other) != parts.end()) continue;
      bool same_bone_other_side = false;
      for (const auto* p : parts) same_bone_other_side |= tmpl.other_side(p->name) == &other;
      if (same_bone_other_side) continue;  // the other-side check below
      Points ov;
      for (std::uint32_t v = 0; v < other.vertex_count; ++v)
        ov.push_back(to_eigen(tmpl.anatomy.mesh.vertices[other.first_vertex + v]));
      if ((shape_of(principal_axes(ov)) - ps).norm() > kShapeTolerance) continue;
      if (named_quick < 0.0) named_quick = std::min(quick_rms(g, coarse, pc), fit.ms.best.rms);
      const auto og = make_group(tmpl, {&other}, opt.seed);
      const double r = quick_rms(*og, coarse, pc);
      if (r < opt.other_part_ratio * named_quick)
        return fail(ErrorKind::geometry,
                    fmt::format("{}: does not resemble {}: it looks like {} (similarity residual {:.3g} {} against "
                                "{:.3g} {} for {})",
                                x.file, joined(x.part_names, "+"), other.name, r * u, rep.units, named_quick * u,
                                rep.units, joined(x.part_names, "+")));
    }
  }
  // The other side.
  std::vector<const TemplatePart*> others;
  for (const auto* p : parts)
    if (const auto* o = tmpl.other_side(p->name); o != nullptr && std::find(parts.begin(), parts.end(), o) == parts.end())
      others.push_back(o);
  if (!others.empty() && others.size() == parts.size()) {
    say(fmt::format("{}: the other side", x.file));
    const auto og = make_group(tmpl, others, opt.seed);
    const Fit of = fit_group(*og, coarse, fine, pc, pindex, extended, nullptr);
    rep.other_side_rms = of.ms.best.rms * u;
    say(fmt::format("{}: the other side fits with {:.3g} {} ({:.2f} %)", x.file, rep.other_side_rms, rep.units,
                    100.0 * of.relative));
    rep.starts += of.ms.starts;
    rep.iterations += of.ms.iterations;
    if (of.ms.best.rms < opt.other_side_ratio * fit.ms.best.rms) {
      std::vector<std::string> names;
      for (const auto* o : others) names.push_back(o->name);
      return fail(ErrorKind::geometry,
                  fmt::format("{}: looks like the other side: {} fits it with a residual of {:.3g} {} against "
                              "{:.3g} {} for {}",
                              x.file, joined(names, "+"), of.ms.best.rms * u, rep.units, rep.similarity_rms,
                              rep.units, joined(x.part_names, "+")));
    }
  }

  // Non-rigid.
  say(fmt::format("{}: non-rigid", x.file));
  Points placed(g.vertices.size());
  for (std::size_t i = 0; i < placed.size(); ++i) placed[i] = T.apply(g.vertices[i]);
  // Several parts in one mesh (a pelvis of three, a knee of two) were placed as one; each part
  // of a person sits a little differently against the others, so each is refined by its own
  // similarity, from the patient points nearest to it.
  std::vector<std::uint32_t> vertex_part(g.vertices.size(), 0);
  for (std::size_t ti = 0; ti < g.triangles.size(); ++ti)
    for (auto v : g.triangles[ti]) vertex_part[v] = g.triangle_part[ti];
  std::vector<double> part_length(parts.size(), g.length);
  if (parts.size() > 1) {
    // Alternate: each patient point to the part whose placed surface is nearest, each part's
    // similarity from its points.
    std::vector<Points> samples(parts.size());
    for (std::size_t i = 0; i < g.samples.points.size(); ++i)
      samples[g.triangle_part[g.samples.triangle[i]]].push_back(g.samples.points[i]);
    std::vector<std::unique_ptr<PointIndex>> sindex(parts.size());
    std::vector<Similarity> Tk(parts.size(), T);
    for (std::size_t k = 0; k < parts.size(); ++k) {
      if (samples[k].size() < 16) continue;
      sindex[k] = std::make_unique<PointIndex>(samples[k]);
      part_length[k] = std::sqrt(std::max(principal_axes(samples[k]).variances(0), 0.0));
    }
    for (int round = 0; round < kPartRounds; ++round) {
      std::vector<Points> mine(parts.size());
      for (const auto& p : fine) {
        double best = std::numeric_limits<double>::infinity();
        std::size_t bk = 0;
        for (std::size_t k = 0; k < parts.size(); ++k) {
          if (!sindex[k]) continue;
          const double d = sindex[k]->nearest(Tk[k].inverse(p)).squared_distance * Tk[k].s * Tk[k].s;
          if (d < best) {
            best = d;
            bk = k;
          }
        }
        mine[bk].push_back(p);
      }
      for (std::size_t k = 0; k < parts.size(); ++k) {
        if (!sindex[k] || mine[k].size() < 16) continue;
        const IcpTarget target{&samples[k], sindex[k].get(), 0.8 * T.s, 1.25 * T.s, 0.9};
        const IcpResult own = icp_similarity(target, mine[k], Tk[k], 30);
        rep.iterations += own.iterations;
        Tk[k] = own.T;
        if (round == kPartRounds - 1)
          say(fmt::format("{}: {} on its own: scale {:.4f}, residual {:.3g} {} ({} points)", x.file, parts[k]->name,
                          own.T.s, own.rms * u, rep.units, mine[k].size()));
      }
    }
    for (std::size_t v = 0; v < placed.size(); ++v) placed[v] = Tk[vertex_part[v]].apply(g.vertices[v]);
  }

  Points normals = x.surface.normals;
  NonrigidTarget nt;
  nt.points = &P;
  nt.normals = &normals;
  nt.boundary = &x.surface.boundary;
  nt.index = &pindex;
  nt.flip_normals = normals_opposed(placed, g.triangles, nt);
  nt.pulling = subsample(P.size(), opt.fine_points, opt.seed + 2);
  NonrigidOptions nopt;
  const NonrigidResult nr = nonrigid_icp(placed, g.triangles, nt, nopt);
  rep.iterations += nr.iterations;

  // Transfer.
  TransferSource ts{&nr.deformed, &g.triangles, &g.triangle_part, &g.vertex_regions, g.region_names.size()};
  const double max_dist = 0.05 * g.rms_radius * T.s;
  TransferResult tr = transfer_labels(ts, P, max_dist);
  // A region that is a small part of its bone again from its own patch, fitted as one affine
  // piece (local_fit.hpp).
  if (opt.local_fit) {
    const LocalTarget lt{&P, &x.surface.boundary, &pindex};
    std::vector<std::uint32_t> near;
    Points subset;
    for (std::size_t r = 0; r < g.region_names.size(); ++r) {
      const auto& rv = g.region_vertices[r];
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      for (auto v : rv) b += placed[v];
      b /= static_cast<double>(rv.size());
      double extent = 0.0;
      for (auto v : rv) extent = std::max(extent, (placed[v] - b).norm());
      // The patch stays on the parts the region lies on (a knee's femur, not its tibia).
      std::vector<std::uint8_t> own_part(parts.size(), 0);
      double length = 0.0;
      for (auto v : rv) {
        own_part[vertex_part[v]] = 1;
        length = std::max(length, part_length[vertex_part[v]]);
      }
      const double rho = std::max(kPatchFraction * length * T.s, 1.5 * extent);
      std::vector<std::uint32_t> patch;
      std::vector<std::uint8_t> in_patch(placed.size(), 0);
      std::size_t own_vertices = 0;
      for (std::uint32_t v = 0; v < placed.size(); ++v) {
        if (own_part[vertex_part[v]] == 0) continue;
        ++own_vertices;
        if ((placed[v] - b).norm() <= rho) {
          patch.push_back(v);
          in_patch[v] = 1;
        }
      }
      if (static_cast<double>(patch.size()) > kMaxPatchShare * static_cast<double>(own_vertices)) continue;
      const auto fit_or = fit_patch_affine(placed, patch, lt, max_dist);
      if (!fit_or) continue;  // too little scan around it: the non-rigid labels stand
      const Points& fitted = *fit_or;
      Triangles tris;
      std::vector<std::uint32_t> tri_part;
      for (std::size_t ti = 0; ti < g.triangles.size(); ++ti) {
        const auto& t = g.triangles[ti];
        if (in_patch[t[0]] && in_patch[t[1]] && in_patch[t[2]]) {
          tris.push_back(t);
          tri_part.push_back(g.triangle_part[ti]);
        }
      }
      Eigen::Vector3d fb = Eigen::Vector3d::Zero();
      for (auto v : rv) fb += fitted[v];
      fb /= static_cast<double>(rv.size());
      pindex.within(fb, extent * 1.2 + max_dist, near);
      // Only the points of the region's own parts (a femoral condyle lies a few mm above the
      // tibial plateau).
      std::erase_if(near, [&](std::uint32_t i) { return own_part[tr.point_part[i]] == 0; });
      std::sort(near.begin(), near.end());
      subset.clear();
      for (auto i : near) subset.push_back(P[i]);
      const TransferSource rs{&fitted, &tris, &tri_part, &g.vertex_regions, g.region_names.size()};
      const TransferResult sub = transfer_labels(rs, subset, max_dist);
      auto& dst = tr.region_points[r];
      dst.clear();
      for (auto k : sub.region_points[r]) dst.push_back(near[k]);
    }
  }
  {
    std::vector<double> d;
    d.reserve(tr.distance.size());
    for (double v : tr.distance)
      if (std::isfinite(v)) d.push_back(v * u);
    double sum = 0.0;
    for (double v : d) sum += v * v;
    rep.rms = d.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(d.size()));
    if (!d.empty()) {
      const auto k = static_cast<std::size_t>(0.95 * static_cast<double>(d.size() - 1));
      std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
      rep.p95 = d[k];
    }
  }
  // Regions: coverage from the template side, vertices from the patient side.
  std::vector<std::vector<std::uint16_t>> point_regions(P.size());
  std::vector<std::string> left_out;
  for (std::size_t r = 0; r < g.region_names.size(); ++r) {
    RegionReport rr;
    rr.name = g.region_names[r];
    std::size_t matched = 0;
    for (auto v : g.region_vertices[r]) matched += nr.matched[v];
    rr.coverage = static_cast<double>(matched) / static_cast<double>(g.region_vertices[r].size());
    rr.kept = rr.coverage >= opt.min_region_coverage && !tr.region_points[r].empty();
    if (rr.kept) {
      for (auto p : tr.region_points[r]) point_regions[p].push_back(static_cast<std::uint16_t>(r));
    } else {
      left_out.push_back(rr.name);
    }
    rep.regions.push_back(std::move(rr));
  }
  rep.verdict = left_out.empty() ? "ok" : "partial: left out " + joined(left_out, ", ");
  rep.seconds = seconds_since(t0);
  say(fmt::format("{}: {} in {:.2f} s (residual {:.3g} {} RMS)", x.file, rep.verdict, rep.seconds, rep.rms, rep.units));
  Registered out;
  out.region_names = g.region_names;
  out.point_regions = std::move(point_regions);
  out.point_bone.resize(P.size());
  for (std::size_t i = 0; i < P.size(); ++i) out.point_bone[i] = g.parts[tr.point_part[i]]->bone;
  out.left_out = std::move(left_out);
  out.rep = std::move(rep);
  return out;
}

}  // namespace

Result<Registration> register_patient(const Template& tmpl, const std::vector<PatientInput>& inputs,
                                      const RegisterOptions& options) {
  const auto t_all = Clock::now();
  auto say = [&](const std::string& s) {
    if (options.progress) options.progress(s);
  };
  if (inputs.empty()) return fail(ErrorKind::invalid, "register: no patient meshes given");
  RegisterOptions opt = options;
  opt.coarse_points = std::max<std::size_t>(opt.coarse_points, 50);
  opt.fine_points = std::max<std::size_t>(opt.fine_points, 200);
  // Read and check every input before any work.
  std::vector<Input> in;
  std::set<std::string> claimed;
  for (const auto& pi : inputs) {
    Input x;
    x.file = pi.mesh.string();
    x.part_names = pi.parts.empty() ? std::vector<std::string>{pi.mesh.stem().string()} : pi.parts;
    for (const auto& p : x.part_names) {
      if (tmpl.find(p) == nullptr)
        return fail(ErrorKind::invalid, fmt::format("{}: part '{}' is not in the template {} (its parts: {})", x.file, p,
                                                    tmpl.anatomy.source, tmpl.part_names()));
      if (!claimed.insert(p).second)
        return fail(ErrorKind::invalid, fmt::format("{}: part '{}' is given twice", x.file, p));
    }
    auto mesh = load_mesh(pi.mesh);
    if (!mesh) return std::unexpected(mesh.error());
    if (mesh->vertices.empty()) return fail(ErrorKind::invalid, fmt::format("{}: the mesh has no vertices", x.file));
    x.mesh = std::move(*mesh);
    x.surface = weld(x.mesh);
    if (x.surface.points.size() < 10)
      return fail(ErrorKind::invalid, fmt::format("{}: only {} distinct vertices: not a bone surface", x.file,
                                                  x.surface.points.size()));
    if (x.surface.triangles.empty())
      return fail(ErrorKind::invalid, fmt::format("{}: no triangles (a point cloud): a surface mesh is needed", x.file));
    {
      const Principal pc = principal_axes(x.surface.points);
      if (!pc.variances.allFinite() || !(pc.variances(1) > 1e-12 * pc.variances(0)))  // (relative: rounding)
        return fail(ErrorKind::invalid,
                    fmt::format("{}: its vertices span no surface (collinear, or coordinates too large)", x.file));
    }
    x.origin = in.size();
    in.push_back(std::move(x));
  }
  // What is registered: every file, or its pieces, one per part.
  std::deque<Input> pieces;  // (a deque: the pointers in `work` stay valid)
  std::vector<const Input*> work;
  for (const auto& x : in) {
    if (x.part_names.size() > 1) {
      std::vector<Input> split;
      try {
        split = split_by_pieces(tmpl, x, opt);
      } catch (const std::exception& e) {
        return fail(ErrorKind::internal, fmt::format("{}: registration failed: {}", x.file, e.what()));
      }
      if (!split.empty()) {
        say(fmt::format("{}: {} parts in separate pieces: each registered on its own", x.file, split.size()));
        for (auto& p : split) work.push_back(&pieces.emplace_back(std::move(p)));
        continue;
      }
    }
    work.push_back(&x);
  }

  // Every input on a worker (at most opt.threads, one per core by default), in input order.
  std::vector<std::optional<Result<Registered>>> done(work.size());
  {
    std::mutex say_mutex;
    const std::function<void(const std::string&)> say_locked = [&](const std::string& m) {
      const std::lock_guard<std::mutex> lock(say_mutex);
      say(m);
    };
    std::atomic<std::size_t> next{0};
    auto worker = [&] {
      for (std::size_t i = next++; i < work.size(); i = next++) {
        try {
          done[i] = register_one(tmpl, *work[i], opt, say_locked);
        } catch (const std::exception& e) {  // allocation, mostly: an error, not a crash
          done[i] = fail(ErrorKind::internal, fmt::format("{}: registration failed: {}", work[i]->file, e.what()));
        }
      }
    };
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    const auto n = static_cast<unsigned>(std::min<std::size_t>(opt.threads > 0 ? opt.threads : hw, work.size()));
    std::vector<std::thread> pool;
    for (unsigned k = 1; k < n; ++k) {
      try {
        pool.emplace_back(worker);
      } catch (const std::system_error&) {  // no more threads: those started do the work
        break;
      }
    }
    worker();
    for (auto& t : pool) t.join();
  }
  for (auto& d : done)
    if (!d->has_value()) return std::unexpected(d->error());

  Registration reg;
  std::uint32_t offset = 0;
  std::map<std::string, std::vector<std::uint32_t>> regions;  // output, global patient indices
  std::map<std::string, std::vector<std::pair<std::uint32_t, std::uint32_t>>> skin;
  std::map<std::string, std::string> dropped;                  // region -> the file that did not keep it
  std::set<std::string> seen;                                  // regions of the given parts
  for (std::size_t wi = 0; wi < work.size(); ++wi) {  // units: one patient, one unit
    const PartReport& rep = (*done[wi])->rep;
    if (wi == 0) {
      reg.units = rep.units;
    } else if (rep.units != reg.units) {
      return fail(ErrorKind::invalid,
                  fmt::format("{}: its size says {} where {}'s says {}: one patient's meshes share their units",
                              work[wi]->file, rep.units, work[0]->file, reg.units));
    }
  }
  for (std::size_t ii = 0; ii < in.size(); ++ii) {
    const Input& x = in[ii];
    // Every stored vertex's regions and bone, from the registrations of the file or its pieces
    // (an STL's repeats all take their unique position's labels).
    const std::string none;
    std::vector<std::vector<const std::string*>> vregions(x.mesh.vertices.size());
    std::vector<const std::string*> vbone(x.mesh.vertices.size(), &none);
    for (std::size_t wi = 0; wi < work.size(); ++wi) {
      if (work[wi]->origin != ii) continue;
      const Input& w = *work[wi];
      Registered& one = **done[wi];
      for (const auto& r : one.region_names) seen.insert(r);
      for (const auto& r : one.left_out) dropped.emplace(r, x.file);
      std::vector<std::size_t> counts(one.region_names.size(), 0);
      for (std::size_t j = 0; j < w.mesh.vertices.size(); ++j) {
        const auto orig = w.to_original.empty() ? j : std::size_t{w.to_original[j]};
        const auto uj = w.surface.unique_of[j];
        for (auto r : one.point_regions[uj]) {
          vregions[orig].push_back(&one.region_names[r]);
          ++counts[r];
        }
        vbone[orig] = &one.point_bone[uj];
      }
      for (std::size_t r = 0; r < one.rep.regions.size(); ++r) one.rep.regions[r].vertices = counts[r];
      reg.parts.push_back(std::move(one.rep));
    }
    std::string run_bone;
    std::uint32_t run_first = 0;
    auto close_run = [&](std::uint32_t last) {
      if (!run_bone.empty()) skin[run_bone].emplace_back(run_first, last);
    };
    for (std::size_t j = 0; j < x.mesh.vertices.size(); ++j) {
      const auto gj = offset + static_cast<std::uint32_t>(j);
      for (const auto* r : vregions[j]) regions[*r].push_back(gj);
      const std::string& bone = *vbone[j];
      if (j == 0 || bone != run_bone) {
        if (j > 0) close_run(gj - 1);
        run_bone = bone;
        run_first = gj;
      }
    }
    close_run(offset + static_cast<std::uint32_t>(x.mesh.vertices.size()) - 1);

    // The patient's own mesh, as stored.
    reg.anatomy.mesh_files.push_back(x.file);
    reg.anatomy.mesh_first_vertex.push_back(offset);
    for (const auto& t : x.mesh.triangles) reg.anatomy.mesh.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    reg.anatomy.mesh.vertices.insert(reg.anatomy.mesh.vertices.end(), x.mesh.vertices.begin(), x.mesh.vertices.end());
    offset += static_cast<std::uint32_t>(x.mesh.vertices.size());
  }
  // A region is whole only when every part that holds some of it was given and kept it.
  for (const auto& [name, idx] : tmpl.anatomy.regions) {
    if (!seen.contains(name)) continue;
    std::string why;
    if (auto d = dropped.find(name); d != dropped.end()) why = fmt::format("not covered by the scan ({})", d->second);
    for (const auto& p : tmpl.parts) {
      const bool holds = std::any_of(idx.begin(), idx.end(), [&](std::uint32_t v) {
        return v >= p.first_vertex && v < p.first_vertex + p.vertex_count;
      });
      if (holds && !claimed.contains(p.name) && why.empty()) why = fmt::format("part {} was not given", p.name);
    }
    if (!why.empty()) {
      regions.erase(name);
      reg.left_out.push_back({name, why});
    }
  }
  reg.anatomy.source = "<registration>";
  for (auto& [name, idx] : regions) reg.anatomy.regions.emplace(name, std::move(idx));
  if (auto ok = validate_regions(reg.anatomy); !ok) return std::unexpected(ok.error());
  for (auto& [bone, ranges] : skin) reg.skin.emplace_back(bone, std::move(ranges));
  reg.seconds = seconds_since(t_all);
  return reg;
}

}  // namespace osteon::registration
