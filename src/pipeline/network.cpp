#include "network.hpp"

#include <array>
#include <cmath>
#include <utility>

#include "henav/core/error.hpp"
#include "henav/ssc/lbscnet.hpp"

namespace henav::pipeline_detail {
namespace {

// LBSCNet on the robot-local frame of its weight file (docs/lbscnet-reference.md): yaw-aligned
// with the body, gravity-aligned, x forward from the robot's position, y left, z = height above
// the world floor. Rows are (x, y, z, r) with r = |p - sensor| / 10.
class LbscnetPredictor final : public Predictor {
 public:
  explicit LbscnetPredictor(ssc::Lbscnet net) : net_(std::move(net)) {}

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
      const Eigen::Vector3d q = world_to_local.apply(body_to_world.apply(pb));
      rows_.push_back(static_cast<float>(q.x()));
      rows_.push_back(static_cast<float>(q.y()));
      rows_.push_back(static_cast<float>(q.z()));
      rows_.push_back(static_cast<float>((q - sensor).norm() / 10.0));
    }
    net_.run_points(rows_.data(), points.size(), 4);
    // Only what the input did not already show: the map has the observed cells itself.
    net_.occupied_centres(centres_, /*exclude_input_occupied=*/true);
    std::vector<Eigen::Vector3d> out;
    out.reserve(centres_.size());
    for (const auto& c : centres_) out.push_back(local_to_world.apply(Eigen::Vector3d(c[0], c[1], c[2])));
    return out;
  }

 private:
  ssc::Lbscnet net_;
  std::vector<float> rows_;
  std::vector<std::array<float, 3>> centres_;
};

}  // namespace

PredictorChoice make_predictor(const std::string& weights_path) {
  PredictorChoice c;
  if (weights_path.empty()) {
    c.message = "no network: map and planner only";
    return c;
  }
  ssc::LbscnetOptions opt;
  opt.labels = true;
  ssc::Lbscnet net = ssc::Lbscnet::load(weights_path, opt);  // throws for a bad file
  c.message = "network: " + net.config().name + " (" + weights_path + ")";
  c.predictor = std::make_unique<LbscnetPredictor>(std::move(net));
  return c;
}

}  // namespace henav::pipeline_detail
