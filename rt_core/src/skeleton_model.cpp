#include <osteon/rt_core/skeleton_model.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace osteon {

std::optional<std::size_t> SkeletonModel::bone_index(std::string_view name) const {
  for (std::size_t i = 0; i < bone_names.size(); ++i)
    if (bone_names[i] == name) return i;
  return std::nullopt;
}

std::optional<std::size_t> SkeletonModel::channel_index(std::string_view name) const {
  for (std::size_t i = 0; i < channel_names.size(); ++i)
    if (channel_names[i] == name) return i;
  return std::nullopt;
}

std::array<glm::dvec3, 3> sequence_axes(EulerSequence s) noexcept {
  const glm::dvec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  switch (s) {
    case EulerSequence::xyz: return {x, y, z};
    case EulerSequence::xzy: return {x, z, y};
    case EulerSequence::yxz: return {y, x, z};
    case EulerSequence::yzx: return {y, z, x};
    case EulerSequence::zxy: return {z, x, y};
    case EulerSequence::zyx: return {z, y, x};
    case EulerSequence::xyx: return {x, y, x};
    case EulerSequence::xzx: return {x, z, x};
    case EulerSequence::yxy: return {y, x, y};
    case EulerSequence::yzy: return {y, z, y};
    case EulerSequence::zxz: return {z, x, z};
    case EulerSequence::zyz: return {z, y, z};
  }
  return {x, y, z};
}

namespace {

glm::dquat quat_of(const Frame& f) {
  glm::dquat q = glm::quat_cast(f.rotation());
  q = glm::normalize(q);
  return q.w < 0.0 ? -q : q;
}

}  // namespace

