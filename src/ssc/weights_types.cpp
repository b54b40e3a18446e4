// dtype and metadata value helpers of the weight file (include/henav/ssc/weights.hpp).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "henav/core/error.hpp"
#include "henav/ssc/weights.hpp"

namespace henav::ssc {

std::string_view to_string(DType dtype) noexcept {
  switch (dtype) {
    case DType::F32:
      return "f32";
    case DType::F16:
      return "f16";
    case DType::BF16:
      return "bf16";
    case DType::F64:
      return "f64";
    case DType::I8:
      return "i8";
    case DType::U8:
      return "u8";
    case DType::I16:
      return "i16";
    case DType::I32:
      return "i32";
    case DType::I64:
      return "i64";
  }
  return "?";
}

std::size_t dtype_size(DType dtype) noexcept {
  switch (dtype) {
    case DType::I8:
    case DType::U8:
      return 1;
    case DType::F16:
    case DType::BF16:
    case DType::I16:
      return 2;
    case DType::F32:
    case DType::I32:
      return 4;
    case DType::F64:
    case DType::I64:
      return 8;
  }
  return 0;
}

bool is_valid_dtype(std::uint8_t code) noexcept {
  return code >= static_cast<std::uint8_t>(DType::F32) && code <= static_cast<std::uint8_t>(DType::I64);
}

std::string shape_to_string(const std::vector<std::uint64_t>& shape) {
  std::string out = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) out += ", ";
    out += std::to_string(shape[i]);
  }
  out += "]";
  return out;
}

std::string_view to_string(MetaType type) noexcept {
  switch (type) {
    case MetaType::U64:
      return "u64";
    case MetaType::I64:
      return "i64";
    case MetaType::F64:
      return "f64";
    case MetaType::String:
      return "string";
    case MetaType::U64Array:
      return "u64[]";
    case MetaType::I64Array:
      return "i64[]";
    case MetaType::F64Array:
      return "f64[]";
    case MetaType::StringArray:
      return "string[]";
  }
  return "?";
}

namespace {

template <class T>
const T& get_as(const MetaValue::Storage& v, MetaType wanted) {
  if (const T* p = std::get_if<T>(&v)) return *p;
  throw Error(ErrorCode::ParseError, "metadata value is " +
                                         std::string(to_string(static_cast<MetaType>(v.index() + 1))) +
                                         ", expected " + std::string(to_string(wanted)));
}

std::string format_double(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  // Prefer the shortest form that reads back to the same value (0.2 rather than 0.20000000000000001).
  for (int prec = 1; prec <= 17; ++prec) {
    char shorter[32];
    std::snprintf(shorter, sizeof shorter, "%.*g", prec, v);
    if (std::strtod(shorter, nullptr) == v) return shorter;
  }
  return buf;
}

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += buf;
    } else {
      out += c;
    }
  }
  out += '"';
  return out;
}

template <class T, class F>
std::string join(const std::vector<T>& v, F&& f) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) out += ", ";
    out += f(v[i]);
  }
  return out + "]";
}

}  // namespace

std::uint64_t MetaValue::as_u64() const { return get_as<std::uint64_t>(value_, MetaType::U64); }
std::int64_t MetaValue::as_i64() const { return get_as<std::int64_t>(value_, MetaType::I64); }
double MetaValue::as_f64() const {
  if (const auto* u = std::get_if<std::uint64_t>(&value_)) return static_cast<double>(*u);
  if (const auto* i = std::get_if<std::int64_t>(&value_)) return static_cast<double>(*i);
  return get_as<double>(value_, MetaType::F64);
}
const std::string& MetaValue::as_string() const { return get_as<std::string>(value_, MetaType::String); }
const std::vector<std::uint64_t>& MetaValue::as_u64_array() const {
  return get_as<std::vector<std::uint64_t>>(value_, MetaType::U64Array);
}
const std::vector<std::int64_t>& MetaValue::as_i64_array() const {
  return get_as<std::vector<std::int64_t>>(value_, MetaType::I64Array);
}
const std::vector<double>& MetaValue::as_f64_array() const {
  return get_as<std::vector<double>>(value_, MetaType::F64Array);
}
const std::vector<std::string>& MetaValue::as_string_array() const {
  return get_as<std::vector<std::string>>(value_, MetaType::StringArray);
}

