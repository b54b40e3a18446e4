// `henav eval`: scene-completion metrics over a directory of predictions against ground truth
// (ssc::CompletionMetrics: the official semantic-kitti-api evaluation). tools/ssc_metrics.py
// computes the same numbers in Python.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "henav/core/error.hpp"
#include "henav/ssc/kitti_io.hpp"
#include "henav/ssc/metrics.hpp"

namespace henav::cli {
namespace {

struct EvalArgs {
  std::string gt;
  std::string pred;
  std::vector<int> grid{256, 256, 32};
  int classes = 20;
  std::string labels = "raw";
  bool json = false;
};

void run_eval(const EvalArgs& a) {
  namespace fs = std::filesystem;
  namespace kitti = ssc::kitti;
  const kitti::GridSize g{a.grid[0], a.grid[1], a.grid[2]};
  const bool raw = a.labels == "raw";
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(a.gt, ec))
    if (e.path().extension() == ".label") names.push_back(e.path().stem().string());
  if (ec) throw Error(ErrorCode::IoError, "cannot list " + a.gt + ": " + ec.message());
  if (names.empty()) throw Error(ErrorCode::InvalidInput, a.gt + ": no .label files");
  std::sort(names.begin(), names.end());
  ssc::CompletionMetrics metrics(a.classes);
  for (const std::string& n : names) {
    const std::string gt_path = (fs::path(a.gt) / (n + ".label")).string();
    const std::string pred_path = (fs::path(a.pred) / (n + ".label")).string();
    std::vector<std::uint16_t> gt = kitti::read_labels(gt_path, g);
    std::vector<std::uint16_t> pred = kitti::read_labels(pred_path, g);
    if (raw) {
      gt = kitti::to_train_ids(gt);
      pred = kitti::to_train_ids(pred);
    }
    const fs::path inv = fs::path(a.gt) / (n + ".invalid");
    std::vector<std::uint8_t> invalid;
    if (fs::exists(inv)) invalid = kitti::read_bits(inv.string(), g);
    try {
      metrics.add(pred, gt, invalid.empty() ? nullptr : &invalid);
    } catch (const Error& e) {
      throw Error(e.code(), pred_path + ": " + e.what());
    }
  }
  const ssc::CompletionScores s = metrics.scores();
  if (a.json) {
    std::ostringstream o;
    o.precision(17);
    o << "{\"completion_iou\": " << s.completion_iou << ", \"precision\": " << s.precision
      << ", \"recall\": " << s.recall << ", \"miou\": " << s.miou << ", \"class_iou\": [";
    for (std::size_t c = 0; c < s.class_iou.size(); ++c) o << (c ? ", " : "") << s.class_iou[c];
    o << "], \"counted\": " << s.counted << ", \"frames\": " << names.size() << "}";
    std::printf("%s\n", o.str().c_str());
    return;
  }
  std::printf("%zu frames, %llu voxels evaluated\n", names.size(), static_cast<unsigned long long>(s.counted));
  std::printf("completion IoU %.4f  precision %.4f  recall %.4f  mIoU %.4f\n", s.completion_iou, s.precision,
              s.recall, s.miou);
  for (std::size_t c = 1; c < s.class_iou.size(); ++c) std::printf("  class %2zu IoU %.4f\n", c, s.class_iou[c]);
}

}  // namespace

void add_eval_command(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  auto* cmd = app.add_subcommand("eval", "Scene-completion metrics (completion IoU, precision, recall, mIoU) of "
                                         "predicted .label grids against ground truth");
  cmd->add_option("--gt", args->gt, "Ground-truth directory: NAME.label and optionally NAME.invalid")
      ->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--pred", args->pred, "Prediction directory: NAME.label for every ground-truth NAME")
      ->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--grid", args->grid, "Grid size x y z")->expected(3)->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--classes", args->classes, "Classes including 0 = empty")->check(CLI::Range(2, 255))
      ->capture_default_str();
  cmd->add_option("--labels", args->labels,
                  "raw: SemanticKITTI raw ids, mapped by the completion learning map; train: class ids as they are "
                  "(henav datasets)")
      ->check(CLI::IsMember({"raw", "train"}))->capture_default_str();
  cmd->add_flag("--json", args->json, "Print one JSON object");
  cmd->callback([args] { run_eval(*args); });
}

}  // namespace henav::cli
