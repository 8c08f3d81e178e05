// osteon: the command line. Subcommands:
//   osteon frames ANATOMY.json [--recipe FILE] [--robust] [-o OUT.json]
//   osteon frames --builtin [...]
//   osteon generate -o DIR [--vertices N] [--format obj|ply|stl] [--jitter M] [--seed S]
// Exit status: 0 success, 2 bad input or usage (one message on stderr), 1 internal error.
#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/outputs/build_info.hpp>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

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

int run_frames(const FramesArgs& a) {
  osteon::Anatomy anatomy;
  if (a.builtin) {
    anatomy = osteon::generate_skeleton().anatomy;
  } else {
    auto loaded = osteon::load_anatomy(a.anatomy);
    if (!loaded) return report(loaded.error());
    anatomy = std::move(*loaded);
  }
  osteon::Recipe recipe;
  if (a.recipe.empty()) {
    recipe = osteon::builtin_recipe();
  } else {
    auto r = osteon::load_recipe(a.recipe);
    if (!r) return report(r.error());
    recipe = std::move(*r);
  }
  osteon::FrameOptions opt;
  opt.robust = a.robust;
  auto frames = osteon::compute_frames(anatomy, recipe, opt);
  if (!frames) return report(frames.error());
  const std::string json = osteon::frames_to_json(*frames);
  if (a.out.empty() || a.out == "-") {
    std::fwrite(json.data(), 1, json.size(), stdout);
  } else {
    std::ofstream f(a.out, std::ios::binary | std::ios::trunc);
    f << json;
    if (!f) {
      fmt::print(stderr, "osteon: {}: cannot write output\n", a.out);
      return kBadInput;
    }
  }
  if (!a.quiet) {
    fmt::print(stderr, "{}: {} vertices, {} regions, {} bones{}\n", anatomy.source, anatomy.mesh.vertices.size(),
               anatomy.regions.size(), frames->size(), a.robust ? " (robust)" : "");
    fmt::print(stderr, "{}", osteon::frames_summary(*frames));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"osteon: a patient mannequin drives the virtual skeleton"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("osteon 0.1.0\n") + osteon::kOutputsBuildSummary);

  FramesArgs fa;
  auto* frames = app.add_subcommand("frames", "compute every bone's local frame from a labelled anatomy");
  frames->add_option("anatomy", fa.anatomy, "anatomy manifest (osteon-anatomy/1 JSON)");
  frames->add_flag("--builtin", fa.builtin, "use the built-in generic model instead of a manifest");
  frames->add_option("--recipe", fa.recipe, "bone recipe (osteon-recipe/1 JSON); default: the seed's 13 bones");
  frames->add_flag("--robust", fa.robust, "set aside grossly misregistered vertices (see README)");
  frames->add_option("-o,--output", fa.out, "write the JSON here instead of stdout");
  frames->add_flag("-q,--quiet", fa.quiet, "no summary on stderr");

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
    if (*frames) {
      if (fa.builtin == !fa.anatomy.empty()) {
        fmt::print(stderr, "osteon: frames: give either ANATOMY.json or --builtin\n");
        return kBadInput;
      }
      return run_frames(fa);
    }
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
