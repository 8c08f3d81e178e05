// The frames as an SVG figure, written by hand (plain XML text).
#include <osteon/viz/figure.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace osteon {

namespace {

std::string xml_escape(std::string_view s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// One orthographic view: world point -> screen (SVG y grows downwards).
struct View {
  const char* id;
  const char* title;
  glm::dvec3 right;  // world direction drawn to screen right
  double min_right = 0.0;
  double x0 = 0.0, y0 = 0.0;  // screen position of (min_right, max_y)
  double max_y = 0.0, scale = 1.0;
  [[nodiscard]] glm::dvec2 project(const glm::dvec3& p) const {
    return {x0 + (glm::dot(p, right) - min_right) * scale, y0 + (max_y - p.y) * scale};
  }
};

// Arrow length: 40% of the distance to the nearest child (else to the parent), kept within
// 3% to 8% of the model's height so that every arrow is visible and none crosses the figure.
double arrow_length(const std::vector<BoneFrame>& frames, std::size_t b, double height) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& f : frames)
    if (f.parent_index == static_cast<int>(b)) d = std::min(d, glm::length(f.frame.centre - frames[b].frame.centre));
  if (!std::isfinite(d) && frames[b].parent_index >= 0)
    d = glm::length(frames[static_cast<std::size_t>(frames[b].parent_index)].frame.centre - frames[b].frame.centre);
  if (!std::isfinite(d)) d = 0.0;
  return std::clamp(0.4 * d, 0.03 * height, 0.08 * height);
}

}  // namespace

