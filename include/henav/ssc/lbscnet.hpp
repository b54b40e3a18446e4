#pragma once
// LBSCNet inference (lbscnet-spec.md §1-§3): load a henav weight file, run on a point cloud
// (or a voxel grid), get per-voxel labels and/or occupancy probabilities plus the grid geometry.
//
//   henav::ssc::LbscnetOptions opt;
//   opt.context.threads = 2;
//   auto net = henav::ssc::Lbscnet::load("robot_local.hnw", opt);   // validates everything
//   net.run_points(cloud.data(), cloud.size() / 4);                 // (x, y, z, r) rows
//   std::vector<std::array<float, 3>> centres;
//   net.occupied_centres(centres);                                  // input frame, metres
//
// Configuration: everything (grid, voxel size, origin, classes, channel widths) comes from the
// weight file's metadata (docs/lbscnet-reference.md, "Metadata"); `semantickitti` and the
// robot-local configuration are the same graph with different numbers.
//
// Memory: all dense activations and workspaces (completion branch, BEV U-Net, head, the
// semantic BEV maps) live in one Arena sized once at load time for the file's grid, huge-page
// advised and pre-faulted, and reused for every frame: the dense part allocates nothing per
// frame. The sparse branch depends on the cloud: its per-voxel feature buffers and the point
// buffers (pre-sized by LbscnetOptions::max_points) keep their capacity and only grow for a
// larger cloud than any before, but the per-frame coordinate sets and submanifold rulebooks are
// rebuilt (the active set changes every frame) and allocate in proportion to the occupied voxels.
// Labels / probabilities are owned buffers sized at load time.
//
// Threads: LbscnetOptions::context (henav::ssc::Context) is passed to every op; the library
// starts no threads of its own beyond what the context asks for. Not thread-safe: one
// Lbscnet per inference thread (they may share nothing but the file on disk).
//
// Errors: load() throws henav::Error with the weight reader's codes (BadMagic, Truncated,
// ChecksumMismatch, ...), MissingTensor / ShapeMismatch / UnexpectedTensor when the file does
// not match the graph its metadata describes, ParseError for missing or malformed metadata and
// Unsupported for an architecture other than lbscnet v1. No half-loaded object is ever
// returned. run_*() throw henav::Error(InvalidInput) for NaN / infinite points (before any
// output changes) and InvalidArgument for a wrong stride or a null pointer.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/weights.hpp"

namespace henav::ssc {

// The graph's numbers, as read from the weight file's metadata.
struct HENAV_API LbscnetConfig {
  std::string name;                        // lbscnet.config ("semantickitti", "robot_local", ...)
  std::string frame;                       // lbscnet.frame: what the input frame is
  std::array<int, 3> grid{256, 256, 32};   // voxels (x, y, z) at scale 1
  std::array<float, 3> voxel_size{0.2f, 0.2f, 0.2f};  // metres
  std::array<float, 3> origin{0.0f, -25.6f, -2.0f};   // lim_min: outer corner of voxel (0, 0, 0)
  int num_classes = 20;                    // incl. 0 = empty
  std::vector<std::string> class_names;    // may be empty
  int sem_base = 32;                       // S: SFE widths (S, 2S, 4S), U-Net (2S, 4S, 8S, 16S, 16S)
  std::array<int, 3> com_channels{16, 32, 64};
  int vfe_hidden = 16;
  float centre_voxel_size = 0.2f;          // the grid-centre quirk (spec §1.2)
  float crop_margin = 1e-4f;
  std::vector<int> pool_scales{2, 4, 6, 8};  // SGFE context pooling sizes
  float bn_eps = 1e-5f;                    // the unfolded input BatchNorm

