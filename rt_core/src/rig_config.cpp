#include <osteon/rt_core/rig_config.hpp>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <numbers>
#include <sstream>
#include <toml++/toml.h>

namespace osteon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string file_of(const toml::node* n, const std::string& fallback) {
  return n != nullptr && n->source().path ? *n->source().path : fallback;
}

struct Where {
  const std::string& source;
  std::string what;  // "channel 'knee_l'"
  std::string channel;
  std::string bone;
  [[nodiscard]] std::unexpected<Error> err(const toml::node* n, std::string_view key, std::string_view msg) const {
    const std::size_t line = n != nullptr ? static_cast<std::size_t>(n->source().begin.line) : 0u;
    Error e{ErrorKind::invalid, {}};
    e.file = file_of(n, source);
    e.line = line;
    e.key = std::string(key);
    e.channel = channel;
    e.bone = bone;
    e.message = fmt::format("{}:{}: {}: key '{}': {}", e.file, line, what, key, msg);
    return std::unexpected(std::move(e));
  }
};

// A channel's tables, first wins: its own, its template, its file's defaults, the including
// files' defaults.
struct Layered {
  std::vector<const toml::table*> layers;
  [[nodiscard]] const toml::node* get(std::string_view key) const {
    for (const auto* l : layers)
      if (const toml::node* n = l->get(key)) return n;
    return nullptr;
  }
  [[nodiscard]] toml::node_view<const toml::node> operator[](std::string_view key) const {
    return toml::node_view<const toml::node>(get(key));
  }
};
const toml::node* self(const toml::table& t) { return &t; }
const toml::node* self(const Layered& t) { return t.layers.front(); }

template <class T>
Result<double> number(const T& t, std::string_view key, double def, const Where& w) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return def;
  if (auto v = n->value<double>()) {
    if (!std::isfinite(*v)) return w.err(n, key, "must be a finite number");
    return *v;
  }
  return w.err(n, key, "must be a number");
}

template <class T>
Result<std::string> string(const T& t, std::string_view key, std::string_view def, const Where& w,
                           bool required = false) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required) return w.err(self(t), key, "missing");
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