std::string frames_svg(const Anatomy& anatomy, const std::vector<BoneFrame>& frames, const FigureOptions& options) {
  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  const auto grow = [&](const glm::dvec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  };
  for (const auto& v : anatomy.mesh.vertices) grow(v);
  for (const auto& f : frames) grow(f.frame.centre);
  if (!std::isfinite(lo.x)) lo = hi = glm::dvec3(0.0);
  const double height = std::max(hi.y - lo.y, 1e-9);
  const double scale = options.height_px / height;
  constexpr double kMargin = 70.0, kTitle = 30.0, kLegend = 130.0;

  View front{"front", "front (along -Z)", glm::dvec3(1, 0, 0)};
  View side{"side", "side (along -X)", glm::dvec3(0, 0, -1)};
  front.min_right = lo.x;
  side.min_right = -hi.z;
  const double front_w = (hi.x - lo.x) * scale, side_w = (hi.z - lo.z) * scale;
  front.x0 = kMargin;
  side.x0 = kMargin + front_w + 2 * kMargin;
  for (View* v : {&front, &side}) {
    v->y0 = kTitle + kMargin;
    v->max_y = hi.y;
    v->scale = scale;
  }
  const double width = std::max({side.x0 + side_w + kMargin, side.x0 + 150.0, 520.0});  // titles and legend fit
  const double total_h = kTitle + 2 * kMargin + options.height_px + kLegend;

  std::string s;
  s += fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0:.0f}\" height=\"{1:.0f}\" viewBox=\"0 0 {0:.0f} {1:.0f}\" "
      "font-family=\"sans-serif\">\n",
      width, total_h);
  s += "<title>osteon bone frames</title>\n<style>\n"
       ".dots{stroke:#9aa0a6;stroke-width:1.6;stroke-linecap:round;fill:none}\n"
       ".fit{stroke:#7b1fa2;stroke-width:1;fill:none;stroke-dasharray:3 2}\n"
       ".centre{fill:#000}\n.axis-x{stroke:#d62728}\n.axis-y{stroke:#2ca02c}\n.axis-z{stroke:#1f77b4}\n"
       ".axis-x,.axis-y,.axis-z{stroke-width:2}\n.name{font-size:10px;fill:#202124}\n"
       ".title{font-size:14px;font-weight:bold}\n.legend{font-size:12px}\n</style>\n<defs>\n";
  for (const auto& [axis, colour] : {std::pair{"x", "#d62728"}, std::pair{"y", "#2ca02c"}, std::pair{"z", "#1f77b4"}})
    s += fmt::format(
        "<marker id=\"head-{}\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" markerWidth=\"5\" markerHeight=\"5\" "
        "orient=\"auto\"><path d=\"M0 0L10 5L0 10z\" fill=\"{}\"/></marker>\n",
        axis, colour);
  s += "</defs>\n";

  const std::size_t nv = anatomy.mesh.vertices.size();
  const std::size_t stride = std::max<std::size_t>(1, (nv + options.max_dots - 1) / std::max<std::size_t>(options.max_dots, 1));
  const double mid_x = 0.5 * (lo.x + hi.x);
  for (const View* v : {&front, &side}) {
    s += fmt::format("<g id=\"{}\">\n<text class=\"title\" x=\"{:.1f}\" y=\"{:.1f}\">{}</text>\n", v->id, v->x0,
                     kTitle, v->title);
    s += "<path class=\"dots\" d=\"";
    for (std::size_t i = 0; i < nv; i += stride) {
      const glm::dvec2 p = v->project(anatomy.mesh.vertices[i]);
      s += fmt::format("M{:.1f} {:.1f}h0", p.x, p.y);
    }
    s += "\"/>\n";
    // Names are placed where they overlap no name placed before (estimated 10 px text boxes):
    // above right of the centre, else above left, below right, below left, higher up.
    struct Box {
      double x0, y0, x1, y1;
    };
    std::vector<Box> placed;
    auto place = [&](glm::dvec2 c, std::size_t chars) {
      const double w = 5.8 * static_cast<double>(chars), h = 10.0;
      struct Cand {
        double x, y;
        bool end;
      };
      const Cand cands[] = {{c.x + 5, c.y - 5, false}, {c.x - 5, c.y - 5, true}, {c.x + 5, c.y + 13, false},
                            {c.x - 5, c.y + 13, true}, {c.x + 5, c.y - 17, false}, {c.x - 5, c.y - 17, true}};
      for (const Cand& k : cands) {
        const Box bx{k.end ? k.x - w : k.x, k.y - h, k.end ? k.x : k.x + w, k.y + 2};
        const bool clash = std::any_of(placed.begin(), placed.end(), [&](const Box& o) {
          return bx.x0 < o.x1 && o.x0 < bx.x1 && bx.y0 < o.y1 && o.y0 < bx.y1;
        });
        if (!clash) {
          placed.push_back(bx);
          return k;
        }
      }
      placed.push_back({c.x + 5, c.y - 15, c.x + 5 + w, c.y - 3});
      return cands[0];
    };
    for (std::size_t b = 0; b < frames.size(); ++b) {
      const BoneFrame& f = frames[b];
      const std::string name = xml_escape(f.name);
      const glm::dvec2 c = v->project(f.frame.centre);
      if (f.fit)
        s += fmt::format("<circle class=\"fit\" data-bone=\"{}\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{:.1f}\"/>\n", name, c.x,
                         c.y, f.fit->radius * scale);
      const double len = arrow_length(frames, b, height);
      for (const auto& [axis, dir] : {std::pair{"x", f.frame.x}, std::pair{"y", f.frame.y}, std::pair{"z", f.frame.z}}) {
        const glm::dvec2 e = v->project(f.frame.centre + len * dir);
        s += fmt::format(
            "<line class=\"axis-{0}\" data-bone=\"{1}\" x1=\"{2:.1f}\" y1=\"{3:.1f}\" x2=\"{4:.1f}\" y2=\"{5:.1f}\" "
            "marker-end=\"url(#head-{0})\"/>\n",
            axis, name, c.x, c.y, e.x, e.y);
      }
      s += fmt::format("<circle class=\"centre\" data-bone=\"{}\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"2.5\"/>\n", name, c.x, c.y);
      // The side view is seen from +X: name only the near half's bones (the far ones overlap).
      if (v == &front || f.frame.centre.x >= mid_x - 1e-9 * height)
      {
        const auto at = place(c, f.name.size());
        s += fmt::format("<text class=\"name\" x=\"{:.1f}\" y=\"{:.1f}\"{}>{}</text>\n", at.x, at.y,
                         at.end ? " text-anchor=\"end\"" : "", name);
      }
    }
    s += "</g>\n";
  }

  // Legend: view directions, colours, units and a scale bar of 0.1 m (in the anatomy's units:
  // 0.1 of a metre manifest, 100 of a millimetre one).
  const double ly = kTitle + 2 * kMargin + options.height_px + 10;
  const double bar = 0.1 / anatomy.metres_per_unit() * scale;
  s += fmt::format("<g id=\"legend\" class=\"legend\">\n"
                   "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#000\" stroke-width=\"2\"/>\n"
                   "<text x=\"{3:.1f}\" y=\"{4:.1f}\">0.1 m</text>\n",
                   kMargin, ly, kMargin + bar, kMargin + bar + 8, ly + 4);
  const std::string lines[] = {
      anatomy.units == LengthUnit::millimetre ? "Units: the anatomy's (\"units\": \"mm\"): millimetres."
                                              : "Units: the anatomy's: metres.",
      "World: +X the patient's right, +Y up, +Z the patient's back.",
      "Front: looking along -Z (from behind): +X right, +Y up.",
      "Side: looking along -X (from the patient's right): -Z (front) right.",
      "Axes from each rotation centre (dot): x red, y green, z blue.",
      "Dashed circles: sphere fits (radius to scale).",
  };
  double y = ly + 22;
  for (const auto& l : lines) {
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\">{}</text>\n", kMargin, y, xml_escape(l));
    y += 16;
  }
  s += "</g>\n</svg>\n";
  return s;
}

}  // namespace osteon
