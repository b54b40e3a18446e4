// The LBSCNet graph and inference API: stage-by-stage parity with the PyTorch reference on the
// committed fixtures (tests/data/lbscnet, written by tools/lbscnet/make_fixture.py), reuse across
// frames, the point / voxel entry points, the occupied-centre output and load-time validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "henav/core/error.hpp"
#include "henav/ssc/lbscnet.hpp"
#include "unit/ssc/lbscnet_parity.hpp"
#include "unit/ssc/weights_test_writer.hpp"

using namespace henav::ssc;
using henav::ErrorCode;
using namespace henav_test;

namespace {

const std::string kData = HENAV_LBSCNET_TEST_DATA;
const char* const kFixtures[] = {"semantickitti_tiny", "robot_local_tiny"};

void expect_parity(const std::string& name, const Context& ctx) {
  const auto rep = henav::ssc::testing::check_lbscnet_parity(kData + "/" + name, ctx);
  for (const auto& st : rep.stages) {
    SCOPED_TRACE("stage " + st.name);
    EXPECT_TRUE(st.problem.empty()) << st.problem;
    EXPECT_GT(st.values, 0u);
    EXPECT_LE(st.max_abs, 1e-4 * st.scale) << "max |err| " << st.max_abs << " scale " << st.scale;
  }
  EXPECT_GE(rep.argmax_agreement, 0.9999);
  EXPECT_TRUE(rep.ok) << rep.summary();
  std::printf("%s", rep.summary().c_str());
}

struct Fixture {
  std::vector<float> points;
  std::vector<std::uint8_t> occupancy;
};

Fixture read_fixture(const std::string& name) {
  const WeightFile fx = WeightFile::open(kData + "/" + name + "/fixture.hnw");
  Fixture f;
  const auto p = fx.f32("input.points");
  f.points.assign(p.begin(), p.end());
  const auto o = fx.bytes(fx.at("input.occupancy"));
  f.occupancy.assign(o.begin(), o.end());
  return f;
}

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A TestWriter holding the same metadata and tensors as `f` (to derive broken files).
TestWriter copy_of(const WeightFile& f) {
  TestWriter w;
  for (const auto& e : f.metadata().entries()) {
    const MetaValue& v = e.value;
    switch (v.type()) {
      case MetaType::U64: w.meta.push_back(meta_u64(e.key, v.as_u64())); break;
      case MetaType::I64: w.meta.push_back(meta_i64(e.key, v.as_i64())); break;
      case MetaType::F64: w.meta.push_back(meta_f64(e.key, v.as_f64())); break;
      case MetaType::String: w.meta.push_back(meta_str(e.key, v.as_string())); break;
      case MetaType::U64Array: w.meta.push_back(meta_u64s(e.key, v.as_u64_array())); break;
      case MetaType::I64Array: w.meta.push_back(meta_i64s(e.key, v.as_i64_array())); break;
      case MetaType::F64Array: w.meta.push_back(meta_f64s(e.key, v.as_f64_array())); break;
      case MetaType::StringArray: w.meta.push_back(meta_strs(e.key, v.as_string_array())); break;
    }
  }
  for (const TensorInfo& t : f.tensors()) {
    const auto b = f.bytes(t);
    w.tensors.push_back({t.name, static_cast<std::uint8_t>(t.dtype), t.shape, std::vector<std::uint8_t>(b.begin(), b.end())});
  }
  return w;
}

ErrorCode load_code(const TestWriter& w) {
  try {
    (void)Lbscnet::from_weights(WeightFile::from_memory(w.build().bytes));
  } catch (const henav::Error& e) {
    return e.code();
  }
  return ErrorCode::Internal;  // "no error" is never a valid expectation below
}

}  // namespace

TEST(LbscnetParity, CommittedFixturesOptimised2Threads) {
  Context ctx;
  ctx.threads = 2;
  for (const char* f : kFixtures) {
    SCOPED_TRACE(f);
    expect_parity(f, ctx);
  }
}

TEST(LbscnetParity, CommittedFixturesReferenceKernels) {
  Context ctx;
  ctx.force_reference = true;
  for (const char* f : kFixtures) {
    SCOPED_TRACE(f);
    expect_parity(f, ctx);
  }
}

