#include <osteon/rt_core/rig_config.hpp>

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <toml++/toml.h>

namespace osteon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct Where {
  const std::string& source;
  std::string what;  // "channel 'knee_l'"
  [[nodiscard]] std::unexpected<Error> err(const toml::node* n, std::string_view key, std::string_view msg) const {
    const auto line = n != nullptr ? n->source().begin.line : 0u;
    return fail(ErrorKind::invalid, fmt::format("{}:{}: {}: key '{}': {}", source, line, what, key, msg));
  }
};

Result<double> number(const toml::table& t, std::string_view key, double def, const Where& w) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return def;
  if (auto v = n->value<double>()) {
    if (!std::isfinite(*v)) return w.err(n, key, "must be a finite number");
    return *v;
  }
  return w.err(n, key, "must be a number");
}

Result<std::string> string(const toml::table& t, std::string_view key, std::string_view def, const Where& w,
                           bool required = false) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required) return w.err(&t, key, "missing");
    return std::string(def);
  }
  if (auto v = n->value<std::string>()) return *v;
  return w.err(n, key, "must be a string");
}

Result<std::array<double, 3>> triple_deg(const toml::table& t, std::string_view key, std::size_t n_dofs, double def,
                                         const Where& w) {
  std::array<double, 3> out{def, def, def};
  const toml::node* n = t.get(key);
  if (n == nullptr) return out;
  const toml::array* a = n->as_array();
  if (a == nullptr || a->size() != n_dofs) return w.err(n, key, fmt::format("must be an array of {} numbers (degrees)", n_dofs));
  for (std::size_t i = 0; i < n_dofs; ++i) {
    auto v = (*a)[i].value<double>();
    if (!v || std::isnan(*v)) return w.err(n, key, "must hold numbers (degrees)");
    out[i] = *v * kDeg;
  }
  return out;
}

Result<ChannelConfig> parse_channel(const toml::table& t, std::size_t index, const std::string& src) {
  Where w{src, fmt::format("channels[{}]", index)};
  ChannelConfig c;
  auto name = string(t, "name", "", w, true);
  if (!name) return std::unexpected(name.error());
  c.name = *name;
  w.what = fmt::format("channel '{}'", c.name);
  auto kind = string(t, "kind", "absolute", w);
  if (!kind) return std::unexpected(kind.error());
  auto& cal = c.calibration;
  if (*kind == "absolute") cal.kind = ChannelKind::absolute;
  else if (*kind == "incremental") cal.kind = ChannelKind::incremental;
  else if (*kind == "angle") cal.kind = ChannelKind::angle;
  else return w.err(t.get("kind"), "kind", "must be \"absolute\", \"incremental\" or \"angle\"");
  auto cpr = number(t, "counts_per_rev", 4096.0, w);
  auto gear = number(t, "gear_ratio", 1.0, w);
  auto dir = number(t, "direction", 1.0, w);
  auto zero = number(t, "zero_offset", 0.0, w);
  auto bits = number(t, "counter_bits", 32.0, w);
  auto stale = number(t, "stale_timeout_ms", 50.0, w);
  for (auto* r : {&cpr, &gear, &dir, &zero, &bits, &stale})
    if (!*r) return std::unexpected(r->error());
  if (!(*cpr > 0.0)) return w.err(t.get("counts_per_rev"), "counts_per_rev", "must be positive");
  if (*gear == 0.0) return w.err(t.get("gear_ratio"), "gear_ratio", "must not be zero");
  if (*dir != 1.0 && *dir != -1.0) return w.err(t.get("direction"), "direction", "must be 1 or -1");
  if (*bits < 2 || *bits > 63 || std::floor(*bits) != *bits) return w.err(t.get("counter_bits"), "counter_bits", "must be an integer 2..63");
  if (!(*stale > 0.0)) return w.err(t.get("stale_timeout_ms"), "stale_timeout_ms", "must be positive");
  cal.counts_per_rev = *cpr;
  cal.gear_ratio = *gear;
  cal.direction = *dir;
  cal.zero_offset = *zero;
  cal.counter_bits = static_cast<unsigned>(*bits);
  cal.stale_timeout_ns = static_cast<std::int64_t>(*stale * 1e6);
  if (const toml::node* f = t.get("filter")) {
    const toml::table* ft = f->as_table();
    if (ft == nullptr) return w.err(f, "filter", "must be a table such as { kind = \"lowpass\", cutoff_hz = 20 }");
    auto fk = string(*ft, "kind", "none", w);
    if (!fk) return std::unexpected(fk.error());
    if (*fk == "none") cal.filter.kind = FilterKind::none;
    else if (*fk == "lowpass") cal.filter.kind = FilterKind::lowpass;
    else if (*fk == "one_euro") cal.filter.kind = FilterKind::one_euro;
    else return w.err(f, "filter.kind", "must be \"none\", \"lowpass\" or \"one_euro\"");
    auto cutoff = number(*ft, "cutoff_hz", 10.0, w);
    auto minc = number(*ft, "min_cutoff_hz", 1.0, w);
    auto beta = number(*ft, "beta", 0.0, w);
    auto dc = number(*ft, "d_cutoff_hz", 1.0, w);
    for (auto* r : {&cutoff, &minc, &beta, &dc})
      if (!*r) return std::unexpected(r->error());
    if (!(*cutoff > 0.0) || !(*minc > 0.0) || !(*dc > 0.0) || *beta < 0.0)
      return w.err(f, "filter", "cutoffs must be positive and beta non-negative");
    cal.filter.cutoff_hz = *cutoff;
    cal.filter.min_cutoff_hz = *minc;
    cal.filter.beta = *beta;
    cal.filter.d_cutoff_hz = *dc;
  }
  return c;
}

