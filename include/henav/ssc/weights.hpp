#pragma once
// The henav weight file (.hnw), format v1: reader, validation and binding to a model spec.
// The byte layout and every reader rule are in docs/weights-format.md.
//
// A WeightFile is only ever returned fully validated: header, metadata, tensor table, offsets,
// padding and (unless switched off) every CRC32 are checked before open() returns, so a caller
// never sees a half-loaded model. Every failure is a henav::Error whose ErrorCode says what
// went wrong and whose context names the file, byte offset and tensor where known.
//
// Tensor data is copied into one 64-byte-aligned buffer; each tensor starts 64-byte aligned in
// it. Views stay valid while the WeightFile lives (moving it keeps them valid too).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "henav/export.hpp"

namespace henav::ssc {

// ---- Format constants -------------------------------------------------------------------------

inline constexpr std::uint16_t kWeightFormatMajor = 1;  // a reader rejects any other major
inline constexpr std::uint16_t kWeightFormatMinor = 0;  // a reader accepts any minor of its major
inline constexpr std::size_t kWeightHeaderBytes = 64;
inline constexpr std::size_t kWeightAlignment = 64;            // of every tensor in the data section
inline constexpr std::uint16_t kWeightByteOrderMark = 0xFEFF;  // stored as bytes FF FE

// Hard limits: every count and length in a file is checked against these and against the bytes
// remaining in its section before anything is allocated.
inline constexpr std::uint64_t kMaxWeightHeaderBytes = 4096;
inline constexpr std::uint64_t kMaxMetadataBytes = std::uint64_t{16} << 20;
inline constexpr std::uint64_t kMaxTensorTableBytes = std::uint64_t{64} << 20;
inline constexpr std::uint64_t kMaxMetadataEntries = 65536;
inline constexpr std::uint64_t kMaxTensors = 65536;
inline constexpr std::uint64_t kMaxNameBytes = 255;  // tensor names and metadata keys
inline constexpr std::uint64_t kMaxStringBytes = std::uint64_t{1} << 20;
inline constexpr std::uint64_t kMaxArrayElements = std::uint64_t{1} << 20;
inline constexpr std::size_t kMaxRank = 8;

// Element types of stored tensors. The numbers are the on-disk codes; 0 is never valid.
enum class DType : std::uint8_t {
  F32 = 1,
  F16 = 2,
  BF16 = 3,
  F64 = 4,
  I8 = 5,
  U8 = 6,
  I16 = 7,
  I32 = 8,
  I64 = 9,
};

HENAV_API std::string_view to_string(DType dtype) noexcept;
HENAV_API std::size_t dtype_size(DType dtype) noexcept;
// True for the codes above; the reader rejects any other byte with BadDType.
HENAV_API bool is_valid_dtype(std::uint8_t code) noexcept;

// "[16, 1, 7, 7, 7]"; "[]" for a scalar.
HENAV_API std::string shape_to_string(const std::vector<std::uint64_t>& shape);

// ---- Metadata ---------------------------------------------------------------------------------

// Value types of metadata entries; the numbers are the on-disk codes.
enum class MetaType : std::uint8_t {
  U64 = 1,
  I64 = 2,
  F64 = 3,
  String = 4,
  U64Array = 5,
  I64Array = 6,
  F64Array = 7,
  StringArray = 8,
};

HENAV_API std::string_view to_string(MetaType type) noexcept;

class HENAV_API MetaValue {
 public:
  // Alternatives in MetaType order, so type() is the index + 1.
  using Storage = std::variant<std::uint64_t, std::int64_t, double, std::string, std::vector<std::uint64_t>,
                               std::vector<std::int64_t>, std::vector<double>, std::vector<std::string>>;

  MetaValue() = default;
  explicit MetaValue(Storage value) : value_(std::move(value)) {}

  MetaType type() const noexcept { return static_cast<MetaType>(value_.index() + 1); }
  const Storage& storage() const noexcept { return value_; }

  // Typed access; a wrong type throws henav::Error(ParseError) naming both types.
  std::uint64_t as_u64() const;
  std::int64_t as_i64() const;
  double as_f64() const;  // also converts U64 / I64 values
  const std::string& as_string() const;
  const std::vector<std::uint64_t>& as_u64_array() const;
  const std::vector<std::int64_t>& as_i64_array() const;
  const std::vector<double>& as_f64_array() const;
  const std::vector<std::string>& as_string_array() const;

