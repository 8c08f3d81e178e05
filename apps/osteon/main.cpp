// osteon: the command line. Subcommands:
//   osteon frames ANATOMY.json [--recipe FILE] [--robust] [-o OUT.json]
//   osteon frames --builtin [...]
//   osteon generate -o DIR [--vertices N] [--format obj|ply|stl] [--jitter M] [--seed S]
//   osteon export ANATOMY.json|--builtin [--recipe FILE] [--poses POSES.jsonl] -o OUT.glb
//   osteon figure ANATOMY.json|--builtin [--recipe FILE] -o OUT.svg
// Exit status: 0 success, 2 bad input or usage (one message on stderr), 1 internal error.
#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/viz/figure.hpp>
#include <osteon/viz/gltf_export.hpp>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <iostream>

namespace {

constexpr int kBadInput = 2;

int report(const osteon::Error& e) {
  fmt::print(stderr, "osteon: {}\n", e.message);
  return kBadInput;
}

struct FramesArgs {
  std::string anatomy;
  bool builtin = false;
  std::string recipe;
  bool robust = false;
  std::string out;
  bool quiet = false;
};

// The anatomy (manifest or built-in), the recipe and the frames: what every subcommand starts from.
struct Loaded {
  osteon::Anatomy anatomy;
  osteon::Recipe recipe;
  std::vector<osteon::BoneFrame> frames;
};

osteon::Result<Loaded> load(const FramesArgs& a) {
  Loaded l;
  if (a.builtin) {
    l.anatomy = osteon::generate_skeleton().anatomy;
  } else {
    auto loaded = osteon::load_anatomy(a.anatomy);
    if (!loaded) return std::unexpected(loaded.error());
    l.anatomy = std::move(*loaded);
  }
  if (a.recipe.empty()) {
    l.recipe = osteon::builtin_recipe();
  } else {
    auto r = osteon::load_recipe(a.recipe);
    if (!r) return std::unexpected(r.error());
    l.recipe = std::move(*r);
  }
  osteon::FrameOptions opt;
  opt.robust = a.robust;
  auto frames = osteon::compute_frames(l.anatomy, l.recipe, opt);
  if (!frames) return std::unexpected(frames.error());
  l.frames = std::move(*frames);
  return l;
}

int write_text(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return 0;
  }
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  if (!f) {
    fmt::print(stderr, "osteon: {}: cannot write output\n", path);
    return kBadInput;
  }
  return 0;
}

int run_frames(const FramesArgs& a) {
  auto l = load(a);
  if (!l) return report(l.error());
  const auto& [anatomy, recipe, frames] = *l;
  if (const int rc = write_text(a.out, osteon::frames_to_json(frames)); rc != 0) return rc;
  if (!a.quiet) {
    fmt::print(stderr, "{}: {} vertices, {} regions, {} bones{}\n", anatomy.source, anatomy.mesh.vertices.size(),
               anatomy.regions.size(), frames.size(), a.robust ? " (robust)" : "");
    fmt::print(stderr, "{}", osteon::frames_summary(frames));
  }
  return 0;
}

int run_export(const FramesArgs& a, const std::string& poses_path) {
  auto l = load(a);
  if (!l) return report(l.error());
  std::optional<osteon::SkinRanges> skin;
  if (!a.builtin) {
    auto s = osteon::load_skin_ranges(a.anatomy);
    if (!s) return report(s.error());
    skin = std::move(*s);
  }
  auto vertex_bone = osteon::assign_vertices(l->anatomy, l->recipe, l->frames, skin ? &*skin : nullptr);
  if (!vertex_bone) return report(vertex_bone.error());
  std::vector<osteon::PoseRecord> poses;
  if (!poses_path.empty()) {
    auto p = osteon::load_poses(poses_path);
    if (!p) return report(p.error());
    poses = std::move(*p);
  }
  auto written = osteon::write_glb(l->anatomy, l->frames, *vertex_bone, poses, a.out, poses_path);
  if (!written) return report(written.error());
  if (!a.quiet)
    fmt::print(stderr, "wrote {} ({} vertices, {} bones, {})\n", a.out, l->anatomy.mesh.vertices.size(), l->frames.size(),
               poses.empty() ? std::string("no animation") : fmt::format("{} animation keyframes", poses.size()));
  return 0;
}

