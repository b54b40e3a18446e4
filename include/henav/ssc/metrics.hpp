#pragma once
// Semantic scene completion metrics as the official semantic-kitti-api evaluate_completion.py
// and LBSCNet's utils/metrics.py compute them (lbscnet-spec.md §5): ONE confusion matrix
// (rows = prediction, columns = ground truth) accumulated over the whole split; voxels whose
// ground truth is 255 or that are marked invalid are not counted; occluded voxels are.
//   completion IoU = TP / (TP + FP + FN), TP = sum conf[1:,1:], FP = sum conf[1:,0], FN = sum conf[0,1:]
//   precision = TP / sum conf[1:,:], recall = TP / sum conf[:,1:]
//   IoU_c = tp_c / (tp_c + fp_c + fn_c + 1e-15); mIoU = mean over classes 1..C-1 (absent -> 0)
// Inputs are train ids (the official tool reads raw ids and applies the completion map first:
// use kitti::to_train_ids). Precision and recall of an empty denominator are 0.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "henav/export.hpp"

namespace henav::ssc {

struct CompletionScores {
  double completion_iou = 0.0;
  double precision = 0.0;
  double recall = 0.0;
  double miou = 0.0;                // over classes 1..C-1
  std::vector<double> class_iou;    // size C; [0] is the IoU of "empty"
  std::uint64_t counted = 0;        // voxels that entered the matrix
};

class HENAV_API CompletionMetrics {
 public:
  // Throws henav::Error(InvalidArgument) unless 2 <= num_classes <= 255.
  explicit CompletionMetrics(int num_classes = 20);

  int num_classes() const { return classes_; }
  // Adds one frame. invalid may be null (nothing invalid). Ground truth 255 is skipped; a
  // ground truth or prediction outside 0..C-1 (other than a ground-truth 255) throws
  // henav::Error(InvalidInput) and leaves the matrix unchanged. The vectors must have equal sizes
  // (InvalidArgument otherwise).
  void add(const std::vector<std::uint16_t>& prediction, const std::vector<std::uint16_t>& ground_truth,
           const std::vector<std::uint8_t>* invalid = nullptr);
  void add(const std::uint16_t* prediction, const std::uint16_t* ground_truth, const std::uint8_t* invalid,
           std::size_t count);
  void merge(const CompletionMetrics& other);  // same num_classes (InvalidArgument otherwise)
  void reset();

  // conf(pred, gt)
  std::uint64_t confusion(int prediction, int ground_truth) const {
    return conf_[static_cast<std::size_t>(prediction) * classes_ + ground_truth];
  }
  CompletionScores scores() const;

 private:
  int classes_;
  std::vector<std::uint64_t> conf_;
};

}  // namespace henav::ssc
