#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include <octomap/OcTree.h>

#include "henav/core/error.hpp"
#include "henav/map/map_io.hpp"
#include "map_test_util.hpp"

namespace henav::map {
namespace {

std::string temp_path(const std::string& name) { return ::testing::TempDir() + "henav_map_" + name; }

std::map<test::Key, CellState> known_cells(const LocalMap& map, Predictions p = Predictions::Exclude) {
  std::map<test::Key, CellState> out;
  map.for_each_known_cell(p, [&](const Eigen::Vector3i& g, CellState s) { out[test::key(g)] = s; });
  return out;
}

void fill(LocalMap& map, std::uint32_t seed, int count) {
  std::mt19937 rng(seed);
  const Aabb b = map.bounds();
  std::uniform_real_distribution<double> ux(b.min.x(), b.max.x()), uy(b.min.y(), b.max.y()),
      uz(b.min.z(), b.max.z());
  std::uniform_int_distribution<int> us(1, 2);
  for (int i = 0; i < count; ++i)
    map.set_cell(Eigen::Vector3d(ux(rng), uy(rng), uz(rng)), static_cast<CellState>(us(rng)));
  // A solid block, so the tree gets pruned into coarse leaves.
  for (double x = 0.0; x < 0.8; x += 0.1)
    for (double y = 0.0; y < 0.8; y += 0.1)
      for (double z = 0.0; z < 0.8; z += 0.1)
        map.set_cell(Eigen::Vector3d(x + 0.05, y + 0.05, z + 0.05), CellState::Occupied);
}

TEST(OctomapIo, RoundTripKeepsEveryState) {
  LocalMap map;
  fill(map, test::test_seed(), 5000);
  const std::string path = temp_path("round_trip.bt");
  save_octomap_bt(map, path);
  LocalMap loaded;
  const OctomapLoadSummary s = load_octomap_bt(path, loaded);
  const auto a = known_cells(map), b = known_cells(loaded);
  EXPECT_EQ(a, b);
  EXPECT_EQ(s.occupied + s.free, a.size());
  // Inflation is rebuilt too.
  EXPECT_TRUE(loaded.is_occupied_inflated(Eigen::Vector3d(0.85, 0.05, 0.05)));
  std::remove(path.c_str());
}

TEST(OctomapIo, FileIsAnOcTreeOctoMapCanRead) {
  LocalMap map;
  map.set_cell(Eigen::Vector3d(1.05, 2.05, 0.55), CellState::Occupied);
  map.set_cell(Eigen::Vector3d(1.15, 2.05, 0.55), CellState::Free);
  const std::string path = temp_path("octomap_reads.bt");
  save_octomap_bt(map, path);
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(path));
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.1);
  octomap::OcTreeNode* occ = tree.search(1.05, 2.05, 0.55);
  octomap::OcTreeNode* fre = tree.search(1.15, 2.05, 0.55);
  ASSERT_NE(occ, nullptr);
  ASSERT_NE(fre, nullptr);
  EXPECT_TRUE(tree.isNodeOccupied(occ));
  EXPECT_FALSE(tree.isNodeOccupied(fre));
  EXPECT_EQ(tree.search(1.25, 2.05, 0.55), nullptr);
  std::remove(path.c_str());
}

TEST(OctomapIo, LoadFillsOnlyTheWindow) {
  LocalMap map;
  fill(map, 3, 5000);
  const std::string path = temp_path("window.bt");
  save_octomap_bt(map, path);
  LocalMap shifted({}, Eigen::Vector3d(4.0, -2.0, 0.0));
  load_octomap_bt(path, shifted);
  const auto a = known_cells(map);
  std::size_t in = 0;
  for (const auto& [k, s] : a) {
    const Eigen::Vector3i g(std::get<0>(k), std::get<1>(k), std::get<2>(k));
    if (!shifted.in_window(g)) continue;
    ++in;
    EXPECT_EQ(shifted.cell_state(g, Predictions::Exclude), s);
  }
  EXPECT_EQ(known_cells(shifted).size(), in);
  EXPECT_GT(in, 0u);
  std::remove(path.c_str());
}

TEST(OctomapIo, ErrorsNameThePath) {
  LocalMap map;
  const std::string missing = temp_path("does_not_exist.bt");
  try {
    load_octomap_bt(missing, map);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::IoError);
    EXPECT_EQ(e.context(), missing);
  }
  const std::string text = temp_path("not_a_tree.bt");
  std::ofstream(text) << "hello\nworld\n";
  try {
    load_octomap_bt(text, map);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::ParseError);
    EXPECT_EQ(e.context(), text);
  }
  LocalMapOptions coarse;
  coarse.resolution = 0.2;
  LocalMap coarse_map(coarse);
  coarse_map.set_cell(Eigen::Vector3d(1, 1, 1), CellState::Occupied);
  const std::string other = temp_path("coarse.bt");
  save_octomap_bt(coarse_map, other);
  try {
    load_octomap_bt(other, map);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::InvalidArgument);
    EXPECT_EQ(e.context(), other);
  }
  EXPECT_THROW(save_octomap_bt(map, "/nonexistent-dir/x.bt"), Error);
  std::remove(text.c_str());
  std::remove(other.c_str());
}

TEST(OctomapIo, TruncatedFilesAreParseErrors) {
  LocalMap map;
  fill(map, 5, 300);
  const std::string path = temp_path("full.bt");
  save_octomap_bt(map, path);
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t data = bytes.find("data\n") + 5;
  ASSERT_GT(bytes.size(), data + 4);
  const std::string cut = temp_path("cut.bt");
  for (const std::size_t len : {std::size_t{10}, data - 1, data + 1, data + 3, bytes.size() - 1}) {
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, len);
    LocalMap fresh;
    try {
      load_octomap_bt(cut, fresh);
      FAIL() << "no throw at length " << len;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::ParseError) << len << ": " << e.what();
    }
  }
  std::remove(path.c_str());
  std::remove(cut.c_str());
}

TEST(Ply, OccupiedCentresAsAsciiVertices) {
  LocalMap map;
  map.set_cell(Eigen::Vector3d(1.05, 2.05, 0.55), CellState::Occupied);
  map.set_cell(Eigen::Vector3d(-1.05, 0.05, 1.25), CellState::Occupied);
  map.set_cell(Eigen::Vector3d(1.15, 2.05, 0.55), CellState::Free);
  map.insert_predictions({Eigen::Vector3d(3.05, 3.05, 1.05)}, 0.0);
  const std::string path = temp_path("cells.ply");
  EXPECT_EQ(save_occupied_ply(map, path), 2u);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "ply");
  std::getline(in, line);
  EXPECT_EQ(line, "format ascii 1.0");
  bool vertex_line = false;
  while (std::getline(in, line) && line != "end_header")
    if (line == "element vertex 2") vertex_line = true;
  EXPECT_TRUE(vertex_line);
  std::vector<Eigen::Vector3d> pts;
  double x, y, z;
  while (in >> x >> y >> z) pts.emplace_back(x, y, z);
  ASSERT_EQ(pts.size(), 2u);
  bool found_a = false, found_b = false;
  for (const auto& p : pts) {
    found_a |= p.isApprox(Eigen::Vector3d(1.05, 2.05, 0.55), 1e-6);
    found_b |= p.isApprox(Eigen::Vector3d(-1.05, 0.05, 1.25), 1e-6);
  }
  EXPECT_TRUE(found_a && found_b);
  EXPECT_EQ(save_occupied_ply(map, path, Predictions::Include), 3u);
  EXPECT_THROW(save_occupied_ply(map, "/nonexistent-dir/x.ply"), Error);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace henav::map