Result<SkeletonModel> build_skeleton_model(std::span<const BoneRest> bones, const RigConfig& rig) {
  const std::string& src = rig.source;
  if (bones.empty()) return fail(ErrorKind::invalid, fmt::format("{}: no bones", src));
  if (bones.size() > kMaxBones)
    return fail(ErrorKind::invalid, fmt::format("{}: {} bones, more than the core's capacity of {}", src, bones.size(), kMaxBones));
  if (rig.channels.size() > kMaxChannels)
    return fail(ErrorKind::invalid, fmt::format("{}: {} channels, more than the core's capacity of {}", src, rig.channels.size(), kMaxChannels));
  if (rig.joints.size() > kMaxJoints)
    return fail(ErrorKind::invalid, fmt::format("{}: {} joints, more than the core's capacity of {}", src, rig.joints.size(), kMaxJoints));

  SkeletonModel m;
  // Order bones parent before child (stable), check names and parents.
  std::map<std::string, std::size_t, std::less<>> given;
  for (std::size_t i = 0; i < bones.size(); ++i) {
    if (!given.emplace(bones[i].name, i).second)
      return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': duplicate bone name", src, bones[i].name));
    if (orthonormality_error(bones[i].frame) > 1e-9)
      return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': frame is not orthonormal and right-handed", src, bones[i].name));
  }
  std::vector<std::size_t> order;
  std::vector<int> state(bones.size(), 0);
  for (std::size_t i = 0; i < bones.size(); ++i) {
    std::vector<std::size_t> chain;
    std::size_t cur = i;
    while (state[cur] == 0) {
      state[cur] = 1;
      chain.push_back(cur);
      if (!bones[cur].parent) break;
      auto it = given.find(*bones[cur].parent);
      if (it == given.end())
        return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': unknown parent '{}'", src, bones[cur].name, *bones[cur].parent));
      cur = it->second;
      if (state[cur] == 1) return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': cyclic parent chain", src, bones[cur].name));
    }
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      state[*it] = 2;
      order.push_back(*it);
    }
  }
  m.bone_count = bones.size();
  for (std::size_t k = 0; k < order.size(); ++k) m.bone_names.push_back(bones[order[k]].name);
  for (std::size_t k = 0; k < order.size(); ++k) {
    const BoneRest& b = bones[order[k]];
    int parent = -1;
    if (b.parent) parent = static_cast<int>(*m.bone_index(*b.parent));
    m.parent[k] = static_cast<std::int16_t>(parent);
    m.rest_world_rotation[k] = quat_of(b.frame);
    m.rest_world_position[k] = b.frame.centre;
    m.inverse_rest_world[k] = glm::inverse(b.frame.transform());
    if (parent < 0) {
      m.rest_local_rotation[k] = m.rest_world_rotation[k];
      m.rest_local_position[k] = b.frame.centre;
    } else {
      const auto p = static_cast<std::size_t>(parent);
      const glm::dquat pinv = glm::conjugate(m.rest_world_rotation[p]);
      m.rest_local_rotation[k] = glm::normalize(pinv * m.rest_world_rotation[k]);
      m.rest_local_position[k] = pinv * (b.frame.centre - m.rest_world_position[p]);
    }
    m.joint_of_bone[k] = -1;
  }

  // Channels.
  m.channel_count = rig.channels.size();
  for (std::size_t c = 0; c < rig.channels.size(); ++c) {
    const auto& ch = rig.channels[c];
    const auto& cal = ch.calibration;
    auto bad = [&](std::string_view what) {
      return fail(ErrorKind::invalid, fmt::format("{}: channel '{}': {}", src, ch.name, what));
    };
    if (ch.name.empty()) return fail(ErrorKind::invalid, fmt::format("{}: channel {} has no name", src, c));
    if (std::find(m.channel_names.begin(), m.channel_names.end(), ch.name) != m.channel_names.end()) return bad("duplicate channel name");
    if (cal.kind != ChannelKind::angle && !(cal.counts_per_rev > 0.0 && std::isfinite(cal.counts_per_rev))) return bad("counts_per_rev must be positive");
    if (!(std::abs(cal.gear_ratio) > 0.0 && std::isfinite(cal.gear_ratio))) return bad("gear_ratio must be non-zero");
    if (cal.direction != 1.0 && cal.direction != -1.0) return bad("direction must be 1 or -1");
    if (!std::isfinite(cal.zero_offset)) return bad("zero_offset must be finite");
    if (cal.kind == ChannelKind::incremental && (cal.counter_bits < 2 || cal.counter_bits > 63)) return bad("counter_bits must be 2..63");
    if (cal.stale_timeout_ns <= 0) return bad("stale timeout must be positive");
    if (cal.filter.kind == FilterKind::lowpass && !(cal.filter.cutoff_hz > 0.0)) return bad("filter cutoff_hz must be positive");
    if (cal.filter.kind == FilterKind::one_euro &&
        (!(cal.filter.min_cutoff_hz > 0.0) || !(cal.filter.d_cutoff_hz > 0.0) || !(cal.filter.beta >= 0.0)))
      return bad("one_euro needs min_cutoff_hz > 0, d_cutoff_hz > 0, beta >= 0");
    m.channels[c] = cal;
    m.channel_names.push_back(ch.name);
  }

  // Joints, their DOFs and the transmission terms.
  std::vector<TransmissionTerm> terms;
  for (std::size_t j = 0; j < rig.joints.size(); ++j) {
    const JointConfig& jc = rig.joints[j];
    auto bad = [&](std::string_view what) {
      return fail(ErrorKind::invalid, fmt::format("{}: joint of bone '{}': {}", src, jc.bone, what));
    };
    auto bi = m.bone_index(jc.bone);
    if (!bi) return bad("no such bone");
    if (m.joint_of_bone[*bi] >= 0) return bad("the bone already has a joint");
    JointDef& d = m.joints[j];
    d.bone = static_cast<std::uint16_t>(*bi);
    d.type = jc.type;
    d.dofs = static_cast<std::uint8_t>(jc.type);
    if (jc.type == JointType::ball) {
      const auto ax = sequence_axes(jc.sequence);
      for (std::size_t k = 0; k < 3; ++k) d.axes[k] = ax[k];
    } else {
      if (jc.axes.size() != d.dofs)
        return bad(fmt::format("a {} joint needs {} axis{}", jc.type == JointType::hinge ? "hinge" : "universal", d.dofs,
                               d.dofs > 1 ? "es" : ""));
      for (std::size_t k = 0; k < d.dofs; ++k) {
        const double len = glm::length(jc.axes[k]);
        if (!(len > 1e-9) || !std::isfinite(len)) return bad(fmt::format("axis {} is zero or not finite", k));
        d.axes[k] = jc.axes[k] / len;
      }
      if (d.dofs == 2 && glm::length(glm::cross(d.axes[0], d.axes[1])) < 1e-6) return bad("the two axes are parallel");
    }
    for (std::size_t k = 0; k < d.dofs; ++k) {
      d.neutral[k] = jc.neutral[k];
      d.lower[k] = jc.lower[k];
      d.upper[k] = jc.upper[k];
      if (!std::isfinite(d.neutral[k]) || std::isnan(d.lower[k]) || std::isnan(d.upper[k]))
        return bad(fmt::format("DOF {}: limits and neutral must be numbers", k));
      if (!(d.lower[k] <= d.upper[k])) return bad(fmt::format("DOF {}: lower limit above upper limit", k));
      if (d.neutral[k] < d.lower[k] || d.neutral[k] > d.upper[k]) return bad(fmt::format("DOF {}: neutral outside the limits", k));
    }
    d.first_dof = static_cast<std::uint16_t>(m.dof_count);
    d.stale = jc.stale;
    d.return_time_ns = std::max<std::int64_t>(jc.return_time_ns, 1);
    for (std::size_t k = 0; k < d.dofs; ++k) m.joint_of_dof[m.dof_count + k] = static_cast<std::uint16_t>(j);
    for (const auto& in : jc.inputs) {
      auto ci = m.channel_index(in.channel);
      if (!ci) return bad(fmt::format("input: unknown channel '{}'", in.channel));
      if (in.dof >= d.dofs) return bad(fmt::format("input from channel '{}': DOF {} of a {}-DOF joint", in.channel, in.dof, d.dofs));
      if (!std::isfinite(in.gain)) return bad(fmt::format("input from channel '{}': gain must be finite", in.channel));
      terms.push_back({static_cast<std::uint16_t>(m.dof_count + in.dof), static_cast<std::uint16_t>(*ci), in.gain});
    }
    m.dof_count += d.dofs;
    m.joint_of_bone[*bi] = static_cast<std::int16_t>(j);
  }
  m.joint_count = rig.joints.size();
  if (terms.size() > kMaxTransmissionTerms)
    return fail(ErrorKind::invalid, fmt::format("{}: {} channel-to-joint terms, more than the capacity of {}", src, terms.size(), kMaxTransmissionTerms));
  std::stable_sort(terms.begin(), terms.end(), [](const auto& a, const auto& b) { return a.dof < b.dof; });
  std::copy(terms.begin(), terms.end(), m.terms.begin());
  m.term_count = terms.size();
  precompute_fast_kinematics(m);
  return m;
}

Result<SkeletonModel> apply_calibration(const SkeletonModel& model, const CalibrationSet& calibration, const std::string& source) {
  SkeletonModel out = model;
  for (const auto& e : calibration.entries) {
    auto ci = out.channel_index(e.channel);
    if (!ci) return fail(ErrorKind::invalid, fmt::format("{}: channel '{}': not a channel of this mannequin", source, e.channel));
    out.channels[*ci].zero_offset = e.zero_offset;
  }
  precompute_fast_kinematics(out);  // the fast path's copy of the zero offsets
  return out;
}

}  // namespace osteon