Result<JointConfig> parse_joint(const toml::table& t, std::size_t index, const std::string& src) {
  Where w{src, fmt::format("joints[{}]", index)};
  JointConfig j;
  auto bone = string(t, "bone", "", w, true);
  if (!bone) return std::unexpected(bone.error());
  j.bone = *bone;
  w.what = fmt::format("joint of bone '{}'", j.bone);
  auto type = string(t, "type", "", w, true);
  if (!type) return std::unexpected(type.error());
  if (*type == "hinge") j.type = JointType::hinge;
  else if (*type == "universal") j.type = JointType::universal;
  else if (*type == "ball") j.type = JointType::ball;
  else return w.err(t.get("type"), "type", "must be \"hinge\", \"universal\" or \"ball\"");
  const std::size_t n = static_cast<std::size_t>(j.type);
  if (j.type == JointType::ball) {
    auto seq = string(t, "sequence", "zxy", w);
    if (!seq) return std::unexpected(seq.error());
    static constexpr std::pair<std::string_view, EulerSequence> kSeq[] = {
        {"xyz", EulerSequence::xyz}, {"xzy", EulerSequence::xzy}, {"yxz", EulerSequence::yxz},
        {"yzx", EulerSequence::yzx}, {"zxy", EulerSequence::zxy}, {"zyx", EulerSequence::zyx},
        {"xyx", EulerSequence::xyx}, {"xzx", EulerSequence::xzx}, {"yxy", EulerSequence::yxy},
        {"yzy", EulerSequence::yzy}, {"zxz", EulerSequence::zxz}, {"zyz", EulerSequence::zyz}};
    bool found = false;
    for (const auto& [name, value] : kSeq)
      if (*seq == name) {
        j.sequence = value;
        found = true;
      }
    if (!found) return w.err(t.get("sequence"), "sequence", "must be a Cardan (xyz, zxy, ...) or Euler (zxz, ...) sequence");
  } else {
    const toml::node* an = t.get("axes");
    const toml::array* axes = an != nullptr ? an->as_array() : nullptr;
    if (axes == nullptr || axes->size() != n)
      return w.err(an != nullptr ? an : &t, "axes", fmt::format("must be an array of {} axis vectors [x, y, z] in the bone's frame", n));
    for (const auto& a : *axes) {
      const toml::array* v = a.as_array();
      if (v == nullptr || v->size() != 3) return w.err(&a, "axes", "each axis must be [x, y, z]");
      glm::dvec3 axis;
      for (int k = 0; k < 3; ++k) {
        auto c = (*v)[static_cast<std::size_t>(k)].value<double>();
        if (!c || !std::isfinite(*c)) return w.err(&a, "axes", "axis components must be finite numbers");
        axis[k] = *c;
      }
      j.axes.push_back(axis);
    }
  }
  auto neutral = triple_deg(t, "neutral_deg", n, 0.0, w);
  auto lower = triple_deg(t, "lower_deg", n, -1e9, w);
  auto upper = triple_deg(t, "upper_deg", n, 1e9, w);
  for (auto* r : {&neutral, &lower, &upper})
    if (!*r) return std::unexpected(r->error());
  j.neutral = *neutral;
  j.lower = *lower;
  j.upper = *upper;
  auto stale = string(t, "stale", "hold", w);
  if (!stale) return std::unexpected(stale.error());
  if (*stale == "hold") j.stale = StalePolicy::hold;
  else if (*stale == "neutral") j.stale = StalePolicy::neutral;
  else return w.err(t.get("stale"), "stale", "must be \"hold\" or \"neutral\"");
  auto ret = number(t, "return_time_ms", 500.0, w);
  if (!ret) return std::unexpected(ret.error());
  if (!(*ret > 0.0)) return w.err(t.get("return_time_ms"), "return_time_ms", "must be positive");
  j.return_time_ns = static_cast<std::int64_t>(*ret * 1e6);
  if (const toml::node* in = t.get("inputs")) {
    const toml::array* a = in->as_array();
    if (a == nullptr) return w.err(in, "inputs", "must be an array of { channel = \"...\", dof = 0, gain = 1.0 }");
    for (const auto& e : *a) {
      const toml::table* et = e.as_table();
      if (et == nullptr) return w.err(&e, "inputs", "entries must be tables { channel = \"...\", dof = 0, gain = 1.0 }");
      JointInput ji;
      auto ch = string(*et, "channel", "", w, true);
      if (!ch) return std::unexpected(ch.error());
      ji.channel = *ch;
      auto dof = number(*et, "dof", 0.0, w);
      auto gain = number(*et, "gain", 1.0, w);
      if (!dof) return std::unexpected(dof.error());
      if (!gain) return std::unexpected(gain.error());
      if (*dof < 0 || *dof >= static_cast<double>(n) || std::floor(*dof) != *dof)
        return w.err(&e, "inputs.dof", fmt::format("must be an integer 0..{}", n - 1));
      ji.dof = static_cast<std::size_t>(*dof);
      ji.gain = *gain;
      j.inputs.push_back(ji);
    }
  }
  return j;
}

}  // namespace

