#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "henav/plan/energy.hpp"

namespace henav::plan {
namespace {

TEST(EnergyModel, DefaultsMatchPaperTable) {
  const EnergyModel e;
  EXPECT_DOUBLE_EQ(e.drive_power_w, 251.45);
  EXPECT_DOUBLE_EQ(e.fly_power_w, 988.33);
  EXPECT_DOUBLE_EQ(e.takeoff_energy_j, 988.33);        // 1 s of flight power (our default)
  EXPECT_DOUBLE_EQ(e.landing_energy_j, 0.5 * 988.33);  // 0.5 s of flight power (our default)
  EXPECT_TRUE(e.validate().is_ok());
  EXPECT_NEAR(e.relative_power(Mode::Aerial), 988.33 / 251.45, 1e-12);
  EXPECT_DOUBLE_EQ(e.relative_power(Mode::Ground), 1.0);
}

TEST(EnergyModel, ValidateRejectsBadValues) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EnergyModel e;
  e.drive_power_w = 0.0;
  EXPECT_NE(e.validate().message().find("drive_power_w"), std::string::npos);
  e = {};
  e.fly_power_w = nan;
  EXPECT_NE(e.validate().message().find("fly_power_w"), std::string::npos);
  e = {};
  e.takeoff_energy_j = -1.0;
  EXPECT_NE(e.validate().message().find("takeoff_energy_j"), std::string::npos);
  e = {};
  e.landing_energy_j = std::numeric_limits<double>::infinity();
  EXPECT_NE(e.validate().message().find("landing_energy_j"), std::string::npos);
}

TEST(EnergyModel, SegmentAndSwitchEnergy) {
  const EnergyModel e;
  EXPECT_DOUBLE_EQ(e.segment_energy(Mode::Ground, 2.0), 2.0 * 251.45);
  EXPECT_DOUBLE_EQ(e.segment_energy(Mode::Aerial, 0.5), 0.5 * 988.33);
  EXPECT_DOUBLE_EQ(e.segment_energy(Mode::Aerial, -1.0), 0.0);
  EXPECT_DOUBLE_EQ(e.switch_energy(Mode::Ground, Mode::Ground), 0.0);
  EXPECT_DOUBLE_EQ(e.switch_energy(Mode::Aerial, Mode::Aerial), 0.0);
  EXPECT_DOUBLE_EQ(e.switch_energy(Mode::Ground, Mode::Aerial), e.takeoff_energy_j);
  EXPECT_DOUBLE_EQ(e.switch_energy(Mode::Aerial, Mode::Ground), e.landing_energy_j);
}

TEST(EnergyModel, TrajectoryEnergyIntegratesPerModeAndSwitches) {
  const EnergyModel e;
  // Drive 1 s, fly 2 s, land, drive 0.5 s.
  const std::vector<TimedMode> s = {
      {0.0, Mode::Ground}, {1.0, Mode::Aerial}, {2.0, Mode::Aerial}, {3.0, Mode::Ground}, {3.5, Mode::Ground}};
  const EnergyBreakdown b = energy_breakdown(e, s);
  EXPECT_DOUBLE_EQ(b.drive_time_s, 1.5);
  EXPECT_DOUBLE_EQ(b.fly_time_s, 2.0);
  EXPECT_EQ(b.takeoffs, 1);
  EXPECT_EQ(b.landings, 1);
  const double expected = 1.5 * 251.45 + 2.0 * 988.33 + e.takeoff_energy_j + e.landing_energy_j;
  EXPECT_NEAR(b.total_j(), expected, 1e-9);
  EXPECT_NEAR(trajectory_energy(e, s), expected, 1e-9);
}

TEST(EnergyModel, PathSamplesGiveTheSameEnergy) {
  const EnergyModel e;
  std::vector<PathSample> p(4);
  std::vector<TimedMode> m(4);
  for (int i = 0; i < 4; ++i) {
    p[static_cast<std::size_t>(i)].t = 0.25 * i;
    p[static_cast<std::size_t>(i)].mode = i == 1 ? Mode::Aerial : Mode::Ground;
    m[static_cast<std::size_t>(i)] = {0.25 * i, p[static_cast<std::size_t>(i)].mode};
  }
  EXPECT_DOUBLE_EQ(trajectory_energy(e, p), trajectory_energy(e, m));
}

TEST(EnergyModel, DegenerateInputs) {
  const EnergyModel e;
  EXPECT_DOUBLE_EQ(trajectory_energy(e, std::vector<TimedMode>{}), 0.0);
  EXPECT_DOUBLE_EQ(trajectory_energy(e, std::vector<TimedMode>{{1.0, Mode::Aerial}}), 0.0);
  // Time going backwards counts as zero time (the switch is still counted).
  const EnergyBreakdown b = energy_breakdown(e, std::vector<TimedMode>{{2.0, Mode::Ground}, {1.0, Mode::Aerial}});
  EXPECT_DOUBLE_EQ(b.drive_time_s, 0.0);
  EXPECT_EQ(b.takeoffs, 1);
}

}  // namespace
}  // namespace henav::plan
