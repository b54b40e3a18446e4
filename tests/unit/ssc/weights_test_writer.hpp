#pragma once
// Test-only writer of tiny henav weight files (docs/weights-format.md). It writes valid files by
// default and lets a test override any field (offsets, sizes, CRCs, flags) to build exactly
// the broken file a reader rule must reject. Tests that patch bytes afterwards call reseal()
// so that the table CRC still matches and the intended check, not the CRC, fires.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "henav/core/crc32.hpp"
#include "henav/core/error.hpp"

namespace henav_test {

// Little-endian appends. Bytes go through a small array: GCC 12 at -O3 warns falsely
// (-Wstringop-overflow) about push_back into a vector that starts empty.
template <int N, class T>
inline void put_le(std::vector<std::uint8_t>& b, T v) {
  std::uint8_t bytes[N];
  for (int i = 0; i < N; ++i) bytes[i] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * i));
  b.insert(b.end(), bytes, bytes + N);
}
inline void put_u16(std::vector<std::uint8_t>& b, std::uint16_t v) { put_le<2>(b, v); }
inline void put_u32(std::vector<std::uint8_t>& b, std::uint32_t v) { put_le<4>(b, v); }
inline void put_u64(std::vector<std::uint8_t>& b, std::uint64_t v) { put_le<8>(b, v); }
inline void put_bytes(std::vector<std::uint8_t>& b, const std::string& s) {
  b.insert(b.end(), s.begin(), s.end());
}

inline void set_u16(std::vector<std::uint8_t>& b, std::size_t at, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void set_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void set_u64(std::vector<std::uint8_t>& b, std::size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint64_t get_u64(const std::vector<std::uint8_t>& b, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[at + i];
  return v;
}
inline std::uint16_t get_u16(const std::vector<std::uint8_t>& b, std::size_t at) {
  return static_cast<std::uint16_t>(b[at] | (b[at + 1] << 8));
}

// Recomputes the header's table CRC over [header_size, table_offset + table_size).
inline void reseal(std::vector<std::uint8_t>& b) {
  const std::size_t begin = get_u16(b, 14);
  const std::size_t end = static_cast<std::size_t>(get_u64(b, 24) + get_u64(b, 32));
  set_u32(b, 56, henav::crc32(b.data() + begin, end - begin));
}

// One metadata entry: the on-disk type code and the encoded value bytes.
struct TestMeta {
  std::string key;
  std::uint8_t type = 0;
  std::vector<std::uint8_t> value;
};

inline TestMeta meta_u64(std::string key, std::uint64_t v) {
  TestMeta m{std::move(key), 1, {}};
  put_u64(m.value, v);
  return m;
}
inline TestMeta meta_i64(std::string key, std::int64_t v) {
  TestMeta m{std::move(key), 2, {}};
  put_u64(m.value, static_cast<std::uint64_t>(v));
  return m;
}
inline std::uint64_t f64_bits(double d) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &d, sizeof bits);
  return bits;
}
inline TestMeta meta_f64(std::string key, double v) {
  TestMeta m{std::move(key), 3, {}};
  put_u64(m.value, f64_bits(v));
  return m;
}
inline TestMeta meta_str(std::string key, const std::string& v) {
  TestMeta m{std::move(key), 4, {}};
  put_u32(m.value, static_cast<std::uint32_t>(v.size()));
  put_bytes(m.value, v);
  return m;
}
inline TestMeta meta_u64s(std::string key, const std::vector<std::uint64_t>& v) {
  TestMeta m{std::move(key), 5, {}};
  put_u64(m.value, v.size());
  for (auto x : v) put_u64(m.value, x);
  return m;
}
inline TestMeta meta_i64s(std::string key, const std::vector<std::int64_t>& v) {
  TestMeta m{std::move(key), 6, {}};
  put_u64(m.value, v.size());
  for (auto x : v) put_u64(m.value, static_cast<std::uint64_t>(x));
  return m;
}
inline TestMeta meta_f64s(std::string key, const std::vector<double>& v) {
  TestMeta m{std::move(key), 7, {}};
  put_u64(m.value, v.size());
  for (auto x : v) put_u64(m.value, f64_bits(x));
  return m;
}
inline TestMeta meta_strs(std::string key, const std::vector<std::string>& v) {
  TestMeta m{std::move(key), 8, {}};
  put_u64(m.value, v.size());
  for (const auto& s : v) {
    put_u32(m.value, static_cast<std::uint32_t>(s.size()));
    put_bytes(m.value, s);
  }
  return m;
}