Result<RigConfig> parse_rig_config(std::string_view text, const std::string& source) {
  toml::table doc;
  try {
    doc = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    return fail(ErrorKind::parse, fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
  RigConfig rig;
  rig.source = source;
  if (const toml::node* ch = doc.get("channels")) {
    const toml::array* a = ch->as_array();
    if (a == nullptr) return fail(ErrorKind::invalid, fmt::format("{}:{}: key 'channels' must be an array of tables ([[channels]])", source, ch->source().begin.line));
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::table* t = (*a)[i].as_table();
      if (t == nullptr) return fail(ErrorKind::invalid, fmt::format("{}: channels[{}] must be a table", source, i));
      auto c = parse_channel(*t, i, source);
      if (!c) return std::unexpected(c.error());
      rig.channels.push_back(std::move(*c));
    }
  }
  if (const toml::node* jn = doc.get("joints")) {
    const toml::array* a = jn->as_array();
    if (a == nullptr) return fail(ErrorKind::invalid, fmt::format("{}:{}: key 'joints' must be an array of tables ([[joints]])", source, jn->source().begin.line));
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::table* t = (*a)[i].as_table();
      if (t == nullptr) return fail(ErrorKind::invalid, fmt::format("{}: joints[{}] must be a table", source, i));
      auto j = parse_joint(*t, i, source);
      if (!j) return std::unexpected(j.error());
      rig.joints.push_back(std::move(*j));
    }
  }
  return rig;
}

Result<RigConfig> load_rig_config(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot read config", path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_rig_config(ss.str(), path.string());
}

}  // namespace osteon