  std::array<float, 3> lim_max() const noexcept;
  std::array<int, 5> unet_channels() const noexcept;
  // CCA_k width c_k * Z / 2^(k+1), k = 0..2.
  std::array<int, 3> cca_channels() const noexcept;
  // Checks the graph's constraints (x, y multiples of 16, z of 8, S multiple of 8, c3*Z/8 = 8S,
  // ...); the message names the bad field.
  Status validate() const;
  // Reads the lbscnet.* and henav.* keys; ParseError naming a missing or mistyped key,
  // InvalidArgument (from validate()) for inconsistent numbers.
  static LbscnetConfig from_metadata(const Metadata& metadata);
};

// Where the voxels are. Voxel (x, y, z) covers [origin + i * voxel_size, + voxel_size) per axis
// in the input frame; flat index (x * Y + y) * Z + z (z fastest, SemanticKITTI order).
struct GridGeometry {
  std::array<int, 3> dims{0, 0, 0};
  std::array<float, 3> voxel_size{0.0f, 0.0f, 0.0f};
  std::array<float, 3> origin{0.0f, 0.0f, 0.0f};

  std::size_t voxel_count() const noexcept {
    return static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]) *
           static_cast<std::size_t>(dims[2]);
  }
  std::size_t index(int x, int y, int z) const noexcept {
    return (static_cast<std::size_t>(x) * static_cast<std::size_t>(dims[1]) +
            static_cast<std::size_t>(y)) * static_cast<std::size_t>(dims[2]) +
           static_cast<std::size_t>(z);
  }
  std::array<float, 3> centre(int x, int y, int z) const noexcept {
    return {origin[0] + (static_cast<float>(x) + 0.5f) * voxel_size[0],
            origin[1] + (static_cast<float>(y) + 0.5f) * voxel_size[1],
            origin[2] + (static_cast<float>(z) + 0.5f) * voxel_size[2]};
  }
};

struct HENAV_API LbscnetOptions {
  Context context{};            // threads, reference kernels, ISA cap
  bool labels = true;           // compute per-voxel labels (fused head + argmax)
  bool occupancy = false;       // also compute 1 - softmax(logits)[empty] per voxel
  std::size_t max_points = 131072;  // point buffers pre-sized for clouds up to this many points
  bool keep_stages = false;     // keep every parity stage of spec §10 (tests; costs memory)
  bool profile_ops = false;     // time every op of the frame (op_timings(); adds a clock read per op)
  ReadOptions read{};           // weight file reading (checksums on by default)

  Status validate() const;      // names the bad field
};

// Wall-clock milliseconds of the last run, by stage.
struct LbscnetTimings {
  double voxelize_ms = 0;  // crop, quantise, unique voxels, occupancy grid, point features + VFE
  double network_ms = 0;   // semantic branch, completion branch, BEV U-Net (up to up4)
  double head_ms = 0;      // outc + argmax (+ occupancy probability)
  double total_ms = 0;
};

// One voxel predicted non-empty.
struct PredictedVoxel {
  std::array<float, 3> centre{};  // input frame, metres
  std::int32_t x = 0, y = 0, z = 0;
  std::uint8_t label = 0;         // > 0
};

// Voxels within `radius` cells (Chebyshev, in x, y and z) of a non-zero voxel of `grid` whose z
// index is >= min_z (layers below it never count as support): `out[i]` = 1, else 0; `grid` and
// `out` are [x][y][z] as GridGeometry::index. radius < 0 marks every voxel. `scratch` is working
// memory: pass the same vector every frame and nothing is allocated after the first. The Pipeline
// keeps only predictions near what the input showed (PipelineOptions::prediction_support_cells).
HENAV_API void dilate_occupancy(const std::uint8_t* grid, const GridGeometry& geometry, int radius, int min_z,
                                std::vector<std::uint8_t>& out, std::vector<std::uint8_t>& scratch);

// A parity stage of the last run (keep_stages): dense stages as [C, D, H, W] in PyTorch's
// order (row-major, D = z, H = y, W = x; 2-D maps have D = 1); sparse stages as [rows, C]
// with coords (x, y, z) per row in `coords`.
struct LbscnetStage {
  std::string name;
  std::array<int, 4> shape{0, 0, 0, 0};   // dense: C, D, H, W; sparse: rows, C, 0, 0
  bool sparse = false;
  std::vector<float> data;
  std::vector<std::int32_t> coords;       // sparse only: rows x 3 (x, y, z)
};

namespace detail {
class LbscnetGraph;
}  // namespace detail

