// Reader of the henav weight file. Every rule of docs/weights-format.md is checked here, in file
// order, before a WeightFile is handed out; the checks are deliberately explicit so that each
// failure gets its own ErrorCode and the byte offset where it was found.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <new>
#include <set>
#include <string>

#include "henav/core/crc32.hpp"
#include "henav/core/error.hpp"
#include "henav/ssc/weights.hpp"

#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "henav hands out weight data as stored (little-endian); a big-endian host needs byte swapping"
#endif

namespace henav::ssc {
namespace {

constexpr std::uint8_t kMagic[8] = {0x89, 'H', 'N', 'W', 0x0D, 0x0A, 0x1A, 0x0A};
constexpr std::uint64_t kU64Max = std::numeric_limits<std::uint64_t>::max();
// Smallest possible encodings, used to bound counts by the bytes remaining.
constexpr std::uint64_t kMinMetaEntryBytes = 2 + 1 + 1 + 4;      // key len, 1-byte key, type, empty string
constexpr std::uint64_t kMinTensorRecordBytes = 2 + 1 + 8 + 16;  // name len, 1-byte name, fixed, offset+size

std::uint16_t load_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t load_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
std::uint64_t load_u64(const std::uint8_t* p) noexcept {
  return static_cast<std::uint64_t>(load_u32(p)) | (static_cast<std::uint64_t>(load_u32(p + 4)) << 32);
}

bool add_overflows(std::uint64_t a, std::uint64_t b, std::uint64_t& out) noexcept {
  if (a > kU64Max - b) return true;
  out = a + b;
  return false;
}
bool mul_overflows(std::uint64_t a, std::uint64_t b, std::uint64_t& out) noexcept {
  if (a != 0 && b > kU64Max / a) return true;
  out = a * b;
  return false;
}

// Strict UTF-8: no overlong forms, no surrogates, nothing above U+10FFFF.
bool is_valid_utf8(const std::uint8_t* s, std::size_t n) noexcept {
  std::size_t i = 0;
  while (i < n) {
    const std::uint8_t c = s[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    std::size_t len = 0;
    std::uint32_t cp = 0;
    std::uint32_t min_cp = 0;
    if ((c & 0xE0) == 0xC0) {
      len = 2, cp = c & 0x1Fu, min_cp = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3, cp = c & 0x0Fu, min_cp = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4, cp = c & 0x07u, min_cp = 0x10000;
    } else {
      return false;
    }
    if (n - i < len) return false;
    for (std::size_t k = 1; k < len; ++k) {
      if ((s[i + k] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (s[i + k] & 0x3Fu);
    }
    if (cp < min_cp || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += len;
  }
  return true;
}

std::string hex(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%llx", static_cast<unsigned long long>(v));
  return buf;
}

// Where the bytes come from; the parser never reads outside [0, size()).
class Source {
 public:
  virtual ~Source() = default;
  virtual std::uint64_t size() const = 0;
  virtual void read(std::uint64_t offset, void* dst, std::size_t n) = 0;
};

class MemorySource final : public Source {
 public:
  explicit MemorySource(const std::vector<std::uint8_t>& bytes) : bytes_(bytes) {}
  std::uint64_t size() const override { return bytes_.size(); }
  void read(std::uint64_t offset, void* dst, std::size_t n) override {
    if (n) std::memcpy(dst, bytes_.data() + offset, n);
  }

 private:
  const std::vector<std::uint8_t>& bytes_;
};

class FileSource final : public Source {
 public:
  explicit FileSource(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw Error(ErrorCode::IoError, "cannot open weight file", path);
    in_.seekg(0, std::ios::end);
    const std::streamoff end = in_.tellg();
    if (!in_ || end < 0)
      throw Error(ErrorCode::IoError, "cannot determine the size of the weight file", path);
    size_ = static_cast<std::uint64_t>(end);
  }
  std::uint64_t size() const override { return size_; }
  void read(std::uint64_t offset, void* dst, std::size_t n) override {
    if (n == 0) return;
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset), std::ios::beg);
    in_.read(static_cast<char*>(dst), static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(in_.gcount()) != n) {
      throw Error(ErrorCode::IoError,
                  "short read of " + std::to_string(n) + " bytes (file changed while reading?)",
                  path_ + ", byte " + std::to_string(offset));
    }
  }

 private:
  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

// A bounded view of one table section.
struct Cursor {
  const std::uint8_t* data;
  std::uint64_t size;
  std::uint64_t base;  // absolute file offset of data[0]
  const char* section;
  std::uint64_t pos = 0;

  std::uint64_t remaining() const noexcept { return size - pos; }
  std::uint64_t at() const noexcept { return base + pos; }
};

}  // namespace

namespace detail {

class WeightParser {
 public:
  WeightParser(Source& src, std::string name, const ReadOptions& options) : src_(src), options_(options) {
    out_.name_ = std::move(name);
  }

  WeightFile run() {
    parse_header();
    read_tables();
    load_data();
    out_.checksums_verified_ = options_.verify_checksums;
    return std::move(out_);
  }

 private:
  [[noreturn]] void fail(ErrorCode code, const std::string& message, std::uint64_t byte,
                         const std::string& what = {}) const {
    std::string context = out_.name_ + ", byte " + std::to_string(byte);
    if (!what.empty()) context += ", " + what;
    throw Error(code, message, std::move(context));
  }

  static std::string tensor_what(const std::string& name) { return "tensor '" + name + "'"; }
  static std::string key_what(const std::string& key) { return "key '" + key + "'"; }

  // ---- header ----

  void parse_header() {
    const std::uint64_t actual = src_.size();
    std::uint8_t h[kWeightHeaderBytes] = {};
    const std::size_t got = static_cast<std::size_t>(std::min<std::uint64_t>(actual, kWeightHeaderBytes));
    src_.read(0, h, got);

    // Rule 1: magic, then byte order, then version. The magic is checked on whatever prefix
    // exists so that a short text file is reported as "not a weight file" rather than truncated.
    for (std::size_t i = 0; i < std::min<std::size_t>(got, sizeof kMagic); ++i) {
      if (h[i] != kMagic[i]) {
        fail(ErrorCode::BadMagic,
             "not a henav weight file (magic mismatch at byte " + std::to_string(i) +
                 "; a text-mode transfer rewrites the CR/LF bytes 4..5)",
             i);
      }
    }
    if (got < kWeightHeaderBytes) {
      fail(ErrorCode::Truncated,
           "file is " + std::to_string(actual) + " bytes, shorter than the " +
               std::to_string(kWeightHeaderBytes) + "-byte header",
           actual);
    }
    const std::uint16_t mark = load_u16(h + 12);
    if (mark != kWeightByteOrderMark) {
      fail(ErrorCode::ByteOrder,
           mark == 0xFFFE ? "file was written big-endian; henav reads little-endian weight files only"
                          : "bad byte-order mark " + hex(mark) + " (expected bytes ff fe)",
           12);
    }
    WeightHeader& hd = out_.header_;
    hd.version_major = load_u16(h + 8);
    hd.version_minor = load_u16(h + 10);
    if (hd.version_major != kWeightFormatMajor) {
      fail(ErrorCode::UnsupportedVersion,
           "file format v" + std::to_string(hd.version_major) + "." + std::to_string(hd.version_minor) +
               ", this henav supports <= v" + std::to_string(kWeightFormatMajor) +
               (hd.version_major > kWeightFormatMajor ? " (upgrade henav)" : " (v0 was never released)"),
           8);
    }
    // The reserved word is for the next major version; a v1 writer always leaves it zero.
    if (load_u32(h + 60) != 0) {
      fail(ErrorCode::UnsupportedVersion,
           "reserved header bytes 60..63 are " + hex(load_u32(h + 60)) + ", a v1 file has zeros there", 60);
    }
    hd.header_size = load_u16(h + 14);
    hd.metadata_size = load_u64(h + 16);
    hd.table_offset = load_u64(h + 24);
    hd.table_size = load_u64(h + 32);
    hd.data_offset = load_u64(h + 40);
    hd.file_size = load_u64(h + 48);
    hd.table_crc32 = load_u32(h + 56);

    if (hd.header_size > kMaxWeightHeaderBytes) {
      fail(ErrorCode::LimitExceeded,
           "header size " + std::to_string(hd.header_size) + " is above the limit of " +
               std::to_string(kMaxWeightHeaderBytes),
           14);
    }
    if (hd.header_size < kWeightHeaderBytes || hd.header_size % 8 != 0) {
      fail(ErrorCode::BadOffset,
           "header size " + std::to_string(hd.header_size) + " is not a multiple of 8 of at least 64", 14);
    }
    // Rule 2: the recorded size catches truncation before anything else is read.
    if (actual < hd.file_size) {
      fail(ErrorCode::Truncated,
           "file is " + std::to_string(actual) + " bytes but its header records " +
               std::to_string(hd.file_size),
           actual);
    }
    if (actual > hd.file_size) {
      fail(ErrorCode::BadOffset,
           "file is " + std::to_string(actual) + " bytes but its header records " +
               std::to_string(hd.file_size) + " (trailing bytes)",
           48);
    }
    if (actual > options_.max_file_bytes) {
      fail(ErrorCode::LimitExceeded,
           "file is " + std::to_string(actual) +
               " bytes, above ReadOptions::max_file_bytes = " + std::to_string(options_.max_file_bytes),
           48);
    }
    // Section geometry: metadata right after the header, the table right after the metadata,
    // the data at the next multiple of 64, running to the end of the file.
    hd.metadata_offset = hd.header_size;
    if (hd.metadata_size > kMaxMetadataBytes) {
      fail(ErrorCode::LimitExceeded,
           "metadata section of " + std::to_string(hd.metadata_size) + " bytes is above the limit of " +
               std::to_string(kMaxMetadataBytes),
           16);
    }
    if (hd.table_size > kMaxTensorTableBytes) {
      fail(ErrorCode::LimitExceeded,
           "tensor table of " + std::to_string(hd.table_size) + " bytes is above the limit of " +
               std::to_string(kMaxTensorTableBytes),
           32);
    }
    const std::uint64_t metadata_end = hd.metadata_offset + hd.metadata_size;  // bounded by the limits
    if (hd.table_offset != metadata_end) {
      fail(ErrorCode::BadOffset,
           "tensor table offset " + std::to_string(hd.table_offset) + ", expected " +
               std::to_string(metadata_end) + " (right after the metadata)",
           24);
    }
    const std::uint64_t table_end = metadata_end + hd.table_size;
    const std::uint64_t data_start = align_up(table_end, 40);
    if (hd.data_offset != data_start) {
      fail(ErrorCode::BadOffset,
           "data offset " + std::to_string(hd.data_offset) + ", expected " + std::to_string(data_start) +
               " (the tensor table end rounded up to 64)",
           40);
    }
    if (hd.data_offset > hd.file_size) {
      fail(ErrorCode::BadOffset,
           "data section starts at byte " + std::to_string(hd.data_offset) + ", past the end of the " +
               std::to_string(hd.file_size) + "-byte file",
           40);
    }
    hd.data_size = hd.file_size - hd.data_offset;
  }

  std::uint64_t align_up(std::uint64_t v, std::uint64_t byte) const {
    std::uint64_t r = 0;
    if (add_overflows(v, kWeightAlignment - 1, r))
      fail(ErrorCode::Overflow, "offset " + std::to_string(v) + " overflows when aligned", byte);
    return r / kWeightAlignment * kWeightAlignment;
  }

  // ---- metadata and tensor table ----

  void read_tables() {
    const WeightHeader& hd = out_.header_;
    const std::uint64_t tables_size = hd.metadata_size + hd.table_size;
    std::vector<std::uint8_t> tables(static_cast<std::size_t>(tables_size));
    src_.read(hd.metadata_offset, tables.data(), tables.size());
    if (options_.verify_checksums) {
      const std::uint32_t crc = crc32(tables.data(), tables.size());
      if (crc != hd.table_crc32) {
        fail(ErrorCode::ChecksumMismatch,
             "metadata and tensor table CRC32 is " + hex(crc) + ", the header records " + hex(hd.table_crc32),
             56);
      }
    }
    // The bytes between the table and the data section are alignment padding.
    const std::uint64_t table_end = hd.table_offset + hd.table_size;
    std::uint8_t pad[kWeightAlignment];
    const std::size_t npad = static_cast<std::size_t>(hd.data_offset - table_end);
    src_.read(table_end, pad, npad);
    for (std::size_t i = 0; i < npad; ++i) {
      if (pad[i] != 0)
        fail(ErrorCode::BadOffset, "non-zero padding byte after the tensor table", table_end + i);
    }

    Cursor meta{tables.data(), hd.metadata_size, hd.metadata_offset, "metadata"};
    parse_metadata(meta);
    Cursor table{tables.data() + hd.metadata_size, hd.table_size, hd.table_offset, "tensor table"};
    parse_table(table);
  }

  const std::uint8_t* take(Cursor& c, std::uint64_t n, const std::string& inside,
                           const std::string& what) const {
    if (n > c.remaining()) {
      fail(ErrorCode::Truncated, std::string("the ") + c.section + " section ends inside " + inside, c.at(),
           what);
    }
    const std::uint8_t* p = c.data + c.pos;
    c.pos += n;
    return p;
  }
  std::uint8_t take_u8(Cursor& c, const std::string& inside, const std::string& what) const {
    return *take(c, 1, inside, what);
  }
  std::uint16_t take_u16(Cursor& c, const std::string& inside, const std::string& what) const {
    return load_u16(take(c, 2, inside, what));
  }
  std::uint32_t take_u32(Cursor& c, const std::string& inside, const std::string& what) const {
    return load_u32(take(c, 4, inside, what));
  }
  std::uint64_t take_u64(Cursor& c, const std::string& inside, const std::string& what) const {
    return load_u64(take(c, 8, inside, what));
  }

  // A count of items of at least `min_item_bytes` each, bounded by `limit` and the bytes left.
  std::uint64_t take_count(Cursor& c, std::uint64_t limit, std::uint64_t min_item_bytes,
                           const std::string& items, const std::string& what) const {
    const std::uint64_t at = c.at();
    const std::uint64_t n = take_u64(c, "the count of " + items, what);
    if (n > limit) {
      fail(ErrorCode::LimitExceeded,
           std::to_string(n) + " " + items + ", the limit is " + std::to_string(limit), at, what);
    }
    if (n > c.remaining() / min_item_bytes) {
      fail(ErrorCode::LimitExceeded,
           std::to_string(n) + " " + items + " cannot fit in the " + std::to_string(c.remaining()) +
               " bytes left in the " + c.section + " section",
           at, what);
    }
    return n;
  }

  // Names and keys: u16 length, 1..255 bytes of UTF-8.
  std::string take_name(Cursor& c, const char* kind) const {
    const std::uint64_t at = c.at();
    const std::uint16_t len = take_u16(c, std::string("a ") + kind + " length", {});
    if (len == 0) fail(ErrorCode::ParseError, std::string("empty ") + kind, at);
    if (len > kMaxNameBytes) {
      fail(ErrorCode::LimitExceeded,
           std::string(kind) + " of " + std::to_string(len) + " bytes, the limit is " +
               std::to_string(kMaxNameBytes),
           at);
    }
    const std::uint8_t* p = take(c, len, std::string("a ") + kind, {});
    if (!is_valid_utf8(p, len))
      fail(ErrorCode::ParseError, std::string(kind) + " is not valid UTF-8", at + 2);
    return std::string(reinterpret_cast<const char*>(p), len);
  }

  std::string take_string(Cursor& c, const std::string& what) const {
    const std::uint64_t at = c.at();
    const std::uint32_t len = take_u32(c, "a string length", what);
    if (len > kMaxStringBytes) {
      fail(ErrorCode::LimitExceeded,
           "string of " + std::to_string(len) + " bytes, the limit is " + std::to_string(kMaxStringBytes), at,
           what);
    }
    if (len > c.remaining()) {
      fail(ErrorCode::LimitExceeded,
           "string of " + std::to_string(len) + " bytes but only " + std::to_string(c.remaining()) +
               " bytes are left in the metadata section",
           at, what);
    }
    const std::uint8_t* p = take(c, len, "a string", what);
    if (!is_valid_utf8(p, len)) fail(ErrorCode::ParseError, "string value is not valid UTF-8", at + 4, what);
    return std::string(reinterpret_cast<const char*>(p), len);
  }

  template <class T>
  std::vector<T> take_scalar_array(Cursor& c, const std::string& what) const {
    const std::uint64_t n = take_count(c, kMaxArrayElements, 8, "array elements", what);
    std::vector<T> v(static_cast<std::size_t>(n));
    for (auto& x : v) {
      const std::uint64_t bits = take_u64(c, "an array", what);
      std::memcpy(&x, &bits, sizeof bits);
    }
    return v;
  }

  void parse_metadata(Cursor& c) {
    const std::uint64_t count =
        take_count(c, kMaxMetadataEntries, kMinMetaEntryBytes, "metadata entries", {});
    std::vector<Metadata::Entry> entries;
    entries.reserve(static_cast<std::size_t>(count));
    std::set<std::string> seen;
    for (std::uint64_t i = 0; i < count; ++i) {
      const std::uint64_t entry_at = c.at();
      std::string key = take_name(c, "metadata key");
      const std::string what = key_what(key);
      if (!seen.insert(key).second)
        fail(ErrorCode::DuplicateName, "metadata key '" + key + "' appears twice", entry_at, what);
      const std::uint64_t type_at = c.at();
      const std::uint8_t type = take_u8(c, "a value type", what);
      MetaValue::Storage value;
      switch (static_cast<MetaType>(type)) {
        case MetaType::U64:
          value = take_u64(c, "a value", what);
          break;
        case MetaType::I64:
          value = static_cast<std::int64_t>(take_u64(c, "a value", what));
          break;
        case MetaType::F64: {
          const std::uint64_t bits = take_u64(c, "a value", what);
          double d = 0;
          std::memcpy(&d, &bits, sizeof d);
          value = d;
          break;
        }
        case MetaType::String:
          value = take_string(c, what);
          break;
        case MetaType::U64Array:
          value = take_scalar_array<std::uint64_t>(c, what);
          break;
        case MetaType::I64Array:
          value = take_scalar_array<std::int64_t>(c, what);
          break;
        case MetaType::F64Array:
          value = take_scalar_array<double>(c, what);
          break;
        case MetaType::StringArray: {
          const std::uint64_t n = take_count(c, kMaxArrayElements, 4, "array elements", what);
          std::vector<std::string> v;
          v.reserve(static_cast<std::size_t>(n));
          for (std::uint64_t k = 0; k < n; ++k) v.push_back(take_string(c, what));
          value = std::move(v);
          break;
        }
        default:
          fail(ErrorCode::BadDType, "unknown metadata value type " + std::to_string(type), type_at, what);
      }
      entries.push_back({std::move(key), MetaValue(std::move(value))});
    }
    if (c.remaining() != 0) {
      fail(ErrorCode::BadOffset,
           std::to_string(c.remaining()) + " unused bytes at the end of the metadata section", c.at());
    }
    out_.metadata_ = Metadata(std::move(entries));
  }

  void parse_table(Cursor& c) {
    const WeightHeader& hd = out_.header_;
    const std::uint64_t count = take_count(c, kMaxTensors, kMinTensorRecordBytes, "tensors", {});
    std::vector<TensorInfo>& tensors = out_.tensors_;
    tensors.reserve(static_cast<std::size_t>(count));
    std::set<std::string> seen;
    std::uint64_t prev_end = 0;  // relative to the data section
    for (std::uint64_t i = 0; i < count; ++i) {
      const std::uint64_t rec_at = c.at();
      TensorInfo t;
      t.name = take_name(c, "tensor name");
      const std::string what = tensor_what(t.name);
      if (!seen.insert(t.name).second)
        fail(ErrorCode::DuplicateName, "tensor '" + t.name + "' appears twice", rec_at, what);
      const std::uint64_t fixed_at = c.at();
      const std::uint8_t* fixed = take(c, 8, "a tensor record", what);
      const std::uint8_t dtype = fixed[0], rank = fixed[1], layout = fixed[2], flags = fixed[3];
      if (!is_valid_dtype(dtype))
        fail(ErrorCode::BadDType, "unknown dtype code " + std::to_string(dtype), fixed_at, what);
      t.dtype = static_cast<DType>(dtype);
      if (rank > kMaxRank) {
        fail(ErrorCode::LimitExceeded,
             "rank " + std::to_string(rank) + ", the limit is " + std::to_string(kMaxRank), fixed_at + 1,
             what);
      }
      if (layout != 0) {
        fail(ErrorCode::Unsupported,
             "layout tag " + std::to_string(layout) + " (format v1 knows only 0 = row-major)", fixed_at + 2,
             what);
      }
      if ((flags & ~1u) != 0)
        fail(ErrorCode::Unsupported, "unknown tensor flag bits " + hex(flags), fixed_at + 3, what);
      t.has_crc32 = (flags & 1u) != 0;
      t.crc32 = load_u32(fixed + 4);
      const std::uint64_t dims_at = c.at();
      t.shape.resize(rank);
      t.num_elements = 1;
      bool overflow = false;
      for (auto& d : t.shape) {
        d = take_u64(c, "a tensor shape", what);
        overflow = overflow || mul_overflows(t.num_elements, d, t.num_elements);
      }
      const std::uint64_t offset_at = c.at();
      t.offset = take_u64(c, "a tensor offset", what);
      t.byte_size = take_u64(c, "a tensor byte size", what);

      // Rule 3/4: shape x dtype size, overflow-checked, must give the recorded byte size.
      std::uint64_t bytes = 0;
      if (overflow || mul_overflows(t.num_elements, dtype_size(t.dtype), bytes)) {
        fail(ErrorCode::Overflow,
             "shape " + shape_to_string(t.shape) + " of " + std::string(to_string(t.dtype)) +
                 " does not fit in 64 bits of bytes",
             dims_at, what);
      }
      if (t.num_elements == 0) {
        fail(ErrorCode::ShapeMismatch,
             "shape " + shape_to_string(t.shape) + " has no elements; format v1 holds no empty tensors",
             dims_at, what);
      }
      if (t.byte_size != bytes) {
        fail(ErrorCode::ShapeMismatch,
             "byte size " + std::to_string(t.byte_size) + " disagrees with shape " +
                 shape_to_string(t.shape) + " of " + std::string(to_string(t.dtype)) + " (" +
                 std::to_string(bytes) + " bytes)",
             offset_at + 8, what);
      }
      // Offsets: 64-aligned, ascending, no overlaps and no holes beyond alignment padding.
      if (t.offset % kWeightAlignment != 0) {
        fail(ErrorCode::BadOffset, "offset " + std::to_string(t.offset) + " is not a multiple of 64",
             offset_at, what);
      }
      std::uint64_t end = 0;
      if (add_overflows(t.offset, t.byte_size, end)) {
        fail(ErrorCode::Overflow,
             "offset " + std::to_string(t.offset) + " + size " + std::to_string(t.byte_size) + " overflows",
             offset_at, what);
      }
      const std::uint64_t expected = i == 0 ? 0 : align_up(prev_end, offset_at);
      if (t.offset < expected) {
        fail(ErrorCode::BadOffset,
             "offset " + std::to_string(t.offset) + " overlaps the previous tensor, which ends at " +
                 std::to_string(prev_end) + " (tensors must be stored in table order)",
             offset_at, what);
      }
      if (t.offset > expected) {
        fail(ErrorCode::BadOffset,
             "hole of " + std::to_string(t.offset - expected) + " bytes before the tensor (expected offset " +
                 std::to_string(expected) + ")",
             offset_at, what);
      }
      if (end > hd.data_size) {
        fail(ErrorCode::BadOffset,
             "tensor ends at byte " + std::to_string(end) + " of the data section, which holds " +
                 std::to_string(hd.data_size) + " bytes",
             offset_at, what);
      }
      t.file_offset = hd.data_offset + t.offset;
      prev_end = end;
      tensors.push_back(std::move(t));
    }
    if (c.remaining() != 0) {
      fail(ErrorCode::BadOffset,
           std::to_string(c.remaining()) + " unused bytes at the end of the tensor table", c.at());
    }
    const std::uint64_t expected_size = align_up(prev_end, hd.data_offset);
    if (hd.data_size != expected_size) {
      fail(ErrorCode::BadOffset,
           "data section holds " + std::to_string(hd.data_size) + " bytes, the tensors need " +
               std::to_string(expected_size) + " (last tensor end rounded up to 64)",
           hd.data_offset + prev_end, tensors.empty() ? std::string() : tensor_what(tensors.back().name));
    }
    auto& by_name = out_.by_name_;
    by_name.resize(tensors.size());
    for (std::size_t i = 0; i < by_name.size(); ++i) by_name[i] = static_cast<std::uint32_t>(i);
    std::sort(by_name.begin(), by_name.end(),
              [&](std::uint32_t a, std::uint32_t b) { return tensors[a].name < tensors[b].name; });
  }

  // ---- data ----

  void load_data() {
    const WeightHeader& hd = out_.header_;
    if (hd.data_size == 0) return;
    std::uint8_t* raw = nullptr;
    try {
      raw = static_cast<std::uint8_t*>(
          ::operator new (static_cast<std::size_t>(hd.data_size), std::align_val_t{kWeightAlignment}));
    } catch (const std::bad_alloc&) {
      fail(ErrorCode::LimitExceeded,
           "cannot allocate " + std::to_string(hd.data_size) + " bytes for the tensor data", hd.data_offset);
    }
    out_.data_.reset(raw);
    src_.read(hd.data_offset, raw, static_cast<std::size_t>(hd.data_size));

    const auto& tensors = out_.tensors_;
    for (std::size_t i = 0; i < tensors.size(); ++i) {
      const TensorInfo& t = tensors[i];
      const std::uint64_t end = t.offset + t.byte_size;
      const std::uint64_t next = i + 1 < tensors.size() ? tensors[i + 1].offset : hd.data_size;
      for (std::uint64_t b = end; b < next; ++b) {
        if (raw[b] != 0) {
          fail(ErrorCode::BadOffset, "non-zero padding byte after the tensor", hd.data_offset + b,
               tensor_what(t.name));
        }
      }
      if (options_.verify_checksums && t.has_crc32) {
        const std::uint32_t crc = crc32(raw + t.offset, static_cast<std::size_t>(t.byte_size));
        if (crc != t.crc32) {
          fail(ErrorCode::ChecksumMismatch,
               "tensor data CRC32 is " + hex(crc) + ", the table records " + hex(t.crc32), t.file_offset,
               tensor_what(t.name));
        }
      }
    }
  }

  Source& src_;
  ReadOptions options_;
  WeightFile out_;
};

}  // namespace detail

// ---- WeightFile ---------------------------------------------------------------------------------

void WeightFile::AlignedDeleter::operator()(std::uint8_t* p) const noexcept {
  ::operator delete (p, std::align_val_t{kWeightAlignment});
}

WeightFile::WeightFile(WeightFile&&) noexcept = default;
WeightFile& WeightFile::operator=(WeightFile&&) noexcept = default;
WeightFile::~WeightFile() = default;

WeightFile WeightFile::open(const std::string& path, const ReadOptions& options) {
  FileSource src(path);
  return detail::WeightParser(src, path, options).run();
}

WeightFile WeightFile::from_memory(std::vector<std::uint8_t> bytes, const ReadOptions& options,
                                   std::string name) {
  MemorySource src(bytes);
  return detail::WeightParser(src, std::move(name), options).run();
}

const TensorInfo* WeightFile::find(std::string_view name) const noexcept {
  const auto it =
      std::lower_bound(by_name_.begin(), by_name_.end(), name,
                       [this](std::uint32_t i, std::string_view n) { return tensors_[i].name < n; });
  if (it == by_name_.end() || tensors_[*it].name != name) return nullptr;
  return &tensors_[*it];
}

const TensorInfo& WeightFile::at(std::string_view name) const {
  if (const TensorInfo* t = find(name)) return *t;
  throw Error(ErrorCode::MissingTensor, "the weight file has no tensor '" + std::string(name) + "'",
              name_ + ", tensor '" + std::string(name) + "'");
}

ConstView<std::uint8_t> WeightFile::bytes(const TensorInfo& info) const noexcept {
  return {data_.get() + info.offset, static_cast<std::size_t>(info.byte_size)};
}

ConstView<float> WeightFile::f32(std::string_view name) const {
  const TensorInfo& t = at(name);
  if (t.dtype != DType::F32) {
    throw Error(ErrorCode::BadDType,
                "tensor '" + t.name + "' is " + std::string(to_string(t.dtype)) + ", expected f32",
                name_ + ", tensor '" + t.name + "'");
  }
  return {reinterpret_cast<const float*>(data_.get() + t.offset), static_cast<std::size_t>(t.num_elements)};
}

namespace {

float half_to_float(std::uint16_t h) noexcept {
  const std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16;
  std::uint32_t exp = (h >> 10) & 0x1Fu;
  std::uint32_t mant = h & 0x3FFu;
  std::uint32_t bits = 0;
  if (exp == 0x1F) {
    bits = sign | 0x7F800000u | (mant << 13);  // inf / nan
  } else if (exp != 0) {
    bits = sign | ((exp + 112) << 23) | (mant << 13);
  } else if (mant != 0) {
    // Subnormal half: normalise into a float.
    exp = 113;
    while ((mant & 0x400u) == 0) {
      mant <<= 1;
      --exp;
    }
    bits = sign | (exp << 23) | ((mant & 0x3FFu) << 13);
  } else {
    bits = sign;
  }
  float f = 0;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

}  // namespace

std::vector<float> WeightFile::to_f32(std::string_view name) const {
  const TensorInfo& t = at(name);
  const std::uint8_t* p = data_.get() + t.offset;
  std::vector<float> out(static_cast<std::size_t>(t.num_elements));
  switch (t.dtype) {
    case DType::F32:
      std::memcpy(out.data(), p, out.size() * sizeof(float));
      break;
    case DType::F16:
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = half_to_float(load_u16(p + 2 * i));
      break;
    case DType::BF16:
      for (std::size_t i = 0; i < out.size(); ++i) {
        const std::uint32_t bits = static_cast<std::uint32_t>(load_u16(p + 2 * i)) << 16;
        std::memcpy(&out[i], &bits, sizeof bits);
      }
      break;
    case DType::F64:
      for (std::size_t i = 0; i < out.size(); ++i) {
        double d = 0;
        std::memcpy(&d, p + 8 * i, sizeof d);
        out[i] = static_cast<float>(d);
      }
      break;
    default:
      throw Error(
          ErrorCode::BadDType,
          "tensor '" + t.name + "' is " + std::string(to_string(t.dtype)) + ", not a floating-point tensor",
          name_ + ", tensor '" + t.name + "'");
  }
  return out;
}

BindResult WeightFile::bind(const std::vector<TensorSpec>& specs, BindMode mode) const {
  struct Problem {
    ErrorCode code;
    std::string name;
    std::string message;
  };
  // Report order: what is missing, then what is wrong, then what is extra.
  auto rank = [](ErrorCode c) {
    switch (c) {
      case ErrorCode::MissingTensor:
        return 0;
      case ErrorCode::ShapeMismatch:
        return 1;
      case ErrorCode::BadDType:
        return 2;
      default:
        return 3;
    }
  };
  std::vector<Problem> problems;
  BindResult result;
  result.tensors.reserve(specs.size());
  std::vector<bool> used(tensors_.size(), false);
  std::set<std::string_view> spec_names;
  for (const TensorSpec& s : specs) {
    if (!spec_names.insert(s.name).second) {
      throw Error(ErrorCode::InvalidArgument, "the model spec names tensor '" + s.name + "' twice",
                  name_ + ", tensor '" + s.name + "'");
    }
    const TensorInfo* t = find(s.name);
    if (!t) {
      problems.push_back({ErrorCode::MissingTensor, s.name,
                          "tensor '" + s.name + "' (" + std::string(to_string(s.dtype)) + " " +
                              shape_to_string(s.shape) + ") is missing"});
      result.tensors.push_back({});
      continue;
    }
    used[static_cast<std::size_t>(t - tensors_.data())] = true;
    if (t->shape != s.shape) {
      problems.push_back({ErrorCode::ShapeMismatch, s.name,
                          "tensor '" + s.name + "': the model expects shape " + shape_to_string(s.shape) +
                              ", the file has " + shape_to_string(t->shape)});
    }
    if (t->dtype != s.dtype) {
      problems.push_back({ErrorCode::BadDType, s.name,
                          "tensor '" + s.name + "': the model expects dtype " +
                              std::string(to_string(s.dtype)) + ", the file has " +
                              std::string(to_string(t->dtype))});
    }
    result.tensors.push_back({t, data_.get() + t->offset});
  }
  for (std::size_t i = 0; i < tensors_.size(); ++i) {
    if (used[i]) continue;
    if (mode == BindMode::Strict) {
      problems.push_back({ErrorCode::UnexpectedTensor, tensors_[i].name,
                          "tensor '" + tensors_[i].name + "' is not used by the model (strict binding)"});
    } else {
      result.unused.push_back(tensors_[i].name);
    }
  }
  if (!problems.empty()) {
    std::stable_sort(problems.begin(), problems.end(),
                     [&](const Problem& a, const Problem& b) { return rank(a.code) < rank(b.code); });
    constexpr std::size_t kListed = 8;
    std::string message = problems.front().message;
    for (std::size_t i = 1; i < std::min(problems.size(), kListed); ++i)
      message += "; " + problems[i].message;
    if (problems.size() > kListed) message += "; and " + std::to_string(problems.size() - kListed) + " more";
    throw Error(problems.front().code, message, name_ + ", tensor '" + problems.front().name + "'");
  }
  return result;
}

}  // namespace henav::ssc
