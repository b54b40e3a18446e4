#pragma once
// Stage-by-stage parity of henav::ssc::Lbscnet against a fixture written by
// tools/lbscnet/make_fixture.py (weights.hnw + fixture.hnw; layout in docs/ssc/lbscnet.md).
// Shared by the unit test (committed fixtures) and henav_lbscnet_parity (the live torch test).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <unordered_map>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/ssc/lbscnet.hpp"
#include "henav/ssc/weights.hpp"

namespace henav::ssc::testing {

struct StageParity {
  std::string name;
  double max_abs = 0;   // max |henav - reference|
  double scale = 0;     // max |reference|
  std::size_t values = 0;
  bool ok = false;
  std::string problem;  // shape / row mismatch, empty if compared
};

struct ParityReport {
  std::vector<StageParity> stages;
  double argmax_agreement = 0;  // fraction of voxels whose label equals the reference argmax
  std::size_t voxels = 0;
  bool ok = false;
  std::string config;
  double total_ms = 0;

  std::string summary() const {
    std::string s = "config " + config + "\n";
    char buf[256];
    for (const StageParity& st : stages) {
      std::snprintf(buf, sizeof buf, "  %-14s max|err| %.3e  scale %.3e  rel %.3e  %s %s\n", st.name.c_str(), st.max_abs,
                    st.scale, st.scale > 0 ? st.max_abs / st.scale : st.max_abs, st.ok ? "ok  " : "FAIL",
                    st.problem.c_str());
      s += buf;
    }
    std::snprintf(buf, sizeof buf, "  argmax agreement %.6f over %zu voxels  %s\n", argmax_agreement, voxels,
                  argmax_agreement >= 0.9999 ? "ok" : "FAIL");
    return s + buf;
  }
};

inline const char* const kParityStages[] = {"vox_features", "sfe1", "sfe2", "sfe3", "sgfe1", "sgfe2", "sgfe3",
                                            "bev_dense", "proj1_bev", "proj2_bev", "proj3_bev", "res1", "res2",
                                            "res3", "bev_1", "bev_2", "bev_3", "x1", "x2f", "x3f", "x4f", "x5",
                                            "logits"};

// rel_tol: max |err| <= rel_tol * max |reference| per stage; min_agreement for the labels.
inline ParityReport check_lbscnet_parity(const std::string& dir, const Context& ctx, double rel_tol = 1e-4,
                                         double min_agreement = 0.9999) {
  LbscnetOptions opt;
  opt.context = ctx;
  opt.keep_stages = true;
  Lbscnet net = Lbscnet::load(dir + "/weights.hnw", opt);
  const WeightFile fx = WeightFile::open(dir + "/fixture.hnw");
  ParityReport rep;
  rep.config = net.config().name;
  const TensorInfo& pinfo = fx.at("input.points");
  if (pinfo.shape.size() != 2 || pinfo.shape[1] != 4)
    throw Error(ErrorCode::ShapeMismatch, "input.points must be [N, 4]", dir);
  const auto pts = fx.f32("input.points");
  const TensorInfo& oinfo = fx.at("input.occupancy");
  const GridGeometry& g = net.geometry();
  if (oinfo.dtype != DType::U8 || oinfo.num_elements != g.voxel_count())
    throw Error(ErrorCode::ShapeMismatch, "input.occupancy must be u8 [X, Y, Z] of the weights' grid", dir);
  const auto occ = fx.bytes(oinfo);
  net.run_points(pts.data(), pinfo.shape[0], 4, occ.data());
  rep.total_ms = net.timings().total_ms;
  bool all = true;
  for (const char* name : kParityStages) {
    StageParity sp;
    sp.name = name;
    const LbscnetStage* st = net.stage(name);
    const TensorInfo* ri = fx.find(std::string("stage.") + name);
    if (!st || !ri) {
      sp.problem = !st ? "henav did not keep the stage" : "fixture lacks the stage";
      rep.stages.push_back(sp);
      all = false;
      continue;
    }
    const auto ref = fx.f32(ri->name);
    for (float v : ref) sp.scale = std::max(sp.scale, static_cast<double>(std::fabs(v)));
    if (st->sparse) {
      const TensorInfo& ci = fx.at(ri->name + ".coords");
      const auto* rc = reinterpret_cast<const std::int32_t*>(fx.bytes(ci).data());
      const std::size_t rows = ri->shape.at(0), ch = ri->shape.at(1);
      if (rows != static_cast<std::size_t>(st->shape[0]) || ch != static_cast<std::size_t>(st->shape[1])) {
        sp.problem = "rows x channels " + std::to_string(st->shape[0]) + " x " + std::to_string(st->shape[1]) +
                     ", reference " + std::to_string(rows) + " x " + std::to_string(ch);
      } else {
        std::unordered_map<std::uint64_t, std::size_t> row_of;
        auto key = [](const std::int32_t* c) {
          return (static_cast<std::uint64_t>(c[0]) << 42) | (static_cast<std::uint64_t>(c[1]) << 21) |
                 static_cast<std::uint64_t>(c[2]);
        };
        for (std::size_t r = 0; r < rows; ++r) row_of[key(rc + 3 * r)] = r;
        for (std::size_t r = 0; r < rows && sp.problem.empty(); ++r) {
          const auto it = row_of.find(key(st->coords.data() + 3 * r));
          if (it == row_of.end()) {
            sp.problem = "voxel (" + std::to_string(st->coords[3 * r]) + ", " + std::to_string(st->coords[3 * r + 1]) +
                         ", " + std::to_string(st->coords[3 * r + 2]) + ") is not in the reference";
            break;
          }
          for (std::size_t c = 0; c < ch; ++c)
            sp.max_abs = std::max(sp.max_abs, static_cast<double>(std::fabs(st->data[r * ch + c] - ref[it->second * ch + c])));
        }
        sp.values = rows * ch;
      }
    } else {
      // dense: reference [C, D, H, W] or [C, H, W]
      std::vector<std::uint64_t> want{static_cast<std::uint64_t>(st->shape[0]), static_cast<std::uint64_t>(st->shape[1]),
                                      static_cast<std::uint64_t>(st->shape[2]), static_cast<std::uint64_t>(st->shape[3])};
      std::vector<std::uint64_t> have = ri->shape;
      if (have.size() == 3) have.insert(have.begin() + 1, 1);
      if (have != want) {
        sp.problem = "shape " + shape_to_string(want) + ", reference " + shape_to_string(ri->shape);
      } else {
        for (std::size_t i = 0; i < ref.size(); ++i)
          sp.max_abs = std::max(sp.max_abs, static_cast<double>(std::fabs(st->data[i] - ref[i])));
        sp.values = ref.size();
      }
    }
    sp.ok = sp.problem.empty() && std::isfinite(sp.max_abs) && sp.max_abs <= rel_tol * sp.scale;
    all = all && sp.ok;
    rep.stages.push_back(sp);
  }
  const TensorInfo& pi = fx.at("output.pred");
  const auto pred = fx.bytes(pi);
  rep.voxels = g.voxel_count();
  std::size_t same = 0;
  if (pred.size() == rep.voxels)
    for (std::size_t i = 0; i < rep.voxels; ++i) same += net.labels()[i] == pred[i] ? 1 : 0;
  rep.argmax_agreement = rep.voxels ? static_cast<double>(same) / static_cast<double>(rep.voxels) : 0.0;
  rep.ok = all && rep.argmax_agreement >= min_agreement;
  return rep;
}

}  // namespace henav::ssc::testing
