#include "network.hpp"

#include <array>
#include <cmath>
#include <filesystem>
#include <system_error>
#include <utility>

#include "henav/core/error.hpp"
#include "henav/pipeline.hpp"
#include "henav/ssc/lbscnet.hpp"

namespace henav::pipeline_detail {
namespace {

// LBSCNet on the robot-local frame of its weight file (docs/lbscnet-reference.md): yaw-aligned
// with the body, gravity-aligned, x forward from the robot's position, y left, z = height above
// the world floor. Rows are (x, y, z, r) with r = |p - sensor| / 10.
constexpr double kPastSurface = 1e-4;  // m, as sim::SscDatasetOptions' scan points

class LbscnetPredictor final : public Predictor {
 public:
  LbscnetPredictor(ssc::Lbscnet net, int support_cells) : net_(std::move(net)), support_cells_(support_cells) {
    // The first layer whose centres are at or above the floor (local z = 0).
    const ssc::GridGeometry& g = net_.geometry();
    while (floor_layer_ < g.dims[2] && g.centre(0, 0, floor_layer_)[2] < 0.0f) ++floor_layer_;
  }

  std::vector<Eigen::Vector3d> predict(const std::vector<Eigen::Vector3d>& points, const Pose& body_to_world) override {
    // Robot-local frame: rotation about z by the body's yaw, origin at the body's (x, y, 0).
    if (points.empty()) return {};
    const double yaw = std::atan2(body_to_world.rotation(1, 0), body_to_world.rotation(0, 0));
    const Pose local_to_world =
        Pose::from_xyz_yaw(Eigen::Vector3d(body_to_world.translation.x(), body_to_world.translation.y(), 0.0), yaw);
    const Pose world_to_local = local_to_world.inverse();
    const Eigen::Vector3d sensor = world_to_local.apply(body_to_world.translation);
    rows_.clear();
    rows_.reserve(points.size() * 4);
    for (const Eigen::Vector3d& pb : points) {
      // The training data's convention (docs/dataset.md): a point sits 0.1 mm past the surface
      // it hit, along its ray, so a floor return falls in the floor's voxel (z < 0), not in the
      // free voxel above it; a camera return on the surface itself would put the floor one
      // layer too high, which the network completes into obstacles around the robot.
      Eigen::Vector3d q = world_to_local.apply(body_to_world.apply(pb));
      const Eigen::Vector3d ray = q - sensor;
      const double range = ray.norm();
      if (range > 0.0) q += ray * (kPastSurface / range);
      rows_.push_back(static_cast<float>(q.x()));
      rows_.push_back(static_cast<float>(q.y()));
      rows_.push_back(static_cast<float>(q.z()));
      rows_.push_back(static_cast<float>((q - sensor).norm() / 10.0));
    }
    net_.run_points(rows_.data(), points.size(), 4);
    // Only what the input did not already show: the map has the observed cells itself.
    net_.occupied_voxels(voxels_, /*exclude_input_occupied=*/true);
    // Only near what the input showed above the floor (the floor supports nothing: next to it
    // is where the robot drives). Far from every seen surface the shipped model's new voxels
    // are mostly wrong (docs/model.md).
    const bool all = support_cells_ < 0;
    if (!all) ssc::dilate_occupancy(net_.input_occupancy(), net_.geometry(), support_cells_, floor_layer_, support_, scratch_);
    // Nothing below the floor (local z < 0, the network's floor class): the map has the floor
    // itself (LocalMapOptions::floor_height, not inflated), whereas predicted cells are inflated
    // like obstacles, and inflated floor cells reach the body of a robot standing on the floor
    // (every plan then fails with StartInCollision).
    const ssc::GridGeometry& g = net_.geometry();
    std::vector<Eigen::Vector3d> out;
    out.reserve(voxels_.size());
    for (const ssc::PredictedVoxel& v : voxels_)
      if (v.z >= floor_layer_ && (all || support_[g.index(v.x, v.y, v.z)]))
        out.push_back(local_to_world.apply(Eigen::Vector3d(v.centre[0], v.centre[1], v.centre[2])));
    return out;
  }

 private:
  ssc::Lbscnet net_;
  int support_cells_ = -1;
  int floor_layer_ = 0;
  std::vector<float> rows_;
  std::vector<ssc::PredictedVoxel> voxels_;
  std::vector<std::uint8_t> support_, scratch_;
};

}  // namespace

PredictorChoice make_predictor(const std::string& weights_path, int support_cells) {
  PredictorChoice c;
  if (weights_path.empty() || weights_path == kNoWeights) {
    c.message = "no network: map and planner only";
    return c;
  }
  const std::string path = weights_path == kDefaultWeights ? default_weights_path() : weights_path;
  ssc::LbscnetOptions opt;
  opt.labels = true;
  ssc::Lbscnet net = ssc::Lbscnet::load(path, opt);  // throws for a bad file
  c.message = "network: " + net.config().name + " (" + path + ")";
  c.predictor = std::make_unique<LbscnetPredictor>(std::move(net), support_cells);
  return c;
}

}  // namespace henav::pipeline_detail

namespace henav {

std::vector<std::string> default_weights_candidates() {
  std::vector<std::string> c;
#ifdef HENAV_MODEL_SOURCE_DIR
  c.push_back(std::string(HENAV_MODEL_SOURCE_DIR) + "/" + kDefaultWeightsFile);
#endif
#ifdef HENAV_MODEL_INSTALL_DIR
  c.push_back(std::string(HENAV_MODEL_INSTALL_DIR) + "/" + kDefaultWeightsFile);
#endif
  return c;
}

std::string default_weights_path() {
  const std::vector<std::string> candidates = default_weights_candidates();
  std::string looked;
  for (const std::string& p : candidates) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec)) return p;
    looked += (looked.empty() ? "" : ", ") + p;
  }
  throw Error(ErrorCode::IoError,
              std::string("the default network weights (") + kDefaultWeightsFile +
                  ") are missing; looked in: " + (looked.empty() ? "(no places configured)" : looked) +
                  ". Install henav, pass a weights path, or \"none\" to run without the network",
              "default_weights_path");
}

}  // namespace henav
