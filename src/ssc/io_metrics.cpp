#include "henav/ssc/metrics.hpp"

#include <algorithm>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/kitti_io.hpp"

namespace henav::ssc {

CompletionMetrics::CompletionMetrics(int num_classes) : classes_(num_classes) {
  if (num_classes < 2 || num_classes > 255)
    throw Error(ErrorCode::InvalidArgument, "CompletionMetrics: num_classes must be in 2..255, got " +
                                                std::to_string(num_classes));
  conf_.assign(static_cast<std::size_t>(classes_) * classes_, 0);
}

void CompletionMetrics::add(const std::vector<std::uint16_t>& prediction, const std::vector<std::uint16_t>& ground_truth,
                            const std::vector<std::uint8_t>* invalid) {
  if (prediction.size() != ground_truth.size() || (invalid && invalid->size() != ground_truth.size()))
    throw Error(ErrorCode::InvalidArgument, "CompletionMetrics::add: prediction, ground truth and invalid sizes differ");
  add(prediction.data(), ground_truth.data(), invalid ? invalid->data() : nullptr, prediction.size());
}

void CompletionMetrics::add(const std::uint16_t* prediction, const std::uint16_t* ground_truth,
                            const std::uint8_t* invalid, std::size_t count) {
  const auto c = static_cast<std::uint16_t>(classes_);
  // Validate first so a bad frame leaves the matrix as it was.
  for (std::size_t i = 0; i < count; ++i) {
    if (ground_truth[i] == kitti::kIgnoreLabel || (invalid && invalid[i])) continue;
    if (ground_truth[i] >= c || prediction[i] >= c)
      throw Error(ErrorCode::InvalidInput, "CompletionMetrics::add: voxel " + std::to_string(i) + " has prediction " +
                                               std::to_string(prediction[i]) + " / ground truth " +
                                               std::to_string(ground_truth[i]) + " outside 0.." +
                                               std::to_string(classes_ - 1));
  }
  for (std::size_t i = 0; i < count; ++i) {
    if (ground_truth[i] == kitti::kIgnoreLabel || (invalid && invalid[i])) continue;
    ++conf_[static_cast<std::size_t>(prediction[i]) * classes_ + ground_truth[i]];
  }
}

void CompletionMetrics::merge(const CompletionMetrics& other) {
  if (other.classes_ != classes_) throw Error(ErrorCode::InvalidArgument, "CompletionMetrics::merge: class counts differ");
  for (std::size_t i = 0; i < conf_.size(); ++i) conf_[i] += other.conf_[i];
}

void CompletionMetrics::reset() { std::fill(conf_.begin(), conf_.end(), 0); }

CompletionScores CompletionMetrics::scores() const {
  CompletionScores s;
  const int n = classes_;
  double tp = 0, fp = 0, fn = 0, pred_occ = 0, gt_occ = 0, total = 0;
  std::vector<double> row(n, 0.0), col(n, 0.0);
  for (int p = 0; p < n; ++p)
    for (int g = 0; g < n; ++g) {
      const double v = static_cast<double>(confusion(p, g));
      row[p] += v;
      col[g] += v;
      total += v;
      if (p > 0 && g > 0) tp += v;
      if (p > 0 && g == 0) fp += v;
      if (p == 0 && g > 0) fn += v;
      if (p > 0) pred_occ += v;
      if (g > 0) gt_occ += v;
    }
  s.counted = static_cast<std::uint64_t>(total);
  s.completion_iou = tp + fp + fn > 0 ? tp / (tp + fp + fn) : 0.0;
  s.precision = pred_occ > 0 ? tp / pred_occ : 0.0;
  s.recall = gt_occ > 0 ? tp / gt_occ : 0.0;
  s.class_iou.resize(n);
  double sum = 0.0;
  for (int c = 0; c < n; ++c) {
    const double tpc = static_cast<double>(confusion(c, c));
    s.class_iou[c] = tpc / (tpc + (row[c] - tpc) + (col[c] - tpc) + 1e-15);
    if (c > 0) sum += s.class_iou[c];
  }
  s.miou = sum / (n - 1);
  return s;
}

}  // namespace henav::ssc
