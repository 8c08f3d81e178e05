// Load time at scale: parse + frames on a ~1,000,000-vertex generated model, beside the time
// to only read the same file's bytes (the baseline). Run:
//   build/release/tests/bench/osteon_frames_bench --benchmark_counters_tabular=true
// Counters: Mvert/s, and peak_rss_MB vs mesh_MB (the in-memory size of vertices + triangles).
#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace {

struct Model {
  std::filesystem::path dir;
  std::filesystem::path obj, ply;
  std::size_t vertices = 0, triangles = 0;
  osteon::Anatomy anatomy;
  Model() {
    dir = std::filesystem::temp_directory_path() / fmt::format("osteon-bench-{}", ::getpid());
    const auto sk = osteon::generate_skeleton({.target_vertices = 1'000'000});
    vertices = sk.anatomy.mesh.vertices.size();
    triangles = sk.anatomy.mesh.triangles.size();
    obj = *osteon::write_skeleton(sk, dir / "obj", ".obj");
    ply = *osteon::write_skeleton(sk, dir / "ply", ".ply");
    anatomy = sk.anatomy;
  }
  ~Model() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

Model& model() {
  static Model m;
  return m;
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

void counters(benchmark::State& state) {
  const auto& m = model();
  state.counters["Mvert/s"] = benchmark::Counter(static_cast<double>(m.vertices) * static_cast<double>(state.iterations()) / 1e6,
                                                 benchmark::Counter::kIsRate);
  state.counters["mesh_MB"] = static_cast<double>(m.vertices * 24 + m.triangles * 12) / 1e6;
  state.counters["peak_rss_MB"] = peak_rss_mb();
}

std::filesystem::path mesh_file(const std::filesystem::path& manifest) {
  return manifest.parent_path() / (manifest.parent_path().filename() == "obj" ? "skeleton.obj" : "skeleton.ply");
}

// Baseline: read the mesh file and the manifest into memory, nothing else.
void BM_ReadFileOnly(benchmark::State& state, bool obj) {
  const auto manifest = obj ? model().obj : model().ply;
  for (auto _ : state) {
    for (const auto& p : {mesh_file(manifest), manifest}) {
      std::ifstream in(p, std::ios::binary);
      std::string bytes(static_cast<std::size_t>(std::filesystem::file_size(p)), '\0');
      in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      benchmark::DoNotOptimize(bytes.data());
    }
  }
  counters(state);
}

void BM_LoadAnatomy(benchmark::State& state, bool obj) {
  const auto manifest = obj ? model().obj : model().ply;
  for (auto _ : state) {
    auto a = osteon::load_anatomy(manifest);
    if (!a) state.SkipWithError(a.error().message.c_str());
    benchmark::DoNotOptimize(a);
  }
  counters(state);
}

void BM_LoadAndFrames(benchmark::State& state, bool obj) {
  const auto manifest = obj ? model().obj : model().ply;
  for (auto _ : state) {
    auto a = osteon::load_anatomy(manifest);
    if (!a) {
      state.SkipWithError(a.error().message.c_str());
      break;
    }
    auto f = osteon::compute_frames(*a, osteon::builtin_recipe());
    benchmark::DoNotOptimize(f);
  }
  counters(state);
}

void BM_FramesOnly(benchmark::State& state, bool robust) {
  const auto& a = model().anatomy;
  for (auto _ : state) {
    auto f = osteon::compute_frames(a, osteon::builtin_recipe(), {.robust = robust});
    benchmark::DoNotOptimize(f);
  }
  counters(state);
}

BENCHMARK_CAPTURE(BM_ReadFileOnly, ply, false)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_LoadAnatomy, ply, false)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_LoadAndFrames, ply, false)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_ReadFileOnly, obj, true)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_LoadAnatomy, obj, true)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_LoadAndFrames, obj, true)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_FramesOnly, plain, false)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(BM_FramesOnly, robust, true)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
