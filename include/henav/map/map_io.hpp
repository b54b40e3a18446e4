#pragma once
// Map export and import: OctoMap binary trees (.bt, viewable in octovis) and ASCII PLY point
// sets of occupied voxel centres. Errors throw henav::Error with the path in the context.
#include <cstddef>
#include <string>

#include "henav/export.hpp"
#include "henav/map/local_map.hpp"

namespace henav::map {

// Writes every known in-window cell (occupied and free) as an OcTree leaf at the map
// resolution (predicted cells as occupied when predictions is Include). Floor and ceiling are
// not written. Throws Error(IoError) when the file cannot be written.
HENAV_API void save_octomap_bt(const LocalMap& map, const std::string& path,
                               Predictions predictions = Predictions::Exclude);

struct OctomapLoadSummary {
  std::size_t occupied = 0;  // cells set Occupied
  std::size_t free = 0;      // cells set Free
};

// Sets the cells of `map` that lie in its window and are known in the tree (coarse leaves
// are split into cells); other cells are left as they are. Throws Error(IoError) when the
// file cannot be opened, Error(ParseError) when it is not a valid .bt, and
// Error(InvalidArgument) when its resolution differs from the map's.
HENAV_API OctomapLoadSummary load_octomap_bt(const std::string& path, LocalMap& map);

// ASCII PLY, one vertex (float x y z) per occupied in-window cell centre. Returns the number
// of vertices. Throws Error(IoError) when the file cannot be written.
HENAV_API std::size_t save_occupied_ply(const LocalMap& map, const std::string& path,
                                        Predictions predictions = Predictions::Exclude);

}  // namespace henav::map
