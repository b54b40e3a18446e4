#pragma once
// A tiny dependency-free PNG writer (8-bit grayscale or RGB, zlib 'stored' blocks) and depth /
// label pictures. Write failures throw henav::Error(IoError) naming the path.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "henav/core/camera.hpp"
#include "henav/export.hpp"
#include "henav/sim/semantic.hpp"

namespace henav::sim {

HENAV_API std::uint32_t adler32(const std::uint8_t* data, std::size_t size, std::uint32_t adler = 1) noexcept;

// `pixels`: rows top to bottom, `channels` (1 = gray, 3 = RGB) bytes per pixel.
HENAV_API std::vector<std::uint8_t> encode_png(int width, int height, int channels,
                                               const std::vector<std::uint8_t>& pixels);
HENAV_API void write_png(const std::string& path, int width, int height, int channels,
                         const std::vector<std::uint8_t>& pixels);

enum class DepthPalette : std::uint8_t { Gray = 0, Colour };

// Near = bright (gray) or red-yellow-blue (colour); no return = black.
HENAV_API void write_depth_png(const DepthImage& depth, const std::string& path, double max_range = 5.0,
                               DepthPalette palette = DepthPalette::Colour);
// One pixel per label, coloured by class_colour().
HENAV_API void write_label_png(const std::vector<SemanticClass>& labels, int width, int height,
                               const std::string& path);

}  // namespace henav::sim
