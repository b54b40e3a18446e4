#include "henav/sim/svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "henav/core/error.hpp"
#include "svg_text.hpp"

namespace henav::sim {

namespace {

using svg_text::escape;
using svg_text::hex;
using svg_text::num;

// Maps world (horizontal, vertical) coordinates of one view to picture pixels.
struct View {
  double left = 0, top = 0, ppm = 30;
  double h0 = 0, v1 = 0;  // world min horizontal, max vertical
  double px(double h) const { return left + (h - h0) * ppm; }
  double py(double v) const { return top + (v1 - v) * ppm; }
};

void marker(std::ostringstream& s, const View& v, double h, double w, const char* colour, const char* label) {
  s << "<circle cx=\"" << num(v.px(h)) << "\" cy=\"" << num(v.py(w)) << "\" r=\"5\" fill=\"" << colour
    << "\" stroke=\"black\"/>\n";
  s << "<text x=\"" << num(v.px(h) + 7) << "\" y=\"" << num(v.py(w) - 7) << "\" font-size=\"12\">" << label
    << "</text>\n";
}

}  // namespace

std::string world_svg(const World& world, const SvgOptions& opt) {
  if (!(opt.pixels_per_metre > 0.0) || !(opt.margin_px >= 0.0))
    throw Error(ErrorCode::InvalidArgument, "pixels_per_metre must be > 0 and margin_px >= 0", "world_svg");
  const Aabb& b = world.bounds();
  double z_top = b.max.z();
  for (const Primitive& p : world.obstacles()) z_top = std::max(z_top, p.aabb().max.z());
  const double ppm = opt.pixels_per_metre, m = opt.margin_px;
  const double w_x = std::max(b.max.x() - b.min.x(), 1.0), w_y = std::max(b.max.y() - b.min.y(), 1.0);
  const double z_bottom = -0.3;
  const double title_h = opt.title.empty() ? 0.0 : 24.0;
  View top{m, m + title_h, ppm, b.min.x(), b.max.y()};
  View side{2 * m + w_x * ppm, m + title_h, ppm, b.min.x(), z_top};
  const double views_h = std::max(w_y, z_top - z_bottom) * ppm;
  const double legend_y = m + title_h + views_h + 40;
  const double width = 3 * m + 2 * w_x * ppm;
  const double height = legend_y + 40;

  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << num(width) << "\" height=\"" << num(height)
    << "\" viewBox=\"0 0 " << num(width) << ' ' << num(height) << "\">\n";
  s << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  if (!opt.title.empty()) s << "<text x=\"" << num(m) << "\" y=\"" << num(m) << "\" font-size=\"16\">" << escape(opt.title) << "</text>\n";
  // Frames and captions.
  s << "<rect x=\"" << num(top.px(b.min.x())) << "\" y=\"" << num(top.py(b.max.y())) << "\" width=\"" << num(w_x * ppm)
    << "\" height=\"" << num(w_y * ppm) << "\" fill=\"" << hex(class_colour(SemanticClass::Floor))
    << "\" fill-opacity=\"0.25\" stroke=\"black\"/>\n";
  s << "<text x=\"" << num(top.left) << "\" y=\"" << num(top.top - 6) << "\" font-size=\"12\">top view (x right, y up)</text>\n";
  s << "<rect x=\"" << num(side.px(b.min.x())) << "\" y=\"" << num(side.py(0.0)) << "\" width=\"" << num(w_x * ppm)
    << "\" height=\"" << num(-z_bottom * ppm) << "\" fill=\"" << hex(class_colour(SemanticClass::Floor)) << "\"/>\n";
  s << "<rect x=\"" << num(side.px(b.min.x())) << "\" y=\"" << num(side.py(z_top)) << "\" width=\"" << num(w_x * ppm)
    << "\" height=\"" << num((z_top - z_bottom) * ppm) << "\" fill=\"none\" stroke=\"black\"/>\n";
  s << "<text x=\"" << num(side.left) << "\" y=\"" << num(side.top - 6) << "\" font-size=\"12\">side view (x right, z up)</text>\n";

  std::set<SemanticClass> present;
  for (const Primitive& p : world.obstacles()) {
    present.insert(p.cls);
    const std::string fill = hex(class_colour(p.cls));
    const std::string tag = " class=\"obstacle\" data-class=\"" + std::string(to_string(p.cls)) + "\"";
    const double c = std::cos(p.yaw), sn = std::sin(p.yaw);
    // Top view.
    auto polygon = [&](double hx, double hy) {
      s << "<polygon" << tag << " fill=\"" << fill << "\" stroke=\"black\" stroke-width=\"0.5\" points=\"";
      const double corners[4][2] = {{hx, hy}, {-hx, hy}, {-hx, -hy}, {hx, -hy}};
      for (const auto& k : corners) {
        const double x = p.centre.x() + c * k[0] - sn * k[1];
        const double y = p.centre.y() + sn * k[0] + c * k[1];
        s << num(top.px(x)) << ',' << num(top.py(y)) << ' ';
      }
      s << "\"/>\n";
    };
    switch (p.type) {
      case PrimitiveType::Box: polygon(p.half_size.x(), p.half_size.y()); break;
      case PrimitiveType::Ring: polygon(p.tube_radius, p.radius + p.tube_radius); break;
      case PrimitiveType::Cylinder:
      case PrimitiveType::Sphere:
        s << "<circle" << tag << " cx=\"" << num(top.px(p.centre.x())) << "\" cy=\"" << num(top.py(p.centre.y()))
          << "\" r=\"" << num(p.radius * ppm) << "\" fill=\"" << fill << "\" fill-opacity=\""
          << (p.type == PrimitiveType::Sphere ? "0.6" : "1") << "\" stroke=\"black\" stroke-width=\"0.5\"/>\n";
        break;
    }
    // Side view (projection along y).
    const Aabb a = p.aabb();
    switch (p.type) {
      case PrimitiveType::Box:
      case PrimitiveType::Cylinder:
        s << "<rect" << tag << " x=\"" << num(side.px(a.min.x())) << "\" y=\"" << num(side.py(a.max.z()))
          << "\" width=\"" << num((a.max.x() - a.min.x()) * ppm) << "\" height=\"" << num((a.max.z() - a.min.z()) * ppm)
          << "\" fill=\"" << fill << "\" fill-opacity=\"0.7\" stroke=\"black\" stroke-width=\"0.5\"/>\n";
        break;
      case PrimitiveType::Sphere:
        s << "<circle" << tag << " cx=\"" << num(side.px(p.centre.x())) << "\" cy=\"" << num(side.py(p.centre.z()))
          << "\" r=\"" << num(p.radius * ppm) << "\" fill=\"" << fill << "\" fill-opacity=\"0.6\" stroke=\"black\" stroke-width=\"0.5\"/>\n";
        break;
      case PrimitiveType::Ring:
        s << "<ellipse" << tag << " cx=\"" << num(side.px(p.centre.x())) << "\" cy=\"" << num(side.py(p.centre.z()))
          << "\" rx=\"" << num(std::max(p.radius * std::abs(sn), 0.02) * ppm) << "\" ry=\"" << num(p.radius * ppm)
          << "\" fill=\"none\" stroke=\"" << fill << "\" stroke-width=\"" << num(std::max(2.0 * p.tube_radius * ppm, 1.0))
          << "\"/>\n";
        break;
    }
  }
  // Overlays, in both views.
  for (const SvgOverlay& ov : opt.overlays) {
    const std::string col = hex(ov.colour);
    for (int view = 0; view < 2; ++view) {
      const View& v = view == 0 ? top : side;
      auto vert = [&](const Eigen::Vector3d& q) { return view == 0 ? q.y() : q.z(); };
      if (ov.polyline && ov.points.size() >= 2) {
        s << "<polyline class=\"overlay\" fill=\"none\" stroke=\"" << col << "\" stroke-width=\"" << num(ov.width_px)
          << "\" points=\"";
        for (const auto& q : ov.points) s << num(v.px(q.x())) << ',' << num(v.py(vert(q))) << ' ';
        s << "\"/>\n";
      } else {
        for (const auto& q : ov.points)
          s << "<circle class=\"overlay\" cx=\"" << num(v.px(q.x())) << "\" cy=\"" << num(v.py(vert(q))) << "\" r=\""
            << num(std::max(ov.width_px, 1.0) * 1.5) << "\" fill=\"" << col << "\"/>\n";
      }
    }
  }
  marker(s, top, world.start().x(), world.start().y(), "#20c020", "start");
  marker(s, top, world.goal().x(), world.goal().y(), "#e02020", "goal");
  marker(s, side, world.start().x(), world.start().z(), "#20c020", "start");
  marker(s, side, world.goal().x(), world.goal().z(), "#e02020", "goal");
  // Scale bar: 1 m, or 5 m on large worlds.
  const double bar = w_x >= 15.0 ? 5.0 : 1.0;
  const double sy = m + title_h + views_h + 16;
  s << "<line x1=\"" << num(m) << "\" y1=\"" << num(sy) << "\" x2=\"" << num(m + bar * ppm) << "\" y2=\"" << num(sy)
    << "\" stroke=\"black\" stroke-width=\"3\"/>\n";
  s << "<text x=\"" << num(m + bar * ppm + 6) << "\" y=\"" << num(sy + 4) << "\" font-size=\"12\">" << num(bar)
    << " m</text>\n";
  if (opt.legend) {
    double x = m;
    auto entry = [&](const std::string& col, const std::string& label) {
      s << "<rect x=\"" << num(x) << "\" y=\"" << num(legend_y) << "\" width=\"12\" height=\"12\" fill=\"" << col
        << "\" stroke=\"black\"/>\n";
      s << "<text x=\"" << num(x + 16) << "\" y=\"" << num(legend_y + 11) << "\" font-size=\"12\">" << escape(label)
        << "</text>\n";
      x += 24 + 7.0 * static_cast<double>(label.size());
    };
    for (SemanticClass c : present) entry(hex(class_colour(c)), std::string(to_string(c)));
    for (const SvgOverlay& ov : opt.overlays)
      if (!ov.label.empty()) entry(hex(ov.colour), ov.label);
  }
  s << "</svg>\n";
  return s.str();
}

void write_world_svg(const World& world, const std::string& path, const SvgOptions& options) {
  const std::string text = world_svg(world, options);
  std::ofstream f(path, std::ios::trunc);
  if (!f) throw Error(ErrorCode::IoError, "cannot open for writing", path);
  f << text;
  f.close();
  if (!f) throw Error(ErrorCode::IoError, "write failed", path);
}

}  // namespace henav::sim