  // Human-readable rendering for `henav info` ("[0.2, 0.2, 0.2]", "\"lbscnet\"").
  std::string to_display_string() const;

 private:
  Storage value_;
};

class HENAV_API Metadata {
 public:
  struct Entry {
    std::string key;
    MetaValue value;
  };

  Metadata() = default;
  // Throws henav::Error(DuplicateName) if two entries share a key.
  explicit Metadata(std::vector<Entry> entries);

  const std::vector<Entry>& entries() const noexcept { return entries_; }  // in file order
  std::size_t size() const noexcept { return entries_.size(); }
  const MetaValue* find(std::string_view key) const noexcept;
  // Throws henav::Error(ParseError) "required metadata key '...' is missing".
  const MetaValue& at(std::string_view key) const;

 private:
  std::vector<Entry> entries_;
  std::vector<std::uint32_t> by_key_;  // indices into entries_, sorted by key
};

// Required metadata keys of an henav model file (docs/weights-format.md, "Metadata keys").
namespace meta_keys {
inline constexpr std::string_view kArch = "henav.arch";                 // string, e.g. "lbscnet"
inline constexpr std::string_view kArchVersion = "henav.arch_version";  // u64
inline constexpr std::string_view kNumClasses = "henav.num_classes";    // u64, incl. "empty"
inline constexpr std::string_view kVoxelSize = "henav.voxel_size";      // f64[3], metres (x, y, z)
inline constexpr std::string_view kGridDims = "henav.grid_dims";        // u64[3], voxels (x, y, z)
inline constexpr std::string_view kInputLayout = "henav.input_layout";  // string, e.g. "xyzr"
inline constexpr std::string_view kProvenance = "henav.provenance";     // string, free text
inline constexpr std::string_view kExporter = "henav.exporter";         // string, "<tool> <version>"
// Optional.
inline constexpr std::string_view kGridOrigin = "henav.grid_origin";  // f64[3], metres, voxel (0,0,0) corner
inline constexpr std::string_view kClassNames = "henav.class_names";  // string[num_classes]
inline constexpr std::string_view kBnFolded = "henav.bn_folded";      // u64 0/1
inline constexpr std::string_view kSpconv1x1Fixed = "henav.spconv_1x1_fixed";  // u64 0/1 (spec §6 quirk)
}  // namespace meta_keys

// What a network needs to know about a model file besides its tensors.
struct ModelInfo {
  std::string arch;
  std::uint64_t arch_version = 0;
  std::uint64_t num_classes = 0;
  double voxel_size[3] = {0, 0, 0};
  std::uint64_t grid_dims[3] = {0, 0, 0};
  std::string input_layout;
  std::string provenance;
  std::string exporter;
  bool has_grid_origin = false;
  double grid_origin[3] = {0, 0, 0};
};

// Reads the required keys (and henav.grid_origin when present). A missing key or a wrong value
// type or array length throws henav::Error(ParseError) naming the key.
HENAV_API ModelInfo read_model_info(const Metadata& metadata);

// ---- Tensors ----------------------------------------------------------------------------------

// A read-only contiguous view (std::span is C++20).
template <class T>
class ConstView {
 public:
  ConstView() = default;
  ConstView(const T* data, std::size_t size) noexcept : data_(data), size_(size) {}
  const T* data() const noexcept { return data_; }
  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }
  const T* begin() const noexcept { return data_; }
  const T* end() const noexcept { return data_ + size_; }
  const T& operator[](std::size_t i) const noexcept { return data_[i]; }

 private:
  const T* data_ = nullptr;
  std::size_t size_ = 0;
};

struct TensorInfo {
  std::string name;
  DType dtype = DType::F32;
  std::vector<std::uint64_t> shape;  // row-major; empty = scalar
  std::uint64_t num_elements = 0;
  std::uint64_t offset = 0;       // relative to the data section, a multiple of 64
  std::uint64_t byte_size = 0;    // num_elements * dtype_size(dtype)
  std::uint64_t file_offset = 0;  // absolute, for messages
  bool has_crc32 = false;
  std::uint32_t crc32 = 0;  // of the tensor's bytes, when has_crc32
};

