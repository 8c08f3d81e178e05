// `osteon register`'s cost: the template onto a synthetic femur (tests/registration/
// synthetic_patient.hpp: warped, posed, mm, noised) at ~1k, ~10k, ~100k vertices and onto a whole
// patient (all the template's parts), beside only loading the same file (the baseline). Run:
//   build/h4/tests/bench/osteon_registration_bench --benchmark_counters_tabular=true
// Subdivision multiplies a part's vertex count by ~4 per level, so the patient is generated at
// the level whose count is nearest the argument; counter `vertices` is the count registered.
#include <osteon/anatomy/manifest.hpp>
#include <osteon/anatomy/mesh.hpp>
#include <osteon/registration/register.hpp>
#include <osteon/registration/template.hpp>

#include "synthetic_patient.hpp"

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>

namespace {

namespace reg = osteon::registration;

std::filesystem::path work_dir() {
  auto d = std::filesystem::temp_directory_path() / ("osteon-registration-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

struct Cleanup {
  ~Cleanup() {
    std::error_code ec;
    std::filesystem::remove_all(work_dir(), ec);
  }
} cleanup;

const reg::Template& tmpl() {
  static const auto t = [] {
    auto r = reg::load_template(std::string(OSTEON_SOURCE_DIR) + "/data/template/template.json");
    if (!r) throw std::runtime_error(r.error().message);
    return std::move(*r);
  }();
  return t;
}

struct Files {
  std::vector<reg::PatientInput> inputs;
  std::size_t vertices = 0;
};

// A femur_r of about `target` vertices (the subdivision level nearest it, in log terms), as PLY.
const Files& femur(std::size_t target) {
  static std::map<std::size_t, Files> cache;
  if (auto it = cache.find(target); it != cache.end()) return it->second;
  osteon::testing::WarpOptions w;
  w.min_vertices = target;
  auto above = osteon::testing::make_patient(tmpl().anatomy, {"femur_r"}, w);
  w.min_vertices = target / 4;
  auto below = osteon::testing::make_patient(tmpl().anatomy, {"femur_r"}, w);
  const auto dist = [&](const osteon::testing::PatientPart& p) {
    return std::abs(std::log(static_cast<double>(p.mesh.vertices.size()) / static_cast<double>(target)));
  };
  const auto& part = dist(below[0]) < dist(above[0]) ? below[0] : above[0];
  Files f;
  const auto path = work_dir() / ("femur_r-" + std::to_string(target) + ".ply");
  if (auto ok = osteon::save_mesh(part.mesh, path); !ok) throw std::runtime_error(ok.error().message);
  f.inputs.push_back({path, {"femur_r"}});
  f.vertices = part.mesh.vertices.size();
  return cache.emplace(target, std::move(f)).first->second;
}

// Every part of the template, at least 5000 vertices each, one PLY per part.
const Files& whole_patient() {
  static const Files f = [] {
    Files r;
    osteon::testing::WarpOptions w;
    w.min_vertices = 5000;
    const auto dir = work_dir() / "whole";
    std::filesystem::create_directories(dir);
    for (const auto& p : osteon::testing::make_patient(tmpl().anatomy, osteon::testing::part_names(tmpl().anatomy), w)) {
      const auto path = dir / (p.part + ".ply");
      if (auto ok = osteon::save_mesh(p.mesh, path); !ok) throw std::runtime_error(ok.error().message);
      r.inputs.push_back({path, {p.part}});
      r.vertices += p.mesh.vertices.size();
    }
    return r;
  }();
  return f;
}

void run_registration(benchmark::State& state, const Files& f) {
  double rms = 0.0;
  for (auto _ : state) {
    auto r = reg::register_patient(tmpl(), f.inputs);
    if (!r) {
      state.SkipWithError(r.error().message.c_str());
      return;
    }
    rms = r->parts.empty() ? 0.0 : r->parts.front().rms;
    benchmark::DoNotOptimize(r->anatomy.mesh.vertices.data());
  }
  state.counters["vertices"] = static_cast<double>(f.vertices);
  state.counters["parts"] = static_cast<double>(f.inputs.size());
  state.counters["rms_mm"] = rms;  // the first part's final RMS (report "rms")
}

void BM_RegisterFemur(benchmark::State& state) {
  run_registration(state, femur(static_cast<std::size_t>(state.range(0))));
}

void BM_RegisterWholePatient(benchmark::State& state) { run_registration(state, whole_patient()); }

// The baseline: only osteon::load_mesh of the same file(s).
void load_files(benchmark::State& state, const Files& f) {
  for (auto _ : state) {
    for (const auto& in : f.inputs) {
      auto m = osteon::load_mesh(in.mesh);
      if (!m) {
        state.SkipWithError(m.error().message.c_str());
        return;
      }
      benchmark::DoNotOptimize(m->vertices.data());
    }
  }
  state.counters["vertices"] = static_cast<double>(f.vertices);
  state.counters["parts"] = static_cast<double>(f.inputs.size());
}

void BM_LoadFemur(benchmark::State& state) { load_files(state, femur(static_cast<std::size_t>(state.range(0)))); }
void BM_LoadWholePatient(benchmark::State& state) { load_files(state, whole_patient()); }

}  // namespace

BENCHMARK(BM_LoadFemur)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RegisterFemur)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_RegisterFemur)->Arg(100000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_LoadWholePatient)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RegisterWholePatient)->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK_MAIN();
