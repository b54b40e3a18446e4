#include "henav/plan/energy.hpp"

#include <cmath>
#include <cstddef>
#include <utility>

namespace henav::plan {

Status EnergyModel::validate() const {
  if (!(std::isfinite(drive_power_w) && drive_power_w > 0.0))
    return Status::failure("EnergyModel.drive_power_w must be finite and > 0");
  if (!(std::isfinite(fly_power_w) && fly_power_w > 0.0))
    return Status::failure("EnergyModel.fly_power_w must be finite and > 0");
  if (!(std::isfinite(takeoff_energy_j) && takeoff_energy_j >= 0.0))
    return Status::failure("EnergyModel.takeoff_energy_j must be finite and >= 0");
  if (!(std::isfinite(landing_energy_j) && landing_energy_j >= 0.0))
    return Status::failure("EnergyModel.landing_energy_j must be finite and >= 0");
  return Status::ok();
}

namespace {

// The one integration loop; `at(i)` yields (t, mode) of sample i.
template <class At>
EnergyBreakdown integrate(const EnergyModel& model, std::size_t n, At at) {
  EnergyBreakdown e;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const auto [t0, m0] = at(i);
    const auto [t1, m1] = at(i + 1);
    const double dt = (std::isfinite(t1 - t0) && t1 > t0) ? t1 - t0 : 0.0;
    if (m0 == Mode::Aerial) {
      e.fly_time_s += dt;
      e.fly_energy_j += model.segment_energy(Mode::Aerial, dt);
    } else {
      e.drive_time_s += dt;
      e.drive_energy_j += model.segment_energy(Mode::Ground, dt);
    }
    if (m1 != m0) {
      e.switch_energy_j += model.switch_energy(m0, m1);
      if (m1 == Mode::Aerial) ++e.takeoffs; else ++e.landings;
    }
  }
  return e;
}

}  // namespace

EnergyBreakdown energy_breakdown(const EnergyModel& model, const std::vector<TimedMode>& samples) {
  return integrate(model, samples.size(), [&](std::size_t i) { return std::pair(samples[i].t, samples[i].mode); });
}

EnergyBreakdown energy_breakdown(const EnergyModel& model, const std::vector<PathSample>& samples) {
  return integrate(model, samples.size(), [&](std::size_t i) { return std::pair(samples[i].t, samples[i].mode); });
}

double trajectory_energy(const EnergyModel& model, const std::vector<TimedMode>& samples) {
  return energy_breakdown(model, samples).total_j();
}

double trajectory_energy(const EnergyModel& model, const std::vector<PathSample>& samples) {
  return energy_breakdown(model, samples).total_j();
}

}  // namespace henav::plan