TEST(Lbscnet, ConfigComesFromMetadata) {
  const Lbscnet k = Lbscnet::load(kData + "/semantickitti_tiny/weights.hnw");
  EXPECT_EQ(k.config().num_classes, 20);
  EXPECT_EQ(k.config().sem_base, 4);
  EXPECT_FLOAT_EQ(k.geometry().voxel_size[0], 0.2f);
  EXPECT_FLOAT_EQ(k.geometry().origin[1], -1.6f);
  const Lbscnet r = Lbscnet::load(kData + "/robot_local_tiny/weights.hnw");
  EXPECT_EQ(r.config().num_classes, 8);
  EXPECT_EQ(r.geometry().dims[0], 32);
  EXPECT_FLOAT_EQ(r.geometry().voxel_size[2], 0.1f);
  EXPECT_FLOAT_EQ(r.config().centre_voxel_size, 0.1f);
  EXPECT_EQ(r.config().class_names.at(2), "wall");
}

TEST(Lbscnet, ReusedAcrossFramesWithoutRemapping) {
  LbscnetOptions opt;
  opt.context.threads = 2;
  opt.occupancy = true;
  Lbscnet net = Lbscnet::load(kData + "/robot_local_tiny/weights.hnw", opt);
  const Fixture f = read_fixture("robot_local_tiny");
  const std::size_t n = f.points.size() / 4;
  const std::size_t arena = net.arena_bytes();
  net.run_points(f.points.data(), n);
  const std::vector<std::uint8_t> first(net.labels(), net.labels() + net.geometry().voxel_count());
  const std::vector<float> prob(net.occupancy_probability(), net.occupancy_probability() + first.size());
  net.run_points(f.points.data(), n / 3);  // a different frame in between
  EXPECT_EQ(net.kept_points() <= n / 3, true);
  net.run_points(f.points.data(), n);
  EXPECT_EQ(std::vector<std::uint8_t>(net.labels(), net.labels() + first.size()), first);
  EXPECT_EQ(net.arena_bytes(), arena);
  EXPECT_GT(net.timings().total_ms, 0.0);
  EXPECT_GE(net.timings().total_ms + 1e-9, net.timings().voxelize_ms + net.timings().head_ms);
  // P(occupied) = 1 - softmax(logits)[empty], checked against the logits stage in double
  ASSERT_EQ(net.stage("logits"), nullptr);  // stages are kept only on request
  LbscnetOptions so = opt;
  so.keep_stages = true;
  Lbscnet sn = Lbscnet::load(kData + "/robot_local_tiny/weights.hnw", so);
  sn.run_points(f.points.data(), n);
  const LbscnetStage* lg = sn.stage("logits");
  ASSERT_NE(lg, nullptr);
  const GridGeometry& g = net.geometry();
  const int classes = net.config().num_classes, Z = g.dims[2], H = g.dims[1], W = g.dims[0];
  double worst = 0;
  for (int x = 0; x < W; ++x)
    for (int y = 0; y < H; ++y)
      for (int z = 0; z < Z; ++z) {
        double m = -1e300, sum = 0;
        auto l = [&](int k) { return static_cast<double>(lg->data[(static_cast<std::size_t>(k * Z + z) * H + y) * W + x]); };
        for (int k = 0; k < classes; ++k) m = std::max(m, l(k));
        for (int k = 0; k < classes; ++k) sum += std::exp(l(k) - m);
        const double p_occ = 1.0 - std::exp(l(0) - m) / sum;
        worst = std::max(worst, std::fabs(p_occ - prob[g.index(x, y, z)]));
      }
  EXPECT_LE(worst, 1e-5);
}

TEST(Lbscnet, OccupiedCentresMatchLabels) {
  Lbscnet net = Lbscnet::load(kData + "/semantickitti_tiny/weights.hnw");
  const Fixture f = read_fixture("semantickitti_tiny");
  net.run_points(f.points.data(), f.points.size() / 4, 4, f.occupancy.data());
  const GridGeometry& g = net.geometry();
  std::size_t nonempty = 0, fresh = 0;
  for (std::size_t i = 0; i < g.voxel_count(); ++i) {
    nonempty += net.labels()[i] != 0;
    fresh += net.labels()[i] != 0 && !f.occupancy[i];
  }
  std::vector<std::array<float, 3>> c;
  net.occupied_centres(c);
  ASSERT_EQ(c.size(), nonempty);
  ASSERT_GT(nonempty, 0u);
  for (const auto& p : c) {
    int idx[3];
    for (int a = 0; a < 3; ++a)
      idx[a] = static_cast<int>(std::floor((p[static_cast<std::size_t>(a)] - g.origin[static_cast<std::size_t>(a)]) /
                                           g.voxel_size[static_cast<std::size_t>(a)]));
    ASSERT_TRUE(idx[0] >= 0 && idx[0] < g.dims[0] && idx[1] >= 0 && idx[1] < g.dims[1] && idx[2] >= 0 && idx[2] < g.dims[2]);
    EXPECT_NE(net.labels()[g.index(idx[0], idx[1], idx[2])], 0);
  }
  net.occupied_centres(c, true);
  EXPECT_EQ(c.size(), fresh);
  std::vector<PredictedVoxel> v;
  net.occupied_voxels(v);
  ASSERT_EQ(v.size(), nonempty);
  EXPECT_EQ(v[0].label, net.labels()[g.index(v[0].x, v[0].y, v[0].z)]);
}