struct TestTensor {
  TestTensor() = default;
  TestTensor(std::string n, std::uint8_t dt, std::vector<std::uint64_t> s, std::vector<std::uint8_t> d)
      : name(std::move(n)), dtype(dt), shape(std::move(s)), data(std::move(d)) {}

  std::string name;
  std::uint8_t dtype = 1;  // DType codes: 1 f32, 2 f16, 3 bf16, 4 f64, 5 i8, 6 u8, 7 i16, 8 i32, 9 i64
  std::vector<std::uint64_t> shape;
  std::vector<std::uint8_t> data;  // raw little-endian bytes
  // Overrides for corruption tests.
  std::optional<std::uint64_t> offset;     // default: previous end rounded up to 64
  std::optional<std::uint64_t> byte_size;  // default: data.size()
  std::optional<std::uint32_t> crc;        // default: CRC32 of data
  bool with_crc = true;
  std::uint8_t layout = 0;
  std::uint8_t extra_flags = 0;
};

template <class T>
std::vector<std::uint8_t> raw_bytes(const std::vector<T>& v) {
  std::vector<std::uint8_t> b(v.size() * sizeof(T));
  if (!b.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}

struct BuiltFile {
  std::vector<std::uint8_t> bytes;
  std::size_t metadata_offset = 0;
  std::size_t table_offset = 0;
  std::size_t data_offset = 0;
  std::vector<std::size_t> entry_offsets;   // each metadata entry
  std::vector<std::size_t> record_offsets;  // each tensor record
  std::vector<std::size_t> tensor_offsets;  // each tensor's data, absolute
};

struct TestWriter {
  std::uint16_t major = 1;
  std::uint16_t minor = 0;
  std::uint16_t header_size = 64;
  std::vector<TestMeta> meta;
  std::vector<TestTensor> tensors;

  BuiltFile build() const {
    BuiltFile out;
    std::vector<std::uint8_t>& b = out.bytes;
    b.assign(header_size, 0);

    out.metadata_offset = b.size();
    put_u64(b, meta.size());
    for (const auto& m : meta) {
      out.entry_offsets.push_back(b.size());
      put_u16(b, static_cast<std::uint16_t>(m.key.size()));
      put_bytes(b, m.key);
      b.push_back(m.type);
      b.insert(b.end(), m.value.begin(), m.value.end());
    }

    out.table_offset = b.size();
    put_u64(b, tensors.size());
    std::vector<std::uint64_t> offsets;
    std::uint64_t end = 0;
    for (const auto& t : tensors) {
      const std::uint64_t off = t.offset ? *t.offset : (end + 63) / 64 * 64;
      offsets.push_back(off);
      end = off + t.data.size();
      out.record_offsets.push_back(b.size());
      put_u16(b, static_cast<std::uint16_t>(t.name.size()));
      put_bytes(b, t.name);
      b.push_back(t.dtype);
      b.push_back(static_cast<std::uint8_t>(t.shape.size()));
      b.push_back(t.layout);
      b.push_back(static_cast<std::uint8_t>((t.with_crc ? 1 : 0) | t.extra_flags));
      put_u32(b, t.with_crc ? (t.crc ? *t.crc : henav::crc32(t.data.data(), t.data.size())) : 0u);
      for (auto d : t.shape) put_u64(b, d);
      put_u64(b, off);
      put_u64(b, t.byte_size ? *t.byte_size : t.data.size());
    }
    const std::size_t table_end = b.size();
    b.resize((b.size() + 63) / 64 * 64, 0);
    out.data_offset = b.size();

    std::uint64_t data_size = 0;
    for (std::size_t i = 0; i < tensors.size(); ++i) {
      data_size = std::max<std::uint64_t>(data_size, offsets[i] + tensors[i].data.size());
    }
    data_size = (data_size + 63) / 64 * 64;
    b.resize(out.data_offset + data_size, 0);
    for (std::size_t i = 0; i < tensors.size(); ++i) {
      out.tensor_offsets.push_back(out.data_offset + offsets[i]);
      std::copy(tensors[i].data.begin(), tensors[i].data.end(),
                b.begin() + static_cast<std::ptrdiff_t>(out.tensor_offsets[i]));
    }

    static const std::uint8_t kMagic[8] = {0x89, 'H', 'N', 'W', 0x0D, 0x0A, 0x1A, 0x0A};
    std::copy(kMagic, kMagic + 8, b.begin());
    set_u16(b, 8, major);
    set_u16(b, 10, minor);
    set_u16(b, 12, 0xFEFF);
    set_u16(b, 14, header_size);
    set_u64(b, 16, out.table_offset - out.metadata_offset);
    set_u64(b, 24, out.table_offset);
    set_u64(b, 32, table_end - out.table_offset);
    set_u64(b, 40, out.data_offset);
    set_u64(b, 48, b.size());
    reseal(b);
    return out;
  }
};

// A small valid file: six tensors (f32, i32, f16, bf16, u8, f64; ranks 4, 2, 1, 1, 1, 0) and
// metadata of every value type.
inline TestWriter tiny_writer() {
  TestWriter w;
  w.meta = {
      meta_str("henav.arch", "tiny"),
      meta_u64("henav.arch_version", 2),
      meta_u64("henav.num_classes", 3),
      meta_f64s("henav.voxel_size", {0.2, 0.2, 0.2}),
      meta_u64s("henav.grid_dims", {8, 8, 4}),
      meta_str("henav.input_layout", "xyzr"),
      meta_str("henav.provenance", "unit test"),
      meta_str("henav.exporter", "weights_test_writer.hpp"),
      meta_i64("t.i64", -5),
      meta_f64("t.f64", 0.1),
      meta_i64s("t.i64s", {-1, 0, 1}),
      meta_strs("t.strs", {"a", "", "\xc3\xbc"}),
  };
  std::vector<float> w24(24);
  for (std::size_t i = 0; i < w24.size(); ++i) w24[i] = 0.5f * static_cast<float>(i) - 3.0f;
  w.tensors.push_back({"w.f32", 1, {1, 2, 3, 4}, raw_bytes(w24)});
  w.tensors.push_back({"idx.i32", 8, {3, 1}, raw_bytes(std::vector<std::int32_t>{-7, 0, 2147483647})});
  w.tensors.push_back(
      {"h.f16", 2, {4}, raw_bytes(std::vector<std::uint16_t>{0x3C00, 0xC000, 0x3800, 0x7BFF})});
  w.tensors.push_back({"b.bf16", 3, {2}, raw_bytes(std::vector<std::uint16_t>{0x3F80, 0xBF00})});
  w.tensors.push_back({"m.u8", 6, {5}, {0, 1, 2, 3, 255}});
  w.tensors.push_back({"s.f64", 4, {}, raw_bytes(std::vector<double>{-2.25})});
  return w;
}

// Runs `fn`, which must throw henav::Error with `code` and a what() containing `needle`.
template <class F>
void expect_error(henav::ErrorCode code, F&& fn, const std::string& needle = {}) {
  try {
    fn();
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "'" << needle << "' not in: " << e.what();
    return;
  }
  ADD_FAILURE() << "no henav::Error thrown, expected " << henav::to_string(code);
}

}  // namespace henav_test
