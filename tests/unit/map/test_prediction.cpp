#include <gtest/gtest.h>

#include <limits>

#include "henav/core/error.hpp"
#include "henav/map/local_map.hpp"
#include "map_test_util.hpp"

namespace henav::map {
namespace {

const Eigen::Vector3d kFree(1.05, 0.05, 1.05), kOcc(1.25, 0.05, 1.05), kUnknown(2.05, 1.05, 1.05);

TEST(Prediction, FillsOnlyUnknownCells) {
  LocalMap map;
  map.set_cell(kFree, CellState::Free);
  map.set_cell(kOcc, CellState::Occupied);
  const PredictionStats st = map.insert_predictions({kFree, kOcc, kUnknown}, 1.0);
  EXPECT_EQ(st.inserted, 1u);
  EXPECT_EQ(st.ignored_observed, 2u);
  EXPECT_EQ(map.prediction_count(), 1u);
  EXPECT_EQ(map.state(kFree, Predictions::Include), CellState::Free);
  EXPECT_EQ(map.state(kUnknown, Predictions::Include), CellState::Occupied);
  EXPECT_EQ(map.state(kUnknown, Predictions::Exclude), CellState::Unknown);
  EXPECT_FALSE(map.log_odds(kUnknown).has_value());
  EXPECT_EQ(map.insert_predictions({kUnknown}, 1.5).refreshed, 1u);
  EXPECT_EQ(map.prediction_count(), 1u);
}

TEST(Prediction, IncludeVersusExcludeInInflatedAndRayQueries) {
  LocalMap map;
  map.insert_predictions({kUnknown}, 0.0);
  const Eigen::Vector3d next = kUnknown + Eigen::Vector3d(0.1, 0.1, 0.0);
  EXPECT_TRUE(map.is_occupied_inflated(kUnknown, Predictions::Include));
  EXPECT_TRUE(map.is_occupied_inflated(next, Predictions::Include));
  EXPECT_FALSE(map.is_occupied_inflated(next, Predictions::Exclude));
  const Eigen::Vector3d a(0.05, 1.05, 1.05), b(3.05, 1.05, 1.05);
  EXPECT_TRUE(map.ray_blocked(a, b, false, Predictions::Include));
  EXPECT_FALSE(map.ray_blocked(a, b, false, Predictions::Exclude));
  EXPECT_FALSE(map.ray_blocked(a, b, true, Predictions::Exclude));
}

TEST(Prediction, DroppedWhenObserved) {
  LocalMap map;
  const Eigen::Vector3d passed(1.05, 0.05, 1.05), ended(2.05, 0.05, 1.05);
  map.insert_predictions({passed, ended}, 0.0);
  EXPECT_EQ(map.prediction_count(), 2u);
  map.insert_point_cloud({ended}, Eigen::Vector3d(0.05, 0.05, 1.05));  // miss at `passed`, hit at `ended`
  EXPECT_EQ(map.prediction_count(), 0u);
  EXPECT_EQ(map.state(passed, Predictions::Include), CellState::Free);
  EXPECT_EQ(map.state(ended, Predictions::Include), CellState::Free);  // one hit is not yet occupied
  EXPECT_FALSE(map.is_occupied_inflated(passed + Eigen::Vector3d(0, 0.1, 0)));
  EXPECT_EQ(map.expire_predictions(100.0), 0u);
  // set_cell is an observation too.
  map.insert_predictions({kUnknown}, 0.0);
  map.set_cell(kUnknown, CellState::Free);
  EXPECT_EQ(map.prediction_count(), 0u);
}

TEST(Prediction, ExpiresByAge) {
  LocalMapOptions o;
  o.prediction_max_age = 1.0;
  LocalMap map(o);
  const Eigen::Vector3d other = kUnknown + Eigen::Vector3d(1.0, 0, 0);
  map.insert_predictions({kUnknown, other}, 10.0);
  EXPECT_EQ(map.expire_predictions(10.5), 0u);
  map.insert_predictions({other}, 10.8);  // refresh
  EXPECT_EQ(map.expire_predictions(11.01), 1u);
  EXPECT_EQ(map.state(kUnknown, Predictions::Include), CellState::Unknown);
  EXPECT_FALSE(map.is_occupied_inflated(kUnknown + Eigen::Vector3d(0.1, 0, 0)));
  EXPECT_EQ(map.state(other, Predictions::Include), CellState::Occupied);
  EXPECT_EQ(map.expire_predictions(11.9), 1u);
  EXPECT_EQ(map.prediction_count(), 0u);
}

TEST(Prediction, ManyRefreshesStayBounded) {
  LocalMap map;
  for (int i = 0; i < 20000; ++i) map.insert_predictions({kUnknown}, i * 0.001);
  EXPECT_EQ(map.prediction_count(), 1u);
  EXPECT_EQ(map.expire_predictions(19.0), 0u);
  EXPECT_EQ(map.expire_predictions(21.0), 1u);
}

TEST(Prediction, BoundsCheckedAndNaNThrows) {
  LocalMap map;
  const PredictionStats st = map.insert_predictions({Eigen::Vector3d(50.0, 0.0, 1.0), kUnknown}, 0.0);
  EXPECT_EQ(st.skipped_outside, 1u);
  EXPECT_EQ(st.inserted, 1u);
  try {
    map.insert_predictions({kFree, Eigen::Vector3d(0.0, std::numeric_limits<double>::quiet_NaN(), 1.0)}, 0.0);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
  }
  EXPECT_EQ(map.state(kFree), CellState::Unknown);  // nothing applied
  EXPECT_THROW(map.insert_predictions({kFree}, std::numeric_limits<double>::infinity()), Error);
  EXPECT_THROW(map.expire_predictions(std::numeric_limits<double>::quiet_NaN()), Error);
}

}  // namespace
}  // namespace henav::map