// dilate_occupancy against a brute-force Chebyshev neighbourhood on seeded sparse grids of odd
// sizes (windows clipped at every face), with the layers below min_z never counted as support.
TEST(Lbscnet, DilateOccupancyIsTheChebyshevNeighbourhoodOfTheSupport) {
  GridGeometry g;
  g.dims = {7, 5, 9};
  g.voxel_size = {0.1f, 0.1f, 0.1f};
  std::uint32_t state = 12345u;
  const auto next = [&state] { return state = state * 1664525u + 1013904223u; };
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<std::uint8_t> grid(g.voxel_count(), 0);
    for (auto& c : grid) c = (next() >> 24) < 8u ? 1 : 0;  // ~3 % set
    const int radius = trial % 3, min_z = trial < 3 ? 0 : 2;
    std::vector<std::uint8_t> out, scratch;
    dilate_occupancy(grid.data(), g, radius, min_z, out, scratch);
    ASSERT_EQ(out.size(), g.voxel_count());
    std::size_t marked = 0;
    for (int x = 0; x < g.dims[0]; ++x)
      for (int y = 0; y < g.dims[1]; ++y)
        for (int z = 0; z < g.dims[2]; ++z) {
          bool near = false;
          for (int i = x - radius; i <= x + radius; ++i)
            for (int j = y - radius; j <= y + radius; ++j)
              for (int k = std::max(z - radius, min_z); k <= z + radius; ++k)
                near = near || (i >= 0 && i < g.dims[0] && j >= 0 && j < g.dims[1] && k < g.dims[2] &&
                                grid[g.index(i, j, k)] != 0);
          ASSERT_EQ(out[g.index(x, y, z)], near ? 1 : 0) << trial << ": " << x << " " << y << " " << z;
          marked += near;
        }
    EXPECT_GT(marked, 0u);
  }
  std::vector<std::uint8_t> one(g.voxel_count(), 0), out, scratch;
  one[g.index(3, 2, 4)] = 1;
  dilate_occupancy(one.data(), g, 1, 0, out, scratch);
  EXPECT_EQ(std::count(out.begin(), out.end(), 1), 27);
  dilate_occupancy(one.data(), g, 1, 5, out, scratch);  // its layer is below min_z: supports nothing
  EXPECT_EQ(std::count(out.begin(), out.end(), 1), 0);
  dilate_occupancy(one.data(), g, -1, 0, out, scratch);
  EXPECT_EQ(std::count(out.begin(), out.end(), 1), static_cast<long>(g.voxel_count()));
}

TEST(Lbscnet, PointAndVoxelEntryPoints) {
  Lbscnet net = Lbscnet::load(kData + "/robot_local_tiny/weights.hnw");
  const Fixture f = read_fixture("robot_local_tiny");
  const std::size_t n = f.points.size() / 4;
  // (x, y, z) only: r = |p| / 10, same as giving that r explicitly
  std::vector<float> xyz, xyzr;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &f.points[4 * i];
    xyz.insert(xyz.end(), {p[0], p[1], p[2]});
    xyzr.insert(xyzr.end(), {p[0], p[1], p[2], std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) / 10.0f, 99.0f});
  }
  net.run_points(xyzr.data(), n, 5);
  const std::vector<std::uint8_t> a(net.labels(), net.labels() + net.geometry().voxel_count());
  net.run_points(xyz.data(), n, 3);
  EXPECT_EQ(std::vector<std::uint8_t>(net.labels(), net.labels() + a.size()), a);
  // without an explicit grid the occupancy input is the points' own voxelisation
  EXPECT_EQ(std::vector<std::uint8_t>(net.input_occupancy(), net.input_occupancy() + a.size()), f.occupancy);
  EXPECT_EQ(net.active_voxels(), static_cast<std::size_t>(std::count(f.occupancy.begin(), f.occupancy.end(), 1)));
  net.run_voxels(f.occupancy.data());
  EXPECT_EQ(net.kept_points(), net.active_voxels());
  EXPECT_EQ(std::vector<std::uint8_t>(net.input_occupancy(), net.input_occupancy() + a.size()), f.occupancy);
  // nothing inside the grid: still runs (the original crashes), empty semantic maps
  const float far[8] = {100, 100, 100, 1, -100, 0, 0, 1};
  net.run_points(far, 2);
  EXPECT_EQ(net.kept_points(), 0u);
  EXPECT_NE(net.labels(), nullptr);
}

