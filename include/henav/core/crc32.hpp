#pragma once
// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), as used by PNG, zlib and the henav
// weight file. Incremental: crc32(b, nb, crc32(a, na)) == crc32(a + b).
#include <cstddef>
#include <cstdint>

#include "henav/export.hpp"

namespace henav {

HENAV_API std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0) noexcept;

}  // namespace henav
