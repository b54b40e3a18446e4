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