TEST(Lbscnet, RejectsBadPoints) {
  Lbscnet net = Lbscnet::load(kData + "/robot_local_tiny/weights.hnw");
  std::vector<float> p = {0.5f, 0.1f, 0.5f, 0.1f, 0.6f, NAN, 0.5f, 0.1f};
  try {
    net.run_points(p.data(), 2);
    FAIL() << "NaN accepted";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidInput);
  }
  try {
    net.run_points(p.data(), 2, 2);
    FAIL() << "stride 2 accepted";
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
  }
}

TEST(Lbscnet, LoadValidationCodes) {
  const std::string path = kData + "/robot_local_tiny/weights.hnw";
  std::vector<std::uint8_t> bytes = read_bytes(path);
  ASSERT_GT(bytes.size(), 4096u);
  {  // a flipped data byte: the tensor CRC catches it
    auto b = bytes;
    b[b.size() - 100] ^= 0x40;
    try {
      (void)Lbscnet::from_weights(WeightFile::from_memory(b));
      FAIL();
    } catch (const henav::Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::ChecksumMismatch);
    }
  }
  {
    auto b = bytes;
    b.resize(b.size() / 2);
    try {
      (void)Lbscnet::from_weights(WeightFile::from_memory(b));
      FAIL();
    } catch (const henav::Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::Truncated);
    }
  }
  const WeightFile good = WeightFile::open(path);
  const TestWriter base = copy_of(good);
  EXPECT_NO_THROW((void)Lbscnet::from_weights(WeightFile::from_memory(base.build().bytes)));
  auto erase_tensor = [](TestWriter& w, const std::string& name) {
    w.tensors.erase(std::remove_if(w.tensors.begin(), w.tensors.end(), [&](const TestTensor& t) { return t.name == name; }),
                    w.tensors.end());
  };
  auto erase_meta = [](TestWriter& w, const std::string& key) {
    w.meta.erase(std::remove_if(w.meta.begin(), w.meta.end(), [&](const TestMeta& m) { return m.key == key; }), w.meta.end());
  };
  {
    TestWriter w = base;
    erase_tensor(w, "bev_model.up4.conv.conv.3.bias");
    EXPECT_EQ(load_code(w), ErrorCode::MissingTensor);
  }
  {
    TestWriter w = base;
    w.tensors.push_back({"bev_model.extra.weight", 1, {1}, raw_bytes(std::vector<float>{1.0f})});
    EXPECT_EQ(load_code(w), ErrorCode::UnexpectedTensor);
  }
  {
    TestWriter w = base;
    for (auto& t : w.tensors)
      if (t.name == "sem_branch.conv1_block.spconv_layers.0.layers_in.0.weight") t.shape = {t.shape[0], 1, 1, 1, t.shape[1]};
    EXPECT_EQ(load_code(w), ErrorCode::ShapeMismatch);  // the raw spconv layout is refused
  }
  {
    TestWriter w = base;
    erase_meta(w, "lbscnet.sem_base");
    EXPECT_EQ(load_code(w), ErrorCode::ParseError);
  }
  {
    TestWriter w = base;
    erase_meta(w, "henav.arch");
    w.meta.push_back(meta_str("henav.arch", "sconet"));
    EXPECT_EQ(load_code(w), ErrorCode::Unsupported);
  }
  {
    TestWriter w = base;
    erase_meta(w, "henav.grid_dims");
    w.meta.push_back(meta_u64s("henav.grid_dims", {40, 16, 16}));  // x not a multiple of 16
    EXPECT_EQ(load_code(w), ErrorCode::InvalidArgument);
  }
  {
    TestWriter w = base;
    erase_meta(w, "henav.grid_dims");
    w.meta.push_back(meta_u64s("henav.grid_dims", {32, 16, 32}));  // z changes the CCA and outc widths
    const ErrorCode c = load_code(w);
    EXPECT_TRUE(c == ErrorCode::ShapeMismatch || c == ErrorCode::InvalidArgument) << henav::to_string(c);
  }
}
