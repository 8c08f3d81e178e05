// The cycle: step() on the built-in 13-bone mannequin and on a 64-bone, 128-channel model, on
// the fast path (BM_Step: world pose only; BM_StepAllOutputs: every output) beside the
// reference path in the same run (BM_StepReference*), and beside a naive baseline written the obvious way (per-cycle containers, world matrices
// recomputed walking up the parents, libm trigonometry, glm::inverse every cycle).
//   build/release/tests/bench/osteon_step_bench
// Counters: ns/bone (mean), and for the *Latency benchmarks p99.99 and max of single steps.
#include "../rt_core/model64.hpp"
#include "../rt_core/test_model.hpp"

#include <osteon/rt_core/fast_math.hpp>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <experimental/simd>
#include <map>

namespace {

const osteon::SkeletonModel& get_model(int bones) {
  static auto m13 = osteon::test::builtin_model(0.01);
  static auto m64 = osteon::test::model64();
  return bones == 13 ? *m13 : *m64;
}

std::vector<osteon::Reading> readings_for(const osteon::SkeletonModel& m, int cycle, std::int64_t t) {
  std::vector<osteon::Reading> r(m.channel_count);
  for (std::size_t c = 0; c < m.channel_count; ++c)
    r[c] = {static_cast<std::uint16_t>(c), 0, osteon::test::raw_for(m.channels[c], 0.5 * std::sin(cycle * 1e-2 + static_cast<double>(c))), t};
  return r;
}

// Pre-computed readings for 1024 cycles, so the loop measures step() only.
struct Script {
  std::vector<std::vector<osteon::Reading>> cycles;
  explicit Script(const osteon::SkeletonModel& m) {
    for (int i = 0; i < 1024; ++i) cycles.push_back(readings_for(m, i, 0));
  }
};

// CPU time per cycle divided by the bones.
void set_ns_per_bone(benchmark::State& state, std::size_t bones) {
  state.counters["ns/bone"] = benchmark::Counter(static_cast<double>(bones) * static_cast<double>(state.iterations()),
                                                 benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

using StepFn = osteon::StepStatus (*)(const osteon::SkeletonModel&, osteon::PoseState&, std::span<const osteon::Reading>,
                                      std::int64_t) noexcept;
using KinematicsFn = void (*)(const osteon::SkeletonModel&, osteon::PoseState&) noexcept;

void run_step(benchmark::State& state, osteon::StepOptions options, StepFn step = &osteon::step) {
  const auto& m = get_model(static_cast<int>(state.range(0)));
  Script script(m);
  auto st = std::make_unique<osteon::PoseState>(m, options);
  std::int64_t t = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    t += 1'000'000;
    auto& r = script.cycles[i++ & 1023];
    for (auto& x : r) x.t_ns = t;
    benchmark::DoNotOptimize(step(m, *st, r, t));
    benchmark::ClobberMemory();
  }
  set_ns_per_bone(state, m.bone_count);
}

// The whole cycle on the fast path with the world pose only (what the pose-lines, UDP,
// shared-memory and DDS outputs read).
void BM_Step(benchmark::State& state) { run_step(state, {osteon::StepPath::fast, osteon::kOutputWorldPose}); }
// The fast path with every optional output on.
void BM_StepAllOutputs(benchmark::State& state) { run_step(state, {osteon::StepPath::fast, osteon::kOutputAll}); }
// The reference path as the cycle was before outputs on demand: double scalar, every output.
void BM_StepReference(benchmark::State& state) { run_step(state, {osteon::StepPath::reference, osteon::kOutputAll}); }
// The reference path with the world pose only.
void BM_StepReferenceWorldPose(benchmark::State& state) {
  run_step(state, {osteon::StepPath::reference, osteon::kOutputWorldPose});
}
// The fast path with one optional output (range(1): its bit), for the cost of each output.
void BM_StepWithOutput(benchmark::State& state) {
  run_step(state, {osteon::StepPath::fast, static_cast<osteon::PoseOutputs>(state.range(1))});
}

// Forward kinematics alone (joint rotations from DOF values, then world orientations and
// positions): the part comparable with ozz-animation's local-to-model job.
void run_fk(benchmark::State& state, osteon::StepPath path, KinematicsFn kinematics = &osteon::forward_kinematics) {
  const auto& m = get_model(static_cast<int>(state.range(0)));
  auto st = std::make_unique<osteon::PoseState>(m, osteon::StepOptions{path, osteon::kOutputWorldPose});
  for (std::size_t i = 0; i < m.dof_count; ++i) st->dof[i] = 0.3 * std::sin(static_cast<double>(i));
  for (auto _ : state) {
    kinematics(m, *st);
    benchmark::ClobberMemory();
  }
  set_ns_per_bone(state, m.bone_count);
}
void BM_StepForwardKinematicsOnly(benchmark::State& state) { run_fk(state, osteon::StepPath::fast); }
void BM_StepForwardKinematicsOnlyReference(benchmark::State& state) { run_fk(state, osteon::StepPath::reference); }

// Each build of the fast path that this CPU runs (osteon::fast_step_variants(): "avx2-fma" and
// "baseline" on x86-64), whatever step() chose: range(1) is its index.
const osteon::FastStepVariant* variant_of(benchmark::State& state) {
  const auto variants = osteon::fast_step_variants();
  const auto index = static_cast<std::size_t>(state.range(1));
  if (index >= variants.size() || !variants[index].supported) {
    state.SkipWithError("no such variant on this CPU");
    return nullptr;
  }
  state.SetLabel(variants[index].name);
  return &variants[index];
}
void BM_StepVariant(benchmark::State& state) {
  if (const osteon::FastStepVariant* v = variant_of(state)) run_step(state, {}, v->step);
}
void BM_StepForwardKinematicsOnlyVariant(benchmark::State& state) {
  if (const osteon::FastStepVariant* v = variant_of(state)) run_fk(state, osteon::StepPath::fast, v->forward_kinematics);
}

// ---- which SIMD: the joint rotations (the fast path's float pass) two ways ---------------
// The same arithmetic (start_halfangle, mul_halfangle from fast_math.hpp) over 64 bones with
// three DOF slots each: a plain loop over floats that GCC vectorises (what step_fast.cpp does),
// and GCC 12's std::experimental::native_simd<float>. Both at this binary's instruction set
// (x86-64's baseline here: 4 lanes of SSE).
struct JointSlots {
  static constexpr std::size_t kBones = 64;
  alignas(64) std::array<float, 3 * kBones> h{}, ax{}, ay{}, az{};
  alignas(64) std::array<float, kBones> w{}, x{}, y{}, z{};
  JointSlots() {
    for (std::size_t i = 0; i < 3 * kBones; ++i) {
      h[i] = static_cast<float>(std::sin(0.7 * static_cast<double>(i)));
      const glm::dvec3 a = glm::normalize(glm::dvec3(std::cos(1.3 * static_cast<double>(i)), 0.5, std::sin(static_cast<double>(i))));
      ax[i] = static_cast<float>(a.x);
      ay[i] = static_cast<float>(a.y);
      az[i] = static_cast<float>(a.z);
    }
  }
};

[[gnu::noinline]] void joint_rotations_plain(const float* __restrict h, const float* __restrict ax,
                                             const float* __restrict ay, const float* __restrict az, float* __restrict w,
                                             float* __restrict x, float* __restrict y, float* __restrict z) {
  constexpr std::size_t n = JointSlots::kBones;
  for (std::size_t b = 0; b < n; ++b) {
    float qw, qx, qy, qz;
    osteon::start_halfangle(qw, qx, qy, qz, h[b], ax[b], ay[b], az[b]);
    osteon::mul_halfangle(qw, qx, qy, qz, h[n + b], ax[n + b], ay[n + b], az[n + b]);
    osteon::mul_halfangle(qw, qx, qy, qz, h[2 * n + b], ax[2 * n + b], ay[2 * n + b], az[2 * n + b]);
    w[b] = qw;
    x[b] = qx;
    y[b] = qy;
    z[b] = qz;
  }
}

[[gnu::noinline]] void joint_rotations_simd(JointSlots& j) {
  namespace stdx = std::experimental;
  using V = stdx::native_simd<float>;
  constexpr std::size_t n = JointSlots::kBones;
  const auto load = [](const float* p) { return V(p, stdx::vector_aligned); };
  for (std::size_t b = 0; b < n; b += V::size()) {
    V qw, qx, qy, qz;
    osteon::start_halfangle(qw, qx, qy, qz, load(&j.h[b]), load(&j.ax[b]), load(&j.ay[b]), load(&j.az[b]));
    osteon::mul_halfangle(qw, qx, qy, qz, load(&j.h[n + b]), load(&j.ax[n + b]), load(&j.ay[n + b]), load(&j.az[n + b]));
    osteon::mul_halfangle(qw, qx, qy, qz, load(&j.h[2 * n + b]), load(&j.ax[2 * n + b]), load(&j.ay[2 * n + b]),
                          load(&j.az[2 * n + b]));
    qw.copy_to(&j.w[b], stdx::vector_aligned);
    qx.copy_to(&j.x[b], stdx::vector_aligned);
    qy.copy_to(&j.y[b], stdx::vector_aligned);
    qz.copy_to(&j.z[b], stdx::vector_aligned);
  }
}

void BM_JointRotationsPlainLoop(benchmark::State& state) {
  JointSlots j;
  for (auto _ : state) {
    joint_rotations_plain(j.h.data(), j.ax.data(), j.ay.data(), j.az.data(), j.w.data(), j.x.data(), j.y.data(), j.z.data());
    benchmark::ClobberMemory();
  }
  set_ns_per_bone(state, JointSlots::kBones);
}
void BM_JointRotationsExperimentalSimd(benchmark::State& state) {
  JointSlots j;
  for (auto _ : state) {
    joint_rotations_simd(j);
    benchmark::ClobberMemory();
  }
  set_ns_per_bone(state, JointSlots::kBones);
}

// ---- the naive baseline ----------------------------------------------------------------

struct NaiveOut {
  std::vector<glm::dmat4> world;
  std::vector<glm::dmat4> skinning;
  std::vector<glm::dquat> orientation;
};

NaiveOut naive_step(const osteon::SkeletonModel& m, const std::vector<osteon::Reading>& readings,
                    std::map<std::string, double>& last_raw) {
  std::map<std::string, double> angle;  // per-cycle containers, looked up by name
  for (const auto& r : readings) {
    const auto& name = m.channel_names[r.channel];
    const auto& c = m.channels[r.channel];
    double raw = r.value;
    last_raw[name] = raw;
    angle[name] = c.direction * 2.0 * std::numbers::pi * (raw - c.zero_offset) / (c.counts_per_rev * c.gear_ratio);
  }
  std::vector<double> dof(m.dof_count, 0.0);
  for (std::size_t t = 0; t < m.term_count; ++t)
    dof[m.terms[t].dof] += m.terms[t].gain * angle[m.channel_names[m.terms[t].channel]];
  std::vector<glm::dmat4> local(m.bone_count);
  for (std::size_t b = 0; b < m.bone_count; ++b) {
    glm::dmat4 l = glm::mat4_cast(m.rest_local_rotation[b]);
    l[3] = glm::dvec4(m.rest_local_position[b], 1.0);
    if (m.joint_of_bone[b] >= 0) {
      const auto& j = m.joints[static_cast<std::size_t>(m.joint_of_bone[b])];
      for (std::size_t k = 0; k < j.dofs; ++k) {
        const double v = std::clamp(dof[j.first_dof + k], j.lower[k], j.upper[k]);
        l = glm::rotate(l, v - j.neutral[k], j.axes[k]);
      }
    }
    local[b] = l;
  }
  NaiveOut out;
  for (std::size_t b = 0; b < m.bone_count; ++b) {
    glm::dmat4 w = local[b];
    for (int p = m.parent[b]; p >= 0; p = m.parent[static_cast<std::size_t>(p)]) w = local[static_cast<std::size_t>(p)] * w;
    out.world.push_back(w);
    glm::dmat4 rest = glm::mat4_cast(m.rest_world_rotation[b]);
    rest[3] = glm::dvec4(m.rest_world_position[b], 1.0);
    out.skinning.push_back(w * glm::inverse(rest));
    out.orientation.push_back(glm::quat_cast(glm::dmat3(w)));
  }
  return out;
}

void BM_Naive(benchmark::State& state) {
  const auto& m = get_model(static_cast<int>(state.range(0)));
  Script script(m);
  std::map<std::string, double> last_raw;
  std::size_t i = 0;
  for (auto _ : state) {
    auto out = naive_step(m, script.cycles[i++ & 1023], last_raw);
    benchmark::DoNotOptimize(out);
  }
  set_ns_per_bone(state, m.bone_count);
}

// Worst case: every single step timed over a long run; reports p99.99 and max (ns).
template <bool kNaive>
void latency(benchmark::State& state) {
  const auto& m = get_model(static_cast<int>(state.range(0)));
  Script script(m);
  auto st = std::make_unique<osteon::PoseState>(m);
  std::map<std::string, double> last_raw;
  constexpr int kSteps = 200'000;
  std::vector<double> ns(kSteps);
  for (auto _ : state) {
    std::int64_t t = 0;
    for (int i = 0; i < kSteps; ++i) {
      t += 1'000'000;
      auto& r = script.cycles[static_cast<std::size_t>(i) & 1023];
      const auto a = std::chrono::steady_clock::now();
      if constexpr (kNaive) {
        auto out = naive_step(m, r, last_raw);
        benchmark::DoNotOptimize(out);
      } else {
        for (auto& x : r) x.t_ns = t;
        benchmark::DoNotOptimize(osteon::step(m, *st, r, t));
      }
      const auto b = std::chrono::steady_clock::now();
      ns[static_cast<std::size_t>(i)] = static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(b - a).count());
    }
  }
  std::vector<double> sorted = ns;
  std::sort(sorted.begin(), sorted.end());
  double mean = 0;
  for (double x : ns) mean += x;
  state.counters["mean_ns"] = mean / kSteps;
  state.counters["p50_ns"] = sorted[kSteps / 2];
  state.counters["p99.99_ns"] = sorted[static_cast<std::size_t>(kSteps * 0.9999)];
  state.counters["max_ns"] = sorted.back();
}
void BM_StepLatency(benchmark::State& s) { latency<false>(s); }
void BM_NaiveLatency(benchmark::State& s) { latency<true>(s); }

// Interleaved: each fast figure right after its reference, so both see the same load.
BENCHMARK(BM_StepReference)->Arg(13)->Arg(64);
BENCHMARK(BM_Step)->Arg(13)->Arg(64);
BENCHMARK(BM_StepReferenceWorldPose)->Arg(13)->Arg(64);
BENCHMARK(BM_StepAllOutputs)->Arg(13)->Arg(64);
BENCHMARK(BM_StepWithOutput)->ArgsProduct({{13, 64}, {osteon::kOutputMatrices, osteon::kOutputSkinningMatrix,
                                                    osteon::kOutputDualQuaternion, osteon::kOutputAngularVelocity}});
BENCHMARK(BM_StepForwardKinematicsOnlyReference)->Arg(13)->Arg(64);
BENCHMARK(BM_StepForwardKinematicsOnly)->Arg(13)->Arg(64);
BENCHMARK(BM_StepVariant)->ArgsProduct({{13, 64}, {0, 1}});
BENCHMARK(BM_StepForwardKinematicsOnlyVariant)->ArgsProduct({{13, 64}, {0, 1}});
BENCHMARK(BM_JointRotationsPlainLoop);
BENCHMARK(BM_JointRotationsExperimentalSimd);
BENCHMARK(BM_Naive)->Arg(13)->Arg(64);
BENCHMARK(BM_StepLatency)->Arg(13)->Arg(64)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NaiveLatency)->Arg(13)->Arg(64)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
