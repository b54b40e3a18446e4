// The shipped robot-local model (models/lbscnet-robot-local.hnw, docs/model.md): found as the
// default, its configuration is robot_local, the Pipeline loads it on "default" only, and the C++
// engine's labels equal the PyTorch reference's on held-apart frames (committed fixture made by
// tools/lbscnet/model_fixture.py from the shipped file). HENAV_MODEL_PARITY_FIXTURE names another
// fixture (e.g. full scans of a whole held-apart split) to check instead.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/map/local_map.hpp"
#include "henav/pipeline.hpp"
#include "henav/ssc/lbscnet.hpp"
#include "henav/ssc/weights.hpp"

using namespace henav;

namespace {

std::string parity_fixture() {
  const char* env = std::getenv("HENAV_MODEL_PARITY_FIXTURE");
  return env && *env ? std::string(env) : std::string(HENAV_DEFAULT_MODEL_FIXTURE);
}

}  // namespace

TEST(DefaultModel, IsFoundAndIsTheRobotLocalConfiguration) {
  const std::vector<std::string> candidates = default_weights_candidates();
  ASSERT_EQ(candidates.size(), 2u);
  EXPECT_NE(candidates[0].find(kDefaultWeightsFile), std::string::npos);
  const std::string path = default_weights_path();
  EXPECT_EQ(path, candidates[0]) << "the build tree uses its own checkout's model";

  const ssc::WeightFile f = ssc::WeightFile::open(path);
  EXPECT_LT(f.header().file_size, 5u * 1024 * 1024) << "the shipped model should stay small";
  const ssc::MetaValue* prov = f.metadata().find("henav.provenance");
  ASSERT_NE(prov, nullptr);
  for (const char* key : {"command", "commit", "val_completion_iou", "val_miou", "data_sequences"})
    EXPECT_NE(prov->as_string().find(key), std::string::npos) << key << " missing from the provenance";

  ssc::Lbscnet net = ssc::Lbscnet::load(path);
  EXPECT_EQ(net.config().name, "robot_local");
  EXPECT_EQ(net.config().grid, (std::array<int, 3>{64, 96, 32}));
  EXPECT_EQ(net.config().num_classes, 8);
}

TEST(DefaultModel, PipelineLoadsItOnDefaultOnly) {
  PipelineOptions o;
  o.mode = PipelineMode::Stepped;
  o.weights_path = kDefaultWeights;
  {
    Pipeline p(o);
    const PipelineStatus st = p.status();
    EXPECT_TRUE(st.network_active);
    EXPECT_NE(st.network_message.find("robot_local"), std::string::npos) << st.network_message;
    EXPECT_NE(st.network_message.find(kDefaultWeightsFile), std::string::npos) << st.network_message;
  }
  for (const char* none : {"", "none"}) {
    o.weights_path = none;
    Pipeline p(o);
    EXPECT_FALSE(p.status().network_active) << "'" << none << "'";
    EXPECT_EQ(p.status().network_message, "no network: map and planner only");
  }
}

