// The shipped robot-local model (models/lbscnet-robot-local.hnw, docs/model.md): found as the
// default, its configuration is robot_local, the Pipeline loads it on "default" only, and the C++
// engine's labels equal the PyTorch reference's on held-apart frames (committed fixture made by
// tools/lbscnet/model_fixture.py from the shipped file). HENAV_MODEL_PARITY_FIXTURE names another
// fixture (e.g. full scans of a whole held-apart split) to check instead.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "henav/core/error.hpp"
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