std::string MetaValue::to_display_string() const {
  struct Visitor {
    std::string operator()(std::uint64_t v) const { return std::to_string(v); }
    std::string operator()(std::int64_t v) const { return std::to_string(v); }
    std::string operator()(double v) const { return format_double(v); }
    std::string operator()(const std::string& v) const { return quote(v); }
    std::string operator()(const std::vector<std::uint64_t>& v) const {
      return join(v, [](std::uint64_t x) { return std::to_string(x); });
    }
    std::string operator()(const std::vector<std::int64_t>& v) const {
      return join(v, [](std::int64_t x) { return std::to_string(x); });
    }
    std::string operator()(const std::vector<double>& v) const { return join(v, format_double); }
    std::string operator()(const std::vector<std::string>& v) const { return join(v, quote); }
  };
  return std::visit(Visitor{}, value_);
}

Metadata::Metadata(std::vector<Entry> entries) : entries_(std::move(entries)) {
  by_key_.resize(entries_.size());
  for (std::size_t i = 0; i < by_key_.size(); ++i) by_key_[i] = static_cast<std::uint32_t>(i);
  std::sort(by_key_.begin(), by_key_.end(),
            [this](std::uint32_t a, std::uint32_t b) { return entries_[a].key < entries_[b].key; });
  for (std::size_t i = 1; i < by_key_.size(); ++i) {
    if (entries_[by_key_[i - 1]].key == entries_[by_key_[i]].key) {
      throw Error(ErrorCode::DuplicateName, "metadata key '" + entries_[by_key_[i]].key + "' appears twice");
    }
  }
}

const MetaValue* Metadata::find(std::string_view key) const noexcept {
  const auto it =
      std::lower_bound(by_key_.begin(), by_key_.end(), key,
                       [this](std::uint32_t i, std::string_view k) { return entries_[i].key < k; });
  if (it == by_key_.end() || entries_[*it].key != key) return nullptr;
  return &entries_[*it].value;
}

const MetaValue& Metadata::at(std::string_view key) const {
  if (const MetaValue* v = find(key)) return *v;
  throw Error(ErrorCode::ParseError, "required metadata key '" + std::string(key) + "' is missing");
}

namespace {

// Runs `f` and re-throws a type error with the key named.
template <class F>
auto keyed(std::string_view key, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error& e) {
    if (e.code() != ErrorCode::ParseError) throw;
    throw Error(ErrorCode::ParseError, "metadata key '" + std::string(key) + "': " + e.message());
  }
}

// Grid vectors written from integers (e.g. voxel size [1, 1, 1]) arrive as u64[] / i64[].
std::vector<double> numeric_array(const MetaValue& v) {
  if (const auto* u = std::get_if<std::vector<std::uint64_t>>(&v.storage())) return {u->begin(), u->end()};
  if (const auto* i = std::get_if<std::vector<std::int64_t>>(&v.storage())) return {i->begin(), i->end()};
  return v.as_f64_array();
}

template <class T>
void copy3(std::string_view key, const std::vector<T>& v, T (&out)[3]) {
  if (v.size() != 3) {
    throw Error(ErrorCode::ParseError, "metadata key '" + std::string(key) + "' has " +
                                           std::to_string(v.size()) + " values, expected 3");
  }
  std::copy(v.begin(), v.end(), out);
}

}  // namespace

ModelInfo read_model_info(const Metadata& m) {
  namespace k = meta_keys;
  ModelInfo info;
  info.arch = keyed(k::kArch, [&] { return m.at(k::kArch).as_string(); });
  info.arch_version = keyed(k::kArchVersion, [&] { return m.at(k::kArchVersion).as_u64(); });
  info.num_classes = keyed(k::kNumClasses, [&] { return m.at(k::kNumClasses).as_u64(); });
  copy3(k::kVoxelSize, keyed(k::kVoxelSize, [&] { return numeric_array(m.at(k::kVoxelSize)); }),
        info.voxel_size);
  copy3(k::kGridDims, keyed(k::kGridDims, [&] { return m.at(k::kGridDims).as_u64_array(); }), info.grid_dims);
  info.input_layout = keyed(k::kInputLayout, [&] { return m.at(k::kInputLayout).as_string(); });
  info.provenance = keyed(k::kProvenance, [&] { return m.at(k::kProvenance).as_string(); });
  info.exporter = keyed(k::kExporter, [&] { return m.at(k::kExporter).as_string(); });
  if (m.find(k::kGridOrigin)) {
    copy3(k::kGridOrigin, keyed(k::kGridOrigin, [&] { return numeric_array(m.at(k::kGridOrigin)); }),
          info.grid_origin);
    info.has_grid_origin = true;
  }
  return info;
}

}  // namespace henav::ssc
