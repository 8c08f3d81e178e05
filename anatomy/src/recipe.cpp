#include <osteon/anatomy/recipe.hpp>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace osteon {

char axis_name(Axis a) noexcept { return a == Axis::x ? 'x' : (a == Axis::y ? 'y' : 'z'); }

const std::vector<std::string>& BoneRecipe::secondary_from() const noexcept {
  return (side == Side::right && secondary.reverse_on_right) ? secondary.to : secondary.from;
}
const std::vector<std::string>& BoneRecipe::secondary_to() const noexcept {
  return (side == Side::right && secondary.reverse_on_right) ? secondary.from : secondary.to;
}

namespace {
using nlohmann::json;

struct Ctx {
  const std::string& source;
  std::string bone;  // as written (template name) for messages
  [[nodiscard]] std::unexpected<Error> err(std::string_view key, std::string_view what) const {
    return fail(ErrorKind::invalid,
                fmt::format("{}: bone '{}': key '{}': {}", source, bone, key, what));
  }
};

std::string substitute(std::string s, std::string_view side) {
  const std::string_view token = "{side}";
  for (std::size_t p = s.find(token); p != std::string::npos; p = s.find(token, p + side.size()))
    s.replace(p, token.size(), side);
  return s;
}

Result<Axis> parse_axis(const json& v, const Ctx& c, std::string_view key) {
  if (v.is_string()) {
    const auto s = v.get<std::string>();
    if (s == "x") return Axis::x;
    if (s == "y") return Axis::y;
    if (s == "z") return Axis::z;
  }
  return c.err(key, "must be \"x\", \"y\" or \"z\"");
}

Result<std::vector<std::string>> parse_names(const json& v, const Ctx& c, std::string_view key,
                                             std::string_view side) {
  std::vector<std::string> out;
  if (v.is_string()) {
    out.push_back(substitute(v.get<std::string>(), side));
  } else if (v.is_array() && !v.empty()) {
    for (const auto& e : v) {
      if (!e.is_string() || e.get<std::string>().empty()) return c.err(key, "entries must be non-empty strings");
      out.push_back(substitute(e.get<std::string>(), side));
    }
  } else {
    return c.err(key, "must be a name or a non-empty array of names");
  }
  return out;
}

const json* member(const json& obj, std::string_view key) {
  auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

Result<BoneRecipe> parse_bone(const json& b, const Ctx& c, std::string_view side_token, Side side) {
  BoneRecipe r;
  r.side = side;
  r.name = substitute(b.at("name").get<std::string>(), side_token);

  const json* parent = member(b, "parent");
  if (parent == nullptr) return c.err("parent", "missing (use null for the root)");
  if (parent->is_string()) {
    r.parent = substitute(parent->get<std::string>(), side_token);
  } else if (!parent->is_null()) {
    return c.err("parent", "must be a bone name or null");
  }

  const json* centre = member(b, "centre");
  if (centre == nullptr || !centre->is_object() || centre->size() != 1)
    return c.err("centre", "must be {\"barycentre\": [regions]} or {\"sphere_fit\": [regions]}");
  if (const json* v = member(*centre, "barycentre")) {
    r.centre.kind = CentreKind::barycentre;
    auto n = parse_names(*v, c, "centre.barycentre", side_token);
    if (!n) return std::unexpected(n.error());
    r.centre.regions = std::move(*n);
  } else if (const json* s = member(*centre, "sphere_fit")) {
    r.centre.kind = CentreKind::sphere_fit;
    auto n = parse_names(*s, c, "centre.sphere_fit", side_token);
    if (!n) return std::unexpected(n.error());
    r.centre.regions = std::move(*n);
  } else {
    return c.err("centre", "must be {\"barycentre\": [regions]} or {\"sphere_fit\": [regions]}");
  }

  const json* primary = member(b, "primary");
  if (primary == nullptr || !primary->is_object()) return c.err("primary", "missing or not an object");
  const json* pa = member(*primary, "axis");
  if (pa == nullptr) return c.err("primary.axis", "missing");
  auto pax = parse_axis(*pa, c, "primary.axis");
  if (!pax) return std::unexpected(pax.error());
  r.primary_axis = *pax;
  const json* to = member(*primary, "to");
  if (to == nullptr || !to->is_object() || to->size() != 1)
    return c.err("primary.to", "must be {\"bone\": name}, {\"midpoint\": [bones]} or {\"barycentre\": [regions]}");
  if (const json* v = member(*to, "bone")) {
    if (!v->is_string()) return c.err("primary.to.bone", "must be a bone name");
    r.primary_target.kind = TargetKind::bone;
    r.primary_target.names = {substitute(v->get<std::string>(), side_token)};
  } else if (const json* m = member(*to, "midpoint")) {
    r.primary_target.kind = TargetKind::midpoint;
    auto n = parse_names(*m, c, "primary.to.midpoint", side_token);
    if (!n) return std::unexpected(n.error());
    if (n->size() < 2) return c.err("primary.to.midpoint", "needs at least two bones");
    r.primary_target.names = std::move(*n);
  } else if (const json* bc = member(*to, "barycentre")) {
    r.primary_target.kind = TargetKind::barycentre;
    auto n = parse_names(*bc, c, "primary.to.barycentre", side_token);
    if (!n) return std::unexpected(n.error());
    r.primary_target.names = std::move(*n);
  } else {
    return c.err("primary.to", "must be {\"bone\": name}, {\"midpoint\": [bones]} or {\"barycentre\": [regions]}");
  }

  const json* sec = member(b, "secondary");
  if (sec == nullptr || !sec->is_object()) return c.err("secondary", "missing or not an object");
  const json* sa = member(*sec, "axis");
  if (sa == nullptr) return c.err("secondary.axis", "missing");
  auto sax = parse_axis(*sa, c, "secondary.axis");
  if (!sax) return std::unexpected(sax.error());
  r.secondary.axis = *sax;
  const json* from = member(*sec, "from");
  const json* sto = member(*sec, "to");
  if (from == nullptr) return c.err("secondary.from", "missing");
  if (sto == nullptr) return c.err("secondary.to", "missing");
  auto f = parse_names(*from, c, "secondary.from", side_token);
  if (!f) return std::unexpected(f.error());
  auto t = parse_names(*sto, c, "secondary.to", side_token);
  if (!t) return std::unexpected(t.error());
  r.secondary.from = std::move(*f);
  r.secondary.to = std::move(*t);
  if (const json* onr = member(*sec, "on_right")) {
    if (!onr->is_string() || (onr->get<std::string>() != "reverse" && onr->get<std::string>() != "same"))
      return c.err("secondary.on_right", "must be \"same\" or \"reverse\"");
    r.secondary.reverse_on_right = onr->get<std::string>() == "reverse";
  }

  const json* cross = member(b, "cross");
  if (cross == nullptr) return c.err("cross", "missing");
  auto cax = parse_axis(*cross, c, "cross");
  if (!cax) return std::unexpected(cax.error());
  r.cross = *cax;
  if (r.primary_axis == r.secondary.axis || r.cross == r.primary_axis || r.cross == r.secondary.axis)
    return c.err("cross", "primary, secondary and cross axes must be x, y and z in some order");

  if (const json* s = member(b, "side"); s != nullptr && side_token.empty()) {
    const auto v = s->is_string() ? s->get<std::string>() : std::string();
    if (v == "left") r.side = Side::left;
    else if (v == "right") r.side = Side::right;
    else if (v == "none") r.side = Side::none;
    else return c.err("side", "must be \"left\", \"right\" or \"none\"");
  }
  if (const json* rb = member(b, "robust")) {
    if (!rb->is_boolean()) return c.err("robust", "must be true or false");
    r.robust = rb->get<bool>();
  }
  return r;
}

Result<Recipe> parse_recipe_json(const json& doc, const std::string& source) {
  if (!doc.is_object()) return fail(ErrorKind::parse, fmt::format("{}: recipe must be a JSON object", source));
  const json* f = member(doc, "format");
  if (f == nullptr || !f->is_string() || f->get<std::string>() != kRecipeFormat)
    return fail(ErrorKind::invalid, fmt::format("{}: key 'format' must be \"{}\"", source, kRecipeFormat));
  Recipe recipe;
  recipe.source = source;
  if (const json* sf = member(doc, "sphere_fit")) {
    const json* m = sf->is_object() ? member(*sf, "min_cap_half_angle_deg") : nullptr;
    if (m != nullptr) {
      if (!m->is_number() || m->get<double>() < 0.0 || m->get<double>() > 180.0)
        return fail(ErrorKind::invalid, fmt::format("{}: key 'sphere_fit.min_cap_half_angle_deg' must be a number in [0, 180]", source));
      recipe.min_cap_half_angle_deg = m->get<double>();
    }
  }
  if (const json* m = member(doc, "min_secondary_angle_deg")) {
    if (!m->is_number() || m->get<double>() < 0.0 || m->get<double>() >= 90.0)
      return fail(ErrorKind::invalid, fmt::format("{}: key 'min_secondary_angle_deg' must be a number in [0, 90)", source));
    recipe.min_secondary_angle_deg = m->get<double>();
  }
  const json* bones = member(doc, "bones");
  if (bones == nullptr || !bones->is_array() || bones->empty())
    return fail(ErrorKind::invalid, fmt::format("{}: key 'bones' must be a non-empty array", source));

  std::vector<BoneRecipe> parsed;
  for (std::size_t i = 0; i < bones->size(); ++i) {
    const json& b = (*bones)[i];
    if (!b.is_object() || !b.contains("name") || !b["name"].is_string() || b["name"].get<std::string>().empty())
      return fail(ErrorKind::invalid, fmt::format("{}: bones[{}]: key 'name' must be a non-empty string", source, i));
    Ctx ctx{source, b["name"].get<std::string>()};
    if (const json* sides = member(b, "sides")) {
      if (!sides->is_array() || sides->empty()) return ctx.err("sides", "must be an array of \"l\"/\"r\"");
      if (ctx.bone.find("{side}") == std::string::npos)
        return ctx.err("name", "a sided bone's name must contain {side}");
      for (const auto& s : *sides) {
        const std::string tok = s.is_string() ? s.get<std::string>() : std::string();
        if (tok != "l" && tok != "r") return ctx.err("sides", "entries must be \"l\" or \"r\"");
        const Ctx sided{source, substitute(ctx.bone, tok)};
        auto r = parse_bone(b, sided, tok, tok == "l" ? Side::left : Side::right);
        if (!r) return std::unexpected(r.error());
        parsed.push_back(std::move(*r));
      }
    } else {
      auto r = parse_bone(b, ctx, "", Side::none);
      if (!r) return std::unexpected(r.error());
      parsed.push_back(std::move(*r));
    }
  }

  // Names unique; parents and target bones known; parent graph acyclic.
  std::map<std::string, std::size_t, std::less<>> index;
  for (std::size_t i = 0; i < parsed.size(); ++i) {
    if (!index.emplace(parsed[i].name, i).second)
      return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': duplicate bone name", source, parsed[i].name));
  }
  for (const auto& b : parsed) {
    if (b.parent && !index.contains(*b.parent))
      return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': key 'parent': unknown bone '{}'", source, b.name, *b.parent));
    if (b.parent && *b.parent == b.name)
      return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': key 'parent': a bone cannot be its own parent", source, b.name));
    if (b.primary_target.kind != TargetKind::barycentre) {
      for (const auto& t : b.primary_target.names) {
        if (!index.contains(t))
          return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': key 'primary.to': unknown bone '{}'", source, b.name, t));
        if (t == b.name && b.primary_target.kind == TargetKind::bone)
          return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': key 'primary.to': a bone cannot point at itself", source, b.name));
      }
    }
  }
  // Stable topological order: parents before children, otherwise as written.
  std::vector<int> state(parsed.size(), 0);  // 0 new, 1 on stack, 2 done
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < parsed.size(); ++i) {
    // Walk up the parent chain iteratively.
    std::vector<std::size_t> chain;
    std::size_t cur = i;
    while (state[cur] == 0) {
      state[cur] = 1;
      chain.push_back(cur);
      const auto& parent = parsed[cur].parent;
      if (!parent) break;
      cur = index.find(*parent)->second;
      if (state[cur] == 1)
        return fail(ErrorKind::invalid, fmt::format("{}: bone '{}': key 'parent': cyclic parent chain", source, parsed[cur].name));
    }
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      state[*it] = 2;
      order.push_back(*it);
    }
  }
  for (auto i : order) recipe.bones.push_back(std::move(parsed[i]));
  return recipe;
}

}  // namespace

Result<Recipe> parse_recipe(std::string_view text, const std::string& source) {
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {  // parse_error, and out_of_range for number overflow
    return fail(ErrorKind::parse, fmt::format("{}: malformed JSON: {}", source, e.what()));
  }
  try {
    return parse_recipe_json(doc, source);
  } catch (const json::exception& e) {  // a type mismatch we did not anticipate
    return fail(ErrorKind::invalid, fmt::format("{}: {}", source, e.what()));
  }
}

Result<Recipe> load_recipe(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot read recipe", path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_recipe(ss.str(), path.string());
}

const Recipe& builtin_recipe() {
  static const Recipe recipe = [] {
    auto r = parse_recipe(builtin_recipe_text(), "<builtin recipe>");
    if (!r) std::abort();  // the embedded recipe is tested; this cannot fail at run time
    return std::move(*r);
  }();
  return recipe;
}

}  // namespace osteon
