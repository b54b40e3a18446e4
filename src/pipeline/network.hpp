#pragma once
// The network hook of the Pipeline (private). The perception thread hands the robot-frame
// points of each sensor input to a Predictor and inserts what it returns (world frame) into the
// map's prediction layer. make_predictor is the one place that knows which network exists.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "henav/core/types.hpp"

namespace henav::pipeline_detail {

class Predictor {
 public:
  virtual ~Predictor() = default;
  // points: sensor-input points in the robot (body) frame; body_to_world: their pose. Returns the
  // world-frame centres of the voxels predicted occupied.
  virtual std::vector<Eigen::Vector3d> predict(const std::vector<Eigen::Vector3d>& points,
                                               const Pose& body_to_world) = 0;
};

struct PredictorChoice {
  std::unique_ptr<Predictor> predictor;  // null: no network
  std::string message;                   // for PipelineStatus::network_message
};

// Empty path: no network ("no network: map and planner only"). Otherwise loads the LBSCNet
// weights (throwing what ssc::Lbscnet::load throws for a missing or bad file); the predictor
// returns new voxels within support_cells of the input's occupied voxels (-1: all).
PredictorChoice make_predictor(const std::string& weights_path, int support_cells);

}  // namespace henav::pipeline_detail