Result<ChannelConfig> parse_channel(const Layered& t, std::size_t index, const std::string& src) {
  Where w{src, fmt::format("channels[{}]", index), {}, {}};
  ChannelConfig c;
  auto name = string(t, "name", "", w, true);
  if (!name) return std::unexpected(name.error());
  c.name = *name;
  w.what = fmt::format("channel '{}'", c.name);
  w.channel = c.name;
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
  Where w{src, fmt::format("joints[{}]", index), {}, {}};
  JointConfig j;
  auto bone = string(t, "bone", "", w, true);
  if (!bone) return std::unexpected(bone.error());
  j.bone = *bone;
  w.what = fmt::format("joint of bone '{}'", j.bone);
  w.bone = j.bone;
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

Error at(ErrorKind kind, const toml::node* n, const std::string& fallback, std::string key, std::string msg) {
  Error e{kind, {}};
  e.file = file_of(n, fallback);
  e.line = n != nullptr ? static_cast<std::size_t>(n->source().begin.line) : 0u;
  e.key = std::move(key);
  e.message = fmt::format("{}:{}: key '{}': {}", e.file, e.line, e.key, msg);
  return e;
}

struct Entry {
  std::string name;            // channel name / joint bone (empty: missing, reported by the parser)
  const toml::table* doc;      // the file it comes from
  Layered t;
};

struct Resolver {
  const RigIncludeOptions& o;
  RigParse& res;
  std::vector<std::unique_ptr<toml::table>> keep;  // the included documents (the entries point into them)
  std::vector<Entry> channels, joints;
  std::vector<std::pair<std::string, const toml::table*>> templates;

  std::optional<std::filesystem::path> locate(const std::string& p, const std::filesystem::path& base,
                                              std::vector<std::string>& tried) const {
    std::vector<std::filesystem::path> candidates;
    if (std::filesystem::path(p).is_absolute()) {
      candidates.emplace_back(p);
    } else {
      candidates.push_back(base / p);
      for (const auto& d : o.search_dirs) candidates.push_back(d / p);
    }
    for (const auto& c : candidates) {
      std::error_code ec;
      if (std::filesystem::is_regular_file(c, ec)) return c;
      tried.push_back(c.string());
    }
    return std::nullopt;
  }

  void include(const toml::node& rn, const std::string& source, const std::filesystem::path& base, int depth) {
    auto r = rn.value<std::string>();
    if (!r) {
      res.errors.push_back(at(ErrorKind::invalid, &rn, source, "rig", "must be \"builtin\" or the path of a rig file"));
      return;
    }
    if (depth > 8) {
      res.errors.push_back(at(ErrorKind::invalid, &rn, source, "rig", "includes nest more than 8 deep (a cycle?)"));
      return;
    }
    std::string text;
    std::string inc;
    std::filesystem::path inc_base = base;
    if (*r == "builtin") {
      if (o.builtin_text.empty()) {
        res.errors.push_back(at(ErrorKind::invalid, &rn, source, "rig", "the built-in rig is not available here"));
        return;
      }
      text = std::string(o.builtin_text);
      inc = "<builtin rig>";
    } else {
      std::vector<std::string> tried;
      auto found = locate(*r, base, tried);
      if (!found) {
        res.errors.push_back(at(ErrorKind::io, &rn, source, "rig",
                                fmt::format("'{}' not found (looked for {})", *r, fmt::join(tried, ", "))));
        return;
      }
      std::ifstream in(*found, std::ios::binary);
      std::ostringstream ss;
      ss << in.rdbuf();
      if (!in) {
        res.errors.push_back(at(ErrorKind::io, &rn, source, "rig", fmt::format("{}: cannot read", found->string())));
        return;
      }
      text = ss.str();
      inc = found->string();
      inc_base = found->parent_path();
    }
    try {
      keep.push_back(std::make_unique<toml::table>(toml::parse(text, inc)));
    } catch (const toml::parse_error& e) {
      Error err{ErrorKind::parse, fmt::format("{}:{}: {}", inc, e.source().begin.line, e.description())};
      err.file = inc;
      err.line = static_cast<std::size_t>(e.source().begin.line);
      res.errors.push_back(std::move(err));
      return;
    }
    const toml::table& doc = *keep.back();
    resolve(doc, inc, inc_base, depth + 1);
  }

  const toml::array* array_of(const toml::table& doc, std::string_view key, const std::string& source) {
    const toml::node* n = doc.get(key);
    if (n == nullptr) return nullptr;
    if (const toml::array* a = n->as_array()) return a;
    res.errors.push_back(at(ErrorKind::invalid, n, source, std::string(key),
                            fmt::format("must be an array of tables ([[{}]])", key)));
    return nullptr;
  }

  // Appends (or replaces, when it comes from an included file) the entry of the same name.
  void add(std::vector<Entry>& list, Entry e, std::string_view what, const std::string& source) {
    if (!e.name.empty())
      for (auto& old : list)
        if (old.name == e.name && old.doc != e.doc) {
          const toml::node* n = e.t.layers.front();
          res.overrides.push_back({fmt::format("{} '{}'", what, e.name), file_of(n, source),
                                   static_cast<std::size_t>(n->source().begin.line)});
          old = std::move(e);
          return;
        }
    list.push_back(std::move(e));
  }

  void resolve(const toml::table& doc, const std::string& source, const std::filesystem::path& base, int depth) {
    if (const toml::node* rn = doc.get("rig")) include(*rn, source, base, depth);
    const toml::table* defaults = nullptr;
    if (const toml::node* dn = doc.get("channel_defaults")) {
      defaults = dn->as_table();
      if (defaults == nullptr)
        res.errors.push_back(at(ErrorKind::invalid, dn, source, "channel_defaults", "must be a table ([channel_defaults])"));
      else if (defaults->get("name") != nullptr)
        res.errors.push_back(at(ErrorKind::invalid, defaults->get("name"), source, "channel_defaults.name", "a default cannot name a channel"));
    }
    if (const toml::node* tn = doc.get("channel_templates")) {
      if (const toml::table* tt = tn->as_table()) {
        for (const auto& [k, v] : *tt) {
          if (const toml::table* one = v.as_table())
            templates.emplace_back(std::string(k.str()), one);
          else
            res.errors.push_back(at(ErrorKind::invalid, &v, source, fmt::format("channel_templates.{}", k.str()),
                                    "must be a table ([channel_templates.NAME])"));
        }
      } else {
        res.errors.push_back(at(ErrorKind::invalid, tn, source, "channel_templates", "must be a table of tables ([channel_templates.NAME])"));
      }
    }
    if (defaults != nullptr)  // the included channels take this file's defaults last
      for (auto& e : channels) e.t.layers.push_back(defaults);
    if (const toml::array* a = array_of(doc, "channels", source)) {
      for (std::size_t i = 0; i < a->size(); ++i) {
        const toml::table* t = (*a)[i].as_table();
        if (t == nullptr) {
          res.errors.push_back(at(ErrorKind::invalid, &(*a)[i], source, fmt::format("channels[{}]", i), "must be a table"));
          continue;
        }
        Entry e{(*t)["name"].value_or(std::string()), &doc, Layered{{t}}};
        if (const toml::node* tn = t->get("template")) {
          const auto name = tn->value<std::string>();
          const toml::table* found = nullptr;
          for (auto it = templates.rbegin(); it != templates.rend() && name; ++it)
            if (it->first == *name) {
              found = it->second;
              break;
            }
          if (found != nullptr) {
            e.t.layers.push_back(found);
          } else {
            Error err = at(ErrorKind::invalid, tn, source, "template",
                           name ? fmt::format("no [channel_templates.{}]", *name) : std::string("must be a template name"));
            err.channel = e.name;
            err.message = fmt::format("{}:{}: channel '{}': key 'template': {}", err.file, err.line, e.name,
                                      name ? fmt::format("no [channel_templates.{}]", *name) : std::string("must be a template name"));
            res.errors.push_back(std::move(err));
          }
        }
        if (defaults != nullptr) e.t.layers.push_back(defaults);
        add(channels, std::move(e), "channel", source);
      }
    }
    if (const toml::array* a = array_of(doc, "joints", source)) {
      for (std::size_t i = 0; i < a->size(); ++i) {
        const toml::table* t = (*a)[i].as_table();
        if (t == nullptr) {
          res.errors.push_back(at(ErrorKind::invalid, &(*a)[i], source, fmt::format("joints[{}]", i), "must be a table"));
          continue;
        }
        add(joints, Entry{(*t)["bone"].value_or(std::string()), &doc, Layered{{t}}}, "joint of bone", source);
      }
    }
  }
};

toml::table flatten(const Layered& l) {
  toml::table out;
  for (const auto* layer : l.layers)
    for (const auto& [k, v] : *layer)
      if (k.str() != "template" && !out.contains(k.str())) out.insert(k, v);
  return out;
}

}  // namespace