class HENAV_API Lbscnet {
 public:
  // Opens, validates and binds a weight file (strict: every tensor the graph needs with the
  // right shape, nothing else), builds the graph and sizes the arena for the file's grid.
  static Lbscnet load(const std::string& path, const LbscnetOptions& options = {});
  static Lbscnet from_weights(const WeightFile& weights, const LbscnetOptions& options = {});

  Lbscnet(Lbscnet&&) noexcept;
  Lbscnet& operator=(Lbscnet&&) noexcept;
  Lbscnet(const Lbscnet&) = delete;
  Lbscnet& operator=(const Lbscnet&) = delete;
  ~Lbscnet();

  const LbscnetConfig& config() const noexcept;
  const GridGeometry& geometry() const noexcept;
  const LbscnetOptions& options() const noexcept;
  // Changes threads / reference mode; re-prepares the ops (allocates; not per frame).
  void set_context(const Context& context);

  // Point cloud in the network's input frame (config().frame): n rows of `stride` floats,
  // (x, y, z) or (x, y, z, r) with stride 3 or 4 (more columns are ignored). Without r,
  // r = |p| / 10 (HE-Nav's convention, spec §9.2). Points outside the grid are dropped
  // (SSC-RS's crop, spec §1.2). The dense occupancy input is the scale-1 voxelisation of the
  // same points (the consistent-frame choice of spec §9.3).
  void run_points(const float* points, std::size_t n, int stride = 4);
  // Same, with an explicit occupancy grid (dims() voxels, flat index as GridGeometry::index,
  // non-zero = occupied) for the completion branch and the U-Net input.
  void run_points(const float* points, std::size_t n, int stride, const std::uint8_t* occupancy);
  // Voxel grid only: the semantic branch sees one point at each occupied voxel's centre
  // (r = |centre| / 10), as HE-Nav's ROS glue fed planner cell centres.
  void run_voxels(const std::uint8_t* occupancy);

  // ---- Results of the last run (valid until the next run) ----
  const GridGeometry& grid() const noexcept { return geometry(); }
  // Labels [x][y][z] (GridGeometry::index), 0 = empty; nullptr unless options().labels.
  const std::uint8_t* labels() const noexcept;
  // P(occupied) = 1 - softmax(logits)[0] per voxel; nullptr unless options().occupancy.
  const float* occupancy_probability() const noexcept;
  // Centres (input frame) of the voxels whose label is not empty (needs options().labels).
  // With `exclude_input_occupied`, voxels that were occupied in the input grid are skipped
  // (HE-Nav's "new voxels"). `out` is cleared; its capacity is reused.
  void occupied_centres(std::vector<std::array<float, 3>>& out,
                        bool exclude_input_occupied = false) const;
  void occupied_voxels(std::vector<PredictedVoxel>& out, bool exclude_input_occupied = false) const;
  // Occupancy input of the last run, [x][y][z] 0/1.
  const std::uint8_t* input_occupancy() const noexcept;
  std::size_t kept_points() const noexcept;     // points inside the grid in the last run
  std::size_t active_voxels() const noexcept;   // occupied scale-1 voxels of the points
  const LbscnetTimings& timings() const noexcept;
  // With options().profile_ops: (op, wall ms) of the last run in execution order.
  struct OpTiming {
    const char* op;
    double ms;
  };
  const std::vector<OpTiming>& op_timings() const noexcept;
  // Arena bytes (activations and workspaces of the dense part).
  std::size_t arena_bytes() const noexcept;
  // Nominal dense multiply-accumulates per frame (convs, CCAs, head), for reporting.
  std::int64_t dense_macs() const noexcept;

  // ---- Parity (options().keep_stages) ----
  // Names: vox_features, sfe1..3, sgfe1..3, bev_dense, proj1_bev..proj3_bev, res1..3,
  // bev_1..bev_3, x1, x2f, x3f, x4f, x5, logits ([classes*Z, 1, Y, X]). Empty without keep_stages.
  const std::vector<LbscnetStage>& stages() const noexcept;
  const LbscnetStage* stage(std::string_view name) const noexcept;

 private:
  Lbscnet() = default;
  std::unique_ptr<detail::LbscnetGraph> g_;
};

}  // namespace henav::ssc
