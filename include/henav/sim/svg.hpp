#pragma once
// World pictures: a top view (x-y) and a side view (x-z, projected along y) side by side,
// obstacles filled by class colour, a legend, start/goal markers and a metre scale. Overlays
// (polylines and markers) are drawn in both views, e.g. trajectories coloured by mode.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "henav/export.hpp"
#include "henav/sim/semantic.hpp"
#include "henav/sim/world.hpp"

namespace henav::sim {

struct SvgOverlay {
  std::vector<Eigen::Vector3d> points;  // world frame
  Rgb colour{0, 0, 0};
  double width_px = 2.0;
  bool polyline = true;   // false: draw each point as a marker dot
  std::string label;      // shown in the legend when not empty
};

struct HENAV_API SvgOptions {
  double pixels_per_metre = 30.0;
  double margin_px = 40.0;
  bool legend = true;
  std::string title;
  std::vector<SvgOverlay> overlays;
};

// Each obstacle is exactly one element with class="obstacle" in each view. Throws
// henav::Error(IoError) when the file cannot be written.
HENAV_API void write_world_svg(const World& world, const std::string& path, const SvgOptions& options = {});
HENAV_API std::string world_svg(const World& world, const SvgOptions& options = {});

}  // namespace henav::sim