RigParse parse_rig_config_all(std::string_view text, const std::string& source, const RigIncludeOptions& options) {
  RigParse res;
  res.rig.source = source;
  toml::table doc;
  try {
    doc = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    Error err{ErrorKind::parse, fmt::format("{}:{}: {}", source, e.source().begin.line, e.description())};
    err.file = source;
    err.line = static_cast<std::size_t>(e.source().begin.line);
    res.errors.push_back(std::move(err));
    return res;
  }
  Resolver r{options, res, {}, {}, {}, {}};
  r.resolve(doc, source, options.base_dir, 0);
  toml::array channels, joints;
  for (std::size_t i = 0; i < r.channels.size(); ++i) {
    auto c = parse_channel(r.channels[i].t, i, source);
    if (!c) {
      res.errors.push_back(std::move(c.error()));
      continue;
    }
    res.rig.channels.push_back(std::move(*c));
    channels.push_back(flatten(r.channels[i].t));
  }
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    auto j = parse_joint(*r.joints[i].t.layers.front(), i, source);
    if (!j) {
      res.errors.push_back(std::move(j.error()));
      continue;
    }
    res.rig.joints.push_back(std::move(*j));
    joints.push_back(flatten(r.joints[i].t));
  }
  toml::table out;
  if (!channels.empty()) out.insert("channels", std::move(channels));
  if (!joints.empty()) out.insert("joints", std::move(joints));
  std::ostringstream ss;
  ss << toml::toml_formatter(out, toml::toml_formatter::default_flags & ~toml::format_flags::allow_literal_strings);
  res.resolved_toml = ss.str();
  return res;
}

Result<RigConfig> parse_rig_config(std::string_view text, const std::string& source) {
  RigParse r = parse_rig_config_all(text, source, {});
  if (!r.errors.empty()) return std::unexpected(std::move(r.errors.front()));
  return std::move(r.rig);
}

Result<RigConfig> load_rig_config(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot read config", path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  // A `rig = "PATH"` include resolves against the file's folder (`rig = "builtin"`: the bridge's
  // parse_mannequin, which has the built-in rig).
  RigIncludeOptions o;
  o.base_dir = path.parent_path();
  RigParse r = parse_rig_config_all(ss.str(), path.string(), o);
  if (!r.errors.empty()) return std::unexpected(std::move(r.errors.front()));
  return std::move(r.rig);
}

}  // namespace osteon
