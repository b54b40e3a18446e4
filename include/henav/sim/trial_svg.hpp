#pragma once
// Pictures of trials and campaigns (issue 5 §5).
// - trial_svg: the world's top and side views (world_svg, obstacles coloured by class) with the
//   executed trajectory coloured by mode (ground / aerial), take-off and landing points, the start
//   and goal, and the collision point when the trial ended in one.
// - campaign_svg: a bar chart per world (and sensing mode): success rate per method with its
//   95 % Wilson interval as a whisker, and mean energy per method (over successful trials).
#include <string>
#include <vector>

#include "henav/export.hpp"
#include "henav/sim/report.hpp"
#include "henav/sim/semantic.hpp"
#include "henav/sim/svg.hpp"
#include "henav/sim/trial.hpp"
#include "henav/sim/world.hpp"

namespace henav::sim {

struct HENAV_API TrialSvgOptions {
  SvgOptions base;                 // scale, margins, legend; the title is made from the result when empty
  Rgb ground_colour{20, 110, 220};  // trajectory while driving
  Rgb aerial_colour{230, 40, 200};  // trajectory while flying
  Rgb takeoff_colour{255, 200, 0};
  Rgb landing_colour{0, 170, 170};
  Rgb collision_colour{0, 0, 0};
  double path_width_px = 2.5;
};

// The overlays trial_svg adds to the world picture, in drawing order: one polyline per run of
// samples in one mode (consecutive runs share their boundary sample, so the line is unbroken), then
// take-off points (ground -> aerial), landing points (aerial -> ground) and the collision point as
// markers. Only the first overlay of each kind carries a legend label.
HENAV_API std::vector<SvgOverlay> trial_overlays(const TrialResult& result, const TrialSvgOptions& options = {});
// "room seed 1 · henav · camera: success in 12.3 s, 4567 J"
HENAV_API std::string trial_title(const TrialResult& result);

// `world` must be the trial's world (generate_world(kind, seed)). Throws henav::Error(IoError) from
// write_trial_svg when the file cannot be written.
HENAV_API std::string trial_svg(const World& world, const TrialResult& result, const TrialSvgOptions& options = {});
HENAV_API void write_trial_svg(const World& world, const TrialResult& result, const std::string& path,
                               const TrialSvgOptions& options = {});
// "<world>-<seed>-<method>-<sensing>.svg"
HENAV_API std::string trial_svg_filename(const TrialResult& result);

// Bars carry class="bar success" / class="bar energy" and data-method, whiskers class="ci".
HENAV_API std::string campaign_svg(const std::vector<SummaryRow>& rows, const std::string& title = {});
HENAV_API void write_campaign_svg(const std::vector<SummaryRow>& rows, const std::string& path,
                                  const std::string& title = {});
// The colour of a method's bars (a fixed palette by method name).
HENAV_API Rgb method_colour(const std::string& method) noexcept;

}  // namespace henav::sim