struct ReadOptions {
  bool verify_checksums = true;  // table CRC and per-tensor CRCs; `henav info` skips them unless --verify
  std::uint64_t max_file_bytes = std::uint64_t{16} << 30;  // LimitExceeded above this
};

// The fixed header as read (docs/weights-format.md, "Header").
struct WeightHeader {
  std::uint16_t version_major = 0;
  std::uint16_t version_minor = 0;
  std::uint16_t header_size = 0;
  std::uint64_t metadata_offset = 0;  // == header_size
  std::uint64_t metadata_size = 0;
  std::uint64_t table_offset = 0;
  std::uint64_t table_size = 0;
  std::uint64_t data_offset = 0;
  std::uint64_t data_size = 0;  // file_size - data_offset
  std::uint64_t file_size = 0;
  std::uint32_t table_crc32 = 0;
};

// What a network expects of one tensor.
struct TensorSpec {
  std::string name;
  DType dtype = DType::F32;
  std::vector<std::uint64_t> shape;
};

enum class BindMode : std::uint8_t {
  Strict,   // file tensors the spec does not name are errors (UnexpectedTensor)
  Lenient,  // they are listed in BindResult::unused
};

struct BoundTensor {
  const TensorInfo* info = nullptr;
  const void* data = nullptr;  // 64-byte aligned, info->byte_size bytes
  const float* f32() const noexcept { return static_cast<const float*>(data); }
};

struct BindResult {
  std::vector<BoundTensor> tensors;  // one per spec, in spec order
  std::vector<std::string> unused;   // file tensors the spec did not name (lenient mode), file order
};

namespace detail {
class WeightParser;
}  // namespace detail

class HENAV_API WeightFile {
 public:
  // Reads and validates a file. IoError if it cannot be opened or read.
  static WeightFile open(const std::string& path, const ReadOptions& options = {});
  // Same validation over bytes already in memory; `name` appears in error contexts.
  static WeightFile from_memory(std::vector<std::uint8_t> bytes, const ReadOptions& options = {},
                                std::string name = "<memory>");

  WeightFile(WeightFile&&) noexcept;
  WeightFile& operator=(WeightFile&&) noexcept;
  WeightFile(const WeightFile&) = delete;
  WeightFile& operator=(const WeightFile&) = delete;
  ~WeightFile();

  const std::string& name() const noexcept { return name_; }
  const WeightHeader& header() const noexcept { return header_; }
  const Metadata& metadata() const noexcept { return metadata_; }
  const std::vector<TensorInfo>& tensors() const noexcept { return tensors_; }  // in data order
  // Whether the CRCs were checked while loading (ReadOptions::verify_checksums).
  bool checksums_verified() const noexcept { return checksums_verified_; }

  const TensorInfo* find(std::string_view name) const noexcept;
  // Throws henav::Error(MissingTensor) naming the tensor.
  const TensorInfo& at(std::string_view name) const;

  // The tensor's bytes (64-byte aligned). `info` must come from this file.
  ConstView<std::uint8_t> bytes(const TensorInfo& info) const noexcept;
  // Typed view of an f32 tensor; BadDType if it is not f32, MissingTensor if absent.
  ConstView<float> f32(std::string_view name) const;
  // Any floating tensor (f32, f16, bf16, f64) converted to f32; BadDType for integer tensors.
  std::vector<float> to_f32(std::string_view name) const;

  // Checks the file against a model spec: MissingTensor, ShapeMismatch (both shapes stated),
  // BadDType (both dtypes stated), and in strict mode UnexpectedTensor. Every problem is listed
  // in the message; the code is that of the first problem found, in the order above. A spec
  // naming a tensor twice is InvalidArgument.
  BindResult bind(const std::vector<TensorSpec>& specs, BindMode mode = BindMode::Strict) const;

 private:
  struct AlignedDeleter {
    void operator()(std::uint8_t* p) const noexcept;
  };
  friend class detail::WeightParser;
  WeightFile() = default;

  std::string name_;
  WeightHeader header_;
  Metadata metadata_;
  std::vector<TensorInfo> tensors_;
  std::vector<std::uint32_t> by_name_;                    // indices into tensors_, sorted by name
  std::unique_ptr<std::uint8_t[], AlignedDeleter> data_;  // the data section, 64-byte aligned
  bool checksums_verified_ = false;
};

}  // namespace henav::ssc
