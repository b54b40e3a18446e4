#pragma once
// henav::Error: thrown for bad input at the API boundary (corrupt files, invalid options,
// shape mismatches). Expected outcomes on the per-cycle path are Status values instead.
#include <stdexcept>
#include <string>
#include <string_view>

#include "henav/export.hpp"

namespace henav {

enum class ErrorCode {
  InvalidArgument,   // a parameter or option is out of range or inconsistent
  InvalidInput,      // input data (points, images, poses) is malformed, e.g. NaN
  OutOfBounds,       // an index or coordinate lies outside a fixed extent
  IoError,           // a file could not be opened, read or written
  ParseError,        // a file's contents are not in the expected format
  Unsupported,       // a valid request this build cannot serve
  Internal,          // a dependency failed in an unexpected way
  // Weight file (docs/weights-format.md); the context names the byte offset and tensor.
  BadMagic,          // not a henav weight file (or mangled by a text-mode transfer)
  ByteOrder,         // the endianness mark is not little-endian
  UnsupportedVersion,  // a newer major format version, or reserved bits this reader does not know
  Truncated,         // the file or a section ends before the data it declares
  LimitExceeded,     // a count or size above a hard limit or above the bytes remaining
  Overflow,          // size arithmetic (elements x dtype size, offset + size) overflows
  DuplicateName,     // two tensors or two metadata keys share a name
  BadDType,          // an unknown dtype or value type, or the wrong dtype for a use
  BadOffset,         // a misaligned, overlapping, out-of-range or inconsistent offset, or a hole
  ChecksumMismatch,  // a CRC32 over the tables or a tensor's data does not match
  MissingTensor,     // the model needs a tensor the file lacks
  ShapeMismatch,     // a tensor's shape disagrees with the model or with its byte size
  UnexpectedTensor,  // the file holds a tensor the model does not use (strict binding)
};

HENAV_API std::string_view to_string(ErrorCode code) noexcept;

class HENAV_API Error : public std::runtime_error {
 public:
  // `context` names what was being done or which file/field was involved.
  Error(ErrorCode code, const std::string& message, std::string context = {});

  ErrorCode code() const noexcept { return code_; }
  const std::string& context() const noexcept { return context_; }
  const std::string& message() const noexcept { return message_; }

 private:
  ErrorCode code_;
  std::string message_;
  std::string context_;
};

}  // namespace henav
