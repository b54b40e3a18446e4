#include "henav/map/map_io.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <locale>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <octomap/OcTree.h>

#include "henav/core/error.hpp"

namespace henav::map {

namespace {

constexpr const char* kBtHeader = "# Octomap OcTree binary file";
constexpr int kOctreeDepth = 16;

std::string strip_cr(std::string s) {
  if (!s.empty() && s.back() == '\r') s.pop_back();
  return s;
}

// OctoMap's readBinaryNode trusts its input (a truncated or corrupt stream recurses on
// uninitialised bytes), so check the structure first: every node has its two bytes and no
// node below the leaf depth has children.
bool valid_bt_node(const std::string& data, std::size_t& pos, int depth) {
  if (pos + 2 > data.size()) return false;
  const auto b0 = static_cast<unsigned char>(data[pos]);
  const auto b1 = static_cast<unsigned char>(data[pos + 1]);
  pos += 2;
  for (int i = 0; i < 8; ++i) {
    const unsigned bits = ((i < 4 ? b0 : b1) >> ((i % 4) * 2)) & 0x3u;
    if (bits == 0x3u) {
      if (depth + 1 >= kOctreeDepth) return false;
      if (!valid_bt_node(data, pos, depth + 1)) return false;
    }
  }
  return true;
}

// Two bits per child, children 0-3 in the first byte: 00 unknown, 10 free leaf,
// 01 occupied leaf, 11 inner node; inner children follow depth-first.
void write_bt_node(const octomap::OcTree& tree, const octomap::OcTreeNode* node, std::ostream& out) {
  unsigned char bytes[2] = {0, 0};
  for (unsigned i = 0; i < 8; ++i) {
    if (!tree.nodeChildExists(node, i)) continue;
    const octomap::OcTreeNode* child = tree.getNodeChild(node, i);
    unsigned bits;
    if (tree.nodeHasChildren(child))
      bits = 0x3u;
    else
      bits = tree.isNodeOccupied(child) ? 0x2u : 0x1u;
    bytes[i / 4] = static_cast<unsigned char>(bytes[i / 4] | (bits << ((i % 4) * 2)));
  }
  out.write(reinterpret_cast<const char*>(bytes), 2);
  for (unsigned i = 0; i < 8; ++i) {
    if (!tree.nodeChildExists(node, i)) continue;
    const octomap::OcTreeNode* child = tree.getNodeChild(node, i);
    if (tree.nodeHasChildren(child)) write_bt_node(tree, child, out);
  }
}

}  // namespace

void save_octomap_bt(const LocalMap& map, const std::string& path, Predictions predictions) {
  octomap::OcTree tree(map.resolution());
  const float occ = tree.getClampingThresMaxLog();
  const float fre = tree.getClampingThresMinLog();
  map.for_each_known_cell(predictions, [&](const Eigen::Vector3i& g, CellState s) {
    const Eigen::Vector3d c = map.cell_centre(g);
    tree.setNodeValue(octomap::point3d(static_cast<float>(c.x()), static_cast<float>(c.y()),
                                       static_cast<float>(c.z())),
                      s == CellState::Occupied ? occ : fre, /*lazy_eval=*/true);
  });
  tree.updateInnerOccupancy();
  tree.prune();
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(ErrorCode::IoError, "cannot open for writing", path);
  out.imbue(std::locale::classic());
  // Same header and encoding as OcTree::writeBinary, written here because OctoMap's writer
  // prints progress to stderr, which a library must not do.
  out << kBtHeader << "\n# (feel free to add / change comments, but leave the first line as it is!)\n#\n"
      << "id " << tree.getTreeType() << "\nsize " << tree.size() << "\n"
      << std::setprecision(17) << "res " << tree.getResolution() << "\ndata\n";
  if (tree.getRoot()) write_bt_node(tree, tree.getRoot(), out);
  if (!out.flush()) throw Error(ErrorCode::IoError, "write failed", path);
}

OctomapLoadSummary load_octomap_bt(const std::string& path, LocalMap& map) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ErrorCode::IoError, "cannot open for reading", path);

  std::string line;
  if (!std::getline(in, line) || strip_cr(line) != kBtHeader)
    throw Error(ErrorCode::ParseError, "not an OctoMap binary tree (first line must be '" +
                                           std::string(kBtHeader) + "')", path);
  double res = -1.0;
  unsigned long long size = 0;
  bool data = false;
  while (std::getline(in, line)) {
    line = strip_cr(line);
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string token;
    ls >> token;
    if (token == "data") {
      data = !in.eof();  // "data" must end with a newline
      break;
    }
    if (token == "res") {
      if (!(ls >> res) || !(res > 0.0)) throw Error(ErrorCode::ParseError, "bad 'res' line: " + line, path);
    } else if (token == "size") {
      if (!(ls >> size)) throw Error(ErrorCode::ParseError, "bad 'size' line: " + line, path);
    } else if (token != "id") {
      throw Error(ErrorCode::ParseError, "unknown header line: " + line, path);
    }
  }
  if (!data) throw Error(ErrorCode::ParseError, "header has no complete 'data' line", path);
  if (res <= 0.0) throw Error(ErrorCode::ParseError, "header has no 'res' line", path);
  if (std::abs(res - map.resolution()) > 1e-6 * map.resolution())
    throw Error(ErrorCode::InvalidArgument,
                "resolution " + std::to_string(res) + " does not match the map's " +
                    std::to_string(map.resolution()),
                path);

  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  OctomapLoadSummary summary;
  if (bytes.empty()) {
    if (size != 0) throw Error(ErrorCode::ParseError, "tree data missing", path);
    return summary;  // an empty tree
  }
  std::size_t pos = 0;
  if (!valid_bt_node(bytes, pos, 0)) throw Error(ErrorCode::ParseError, "tree data truncated or corrupt", path);

  octomap::OcTree tree(res);
  std::istringstream data_stream(bytes.substr(0, pos));
  tree.readBinaryData(data_stream);
  if (!data_stream) throw Error(ErrorCode::ParseError, "tree data could not be read", path);

  const Aabb b = map.bounds();
  const double r = map.resolution();
  const octomap::point3d lo(static_cast<float>(b.min.x() + 0.5 * r), static_cast<float>(b.min.y() + 0.5 * r),
                            static_cast<float>(b.min.z() + 0.5 * r));
  const octomap::point3d hi(static_cast<float>(b.max.x() - 0.5 * r), static_cast<float>(b.max.y() - 0.5 * r),
                            static_cast<float>(b.max.z() - 0.5 * r));
  for (auto it = tree.begin_leafs_bbx(lo, hi), end = tree.end_leafs_bbx(); it != end; ++it) {
    const CellState s = tree.isNodeOccupied(*it) ? CellState::Occupied : CellState::Free;
    // A pruned leaf covers size / res cells per axis; split it and keep the window's part.
    const double size = it.getSize();
    const int count = std::max(1, static_cast<int>(std::lround(size / r)));
    const octomap::point3d c = it.getCoordinate();
    Eigen::Vector3i first, last;
    for (int a = 0; a < 3; ++a) {
      const int f = static_cast<int>(std::floor((c(a) - 0.5 * size) / r + 0.5));
      first[a] = std::max(f, static_cast<int>(std::lround(b.min[a] / r)));
      last[a] = std::min(f + count - 1, static_cast<int>(std::lround(b.max[a] / r)) - 1);
    }
    for (int x = first.x(); x <= last.x(); ++x)
      for (int y = first.y(); y <= last.y(); ++y)
        for (int z = first.z(); z <= last.z(); ++z) {
          if (!map.set_cell(map.cell_centre(Eigen::Vector3i(x, y, z)), s)) continue;
          ++(s == CellState::Occupied ? summary.occupied : summary.free);
        }
  }
  return summary;
}

std::size_t save_occupied_ply(const LocalMap& map, const std::string& path, Predictions predictions) {
  std::vector<Eigen::Vector3d> centres;
  map.for_each_known_cell(predictions, [&](const Eigen::Vector3i& g, CellState s) {
    if (s == CellState::Occupied) centres.push_back(map.cell_centre(g));
  });
  std::ofstream out(path);
  if (!out) throw Error(ErrorCode::IoError, "cannot open for writing", path);
  out.imbue(std::locale::classic());
  out << std::setprecision(9);
  out << "ply\nformat ascii 1.0\ncomment henav occupied voxel centres, resolution "
      << map.resolution() << " m\nelement vertex " << centres.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const Eigen::Vector3d& c : centres)
    out << static_cast<float>(c.x()) << ' ' << static_cast<float>(c.y()) << ' ' << static_cast<float>(c.z())
        << '\n';
  if (!out.flush()) throw Error(ErrorCode::IoError, "write failed", path);
  return centres.size();
}

}  // namespace henav::map
