#pragma once
// Semantic classes of the simulated worlds and their picture colours.
#include <cstdint>
#include <string_view>

#include "henav/export.hpp"

namespace henav::sim {

enum class SemanticClass : std::uint8_t { Empty = 0, Floor, Wall, Pillar, Ring, Barrier, Trunk, Canopy };

inline constexpr int kSemanticClassCount = 8;

struct Rgb {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
};

HENAV_API std::string_view to_string(SemanticClass cls) noexcept;
HENAV_API Rgb class_colour(SemanticClass cls) noexcept;

}  // namespace henav::sim
