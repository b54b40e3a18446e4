#pragma once
// EnergyModel: the single place energy is computed (front-end cost, search statistics and the
// trial harness all call trajectory_energy / energy_breakdown).
//
// Power per mode is HE-Nav's measured average (paper Table IV): driving ~251.45 J/s, flying
// ~988.33 J/s. The paper gives no take-off or landing energy; the defaults charge a take-off as
// 1 s of flight power (spin-up and climb-out) and a landing as 0.5 s of flight power (descent
// and spin-down). These two are our choice, not measured; set them from your robot.
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/plan/problem.hpp"
#include "henav/plan/status.hpp"

namespace henav::plan {

struct EnergyModel {
  double drive_power_w = 251.45;     // W, paper Table IV
  double fly_power_w = 988.33;       // W, paper Table IV
  double takeoff_energy_j = 988.33;  // J, = 1 s of flight power (our default)
  double landing_energy_j = 494.165; // J, = 0.5 s of flight power (our default)

  // Powers > 0 and finite; switch energies >= 0 and finite.
  HENAV_API Status validate() const;

  double power(Mode mode) const { return mode == Mode::Aerial ? fly_power_w : drive_power_w; }
  // Energy of `duration` seconds in `mode` (duration < 0 counts as 0).
  double segment_energy(Mode mode, double duration) const { return power(mode) * (duration > 0.0 ? duration : 0.0); }
  // Ground -> Aerial costs a take-off, Aerial -> Ground a landing, no change costs nothing.
  double switch_energy(Mode from, Mode to) const {
    if (from == to) return 0.0;
    return to == Mode::Aerial ? takeoff_energy_j : landing_energy_j;
  }
  // Power relative to driving: 1 on the ground, ~3.93 in the air. The search uses this.
  double relative_power(Mode mode) const { return power(mode) / drive_power_w; }
};

// A mode sample: the robot is in `mode` from time t until the next sample's t.
struct TimedMode {
  double t = 0.0;  // s
  Mode mode = Mode::Ground;
};

struct EnergyBreakdown {
  double drive_time_s = 0.0;
  double fly_time_s = 0.0;
  double drive_energy_j = 0.0;
  double fly_energy_j = 0.0;
  double switch_energy_j = 0.0;
  int takeoffs = 0;
  int landings = 0;
  double total_j() const { return drive_energy_j + fly_energy_j + switch_energy_j; }
};

// Integrates power over time per mode (left-rectangle rule: interval [t_i, t_i+1) is in
// samples[i].mode) and adds a switch energy at each mode change between consecutive samples.
// Samples must be in time order; an interval with t_i+1 < t_i counts as zero time. Fewer than
// two samples give zero time (a single sample's mode is not integrated).
HENAV_API EnergyBreakdown energy_breakdown(const EnergyModel& model, const std::vector<TimedMode>& samples);
HENAV_API EnergyBreakdown energy_breakdown(const EnergyModel& model, const std::vector<PathSample>& samples);

// Total energy in J: energy_breakdown(...).total_j().
HENAV_API double trajectory_energy(const EnergyModel& model, const std::vector<TimedMode>& samples);
HENAV_API double trajectory_energy(const EnergyModel& model, const std::vector<PathSample>& samples);

}  // namespace henav::plan