TEST(DefaultModel, LabelsEqualThePyTorchModelOnHeldApartFrames) {
  const ssc::WeightFile fx = ssc::WeightFile::open(parity_fixture());
  const std::uint64_t frames = fx.metadata().at("fixture.frames").as_u64();
  ASSERT_GT(frames, 0u);
  const ssc::WeightFile model = ssc::WeightFile::open(default_weights_path());
  EXPECT_EQ(fx.metadata().at("fixture.weights_bytes").as_u64(), model.header().file_size)
      << "the fixture was made from another weight file: rerun tools/lbscnet/model_fixture.py";

  for (int threads : {1, 2}) {
    ssc::LbscnetOptions opt;
    opt.context.threads = threads;
    ssc::Lbscnet net = ssc::Lbscnet::load(default_weights_path(), opt);
    const std::size_t n = net.geometry().voxel_count();
    std::size_t total = 0, differ = 0, predicted = 0;
    for (std::uint64_t k = 0; k < frames; ++k) {
      const std::string p = "frame" + std::to_string(k);
      const std::vector<float> pts = fx.to_f32(p + ".points");
      std::vector<std::uint8_t> ref(n, 0);
      if (const ssc::TensorInfo* dense = fx.find(p + ".labels")) {
        const auto lab = fx.bytes(*dense);
        ASSERT_EQ(lab.size(), n);
        std::memcpy(ref.data(), lab.data(), n);
      } else {
        const auto idx_bytes = fx.bytes(fx.at(p + ".index"));
        const auto lab = fx.bytes(fx.at(p + ".label"));
        std::vector<std::int32_t> idx(idx_bytes.size() / 4);
        std::memcpy(idx.data(), idx_bytes.data(), idx_bytes.size());
        ASSERT_EQ(idx.size(), lab.size());
        for (std::size_t i = 0; i < idx.size(); ++i) {
          ASSERT_LT(static_cast<std::size_t>(idx[i]), n);
          ref[static_cast<std::size_t>(idx[i])] = lab[i];
        }
      }

      net.run_points(pts.data(), pts.size() / 4, 4);
      const std::uint8_t* got = net.labels();
      for (std::size_t i = 0; i < n; ++i) {
        differ += got[i] != ref[i];
        predicted += got[i] != 0;
      }
      total += n;
    }
    const double agreement = 1.0 - static_cast<double>(differ) / static_cast<double>(total);
    EXPECT_GE(agreement, 0.9999) << threads << " thread(s): " << differ << " of " << total << " voxels differ";
    EXPECT_GT(predicted, 0u);
    std::printf("[ parity ] %d thread(s): %llu frames, %zu voxels, %zu differ, agreement %.6f\n", threads,
                static_cast<unsigned long long>(frames), total, differ, agreement);
  }
}

// PipelineOptions::prediction_support_cells: with 1, every predicted cell the map gets lies
// within one network cell (0.1 m, plus the map's cell) of a scan point above the floor; with -1
// (HE-Nav: every new voxel) the map gets more cells, most of them far from anything seen.
TEST(DefaultModel, PredictionsStayNearWhatTheScanShowed) {
  const ssc::WeightFile fx = ssc::WeightFile::open(std::string(HENAV_DEFAULT_MODEL_FIXTURE));
  const std::vector<float> pts = fx.to_f32("frame0.points");
  std::vector<Eigen::Vector3d> world, above_floor;  // robot at the origin, yaw 0: local = world
  for (std::size_t i = 0; i + 3 < pts.size(); i += 4) {
    world.emplace_back(pts[i], pts[i + 1], pts[i + 2]);
    if (pts[i + 2] > 0.0f) above_floor.push_back(world.back());
  }
  ASSERT_FALSE(above_floor.empty());
  std::size_t cells[2] = {0, 0};
  double farthest[2] = {0.0, 0.0};
  for (const int support : {-1, 1}) {
    PipelineOptions o;
    o.mode = PipelineMode::Stepped;
    o.weights_path = kDefaultWeights;
    o.prediction_support_cells = support;
    Pipeline p(o);
    plan::State odom;
    odom.p = Eigen::Vector3d(0.0, 0.0, 0.1);
    odom.yaw = 0.0;
    p.set_odometry(odom, 0.0);
    p.add_point_cloud(world, Eigen::Vector3d(0.0, 0.0, 0.3), 0.0);
    p.step(0.0);
    const int k = support < 0 ? 0 : 1;
    p.inspect_map([&](const map::LocalMap& m) {
      cells[k] = m.prediction_count();
      m.for_each_known_cell(map::Predictions::Include, [&](const Eigen::Vector3i& idx, map::CellState s) {
        if (s != map::CellState::Occupied || m.cell_state(idx, map::Predictions::Exclude) != map::CellState::Unknown)
          return;  // observed, not predicted
        const Eigen::Vector3d c = m.cell_centre(idx);
        double nearest = 1e9;
        for (const auto& q : above_floor) nearest = std::min(nearest, (q - c).cwiseAbs().maxCoeff());
        farthest[k] = std::max(farthest[k], nearest);
      });
    });
  }
  EXPECT_GT(cells[1], 0u);
  EXPECT_LT(cells[1], cells[0]);
  // One network cell of support, the point anywhere in its 0.1 m voxel, the map cell's centre
  // up to half a map cell off the voxel's centre.
  EXPECT_LE(farthest[1], 0.1 + 0.1 + 0.5 * PipelineOptions{}.map.resolution + 1e-6);
  EXPECT_GT(farthest[0], 0.5);
  std::printf("[ support ] predicted cells: all %zu, support 1 %zu; farthest from a scan point %.2f / %.2f m\n",
              cells[0], cells[1], farthest[0], farthest[1]);
}