int run_figure(const FramesArgs& a) {
  auto l = load(a);
  if (!l) return report(l.error());
  if (const int rc = write_text(a.out, osteon::frames_svg(l->anatomy, l->frames)); rc != 0) return rc;
  if (!a.quiet) fmt::print(stderr, "wrote {} ({} bones)\n", a.out, l->frames.size());
  return 0;
}

// The options every frames-based subcommand shares.
void add_input_options(CLI::App* cmd, FramesArgs& a) {
  cmd->add_option("anatomy", a.anatomy, "anatomy manifest (osteon-anatomy/1 JSON)");
  cmd->add_flag("--builtin", a.builtin, "use the built-in generic model instead of a manifest");
  cmd->add_option("--recipe", a.recipe, "bone recipe (osteon-recipe/1 JSON); default: the seed's 13 bones");
  cmd->add_flag("--robust", a.robust, "set aside grossly misregistered vertices (see README)");
  cmd->add_flag("-q,--quiet", a.quiet, "no summary on stderr");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"osteon: a patient mannequin drives the virtual skeleton"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "osteon 0.1.0");

  FramesArgs fa;
  auto* frames = app.add_subcommand("frames", "compute every bone's local frame from a labelled anatomy");
  add_input_options(frames, fa);
  frames->add_option("-o,--output", fa.out, "write the JSON here instead of stdout");

  FramesArgs ea;
  std::string poses;
  auto* exp = app.add_subcommand("export", "write the skinned skeleton as glTF 2.0 binary (.glb)");
  add_input_options(exp, ea);
  exp->add_option("--poses", poses, "recorded poses (JSON lines) to add as an animation");
  exp->add_option("-o,--output", ea.out, "the .glb to write")->required();

  FramesArgs fg;
  auto* fig = app.add_subcommand("figure", "draw the frames as an SVG (front and side views)");
  add_input_options(fig, fg);
  fig->add_option("-o,--output", fg.out, "the .svg to write ('-': stdout)")->required();

  std::string gen_dir, gen_format = "obj";
  std::size_t gen_vertices = 24000;
  double gen_jitter = 0.0, gen_scale = 1.0;
  std::uint32_t gen_seed = 1;
  auto* gen = app.add_subcommand("generate", "write the built-in generic model (mesh + manifest) to a folder");
  gen->add_option("-o,--output", gen_dir, "output folder")->required();
  gen->add_option("--vertices", gen_vertices, "approximate total vertex count")->check(CLI::Range(100, 50000000));
  gen->add_option("--format", gen_format, "mesh format")->check(CLI::IsMember({"obj", "ply", "stl"}));
  gen->add_option("--jitter", gen_jitter, "move each region centre by up to this much per axis (metres)");
  gen->add_option("--scale", gen_scale, "uniform scale of the patient");
  gen->add_option("--seed", gen_seed, "random seed for --jitter");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kBadInput;
  }
  try {
    for (const auto& [cmd, args] : {std::pair{frames, &fa}, std::pair{exp, &ea}, std::pair{fig, &fg}}) {
      if (*cmd && args->builtin == !args->anatomy.empty()) {
        fmt::print(stderr, "osteon: {}: give either ANATOMY.json or --builtin\n", cmd->get_name());
        return kBadInput;
      }
    }
    if (*frames) return run_frames(fa);
    if (*exp) return run_export(ea, poses);
    if (*fig) return run_figure(fg);
    if (*gen) {
      osteon::GeneratorOptions go;
      go.target_vertices = gen_vertices;
      go.jitter = gen_jitter;
      go.scale = gen_scale;
      go.seed = gen_seed;
      const auto sk = osteon::generate_skeleton(go);
      auto written = osteon::write_skeleton(sk, gen_dir, "." + gen_format);
      if (!written) return report(written.error());
      fmt::print(stderr, "wrote {} ({} vertices, {} regions)\n", written->string(), sk.anatomy.mesh.vertices.size(),
                 sk.anatomy.regions.size());
      return 0;
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "osteon: internal error: {}\n", e.what());
    return 1;
  }
  return 0;
}
