#include "henav/core/error.hpp"

namespace henav {

std::string_view to_string(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::InvalidArgument: return "InvalidArgument";
    case ErrorCode::InvalidInput: return "InvalidInput";
    case ErrorCode::OutOfBounds: return "OutOfBounds";
    case ErrorCode::IoError: return "IoError";
    case ErrorCode::ParseError: return "ParseError";
    case ErrorCode::Unsupported: return "Unsupported";
    case ErrorCode::Internal: return "Internal";
    case ErrorCode::BadMagic: return "BadMagic";
    case ErrorCode::ByteOrder: return "ByteOrder";
    case ErrorCode::UnsupportedVersion: return "UnsupportedVersion";
    case ErrorCode::Truncated: return "Truncated";
    case ErrorCode::LimitExceeded: return "LimitExceeded";
    case ErrorCode::Overflow: return "Overflow";
    case ErrorCode::DuplicateName: return "DuplicateName";
    case ErrorCode::BadDType: return "BadDType";
    case ErrorCode::BadOffset: return "BadOffset";
    case ErrorCode::ChecksumMismatch: return "ChecksumMismatch";
    case ErrorCode::MissingTensor: return "MissingTensor";
    case ErrorCode::ShapeMismatch: return "ShapeMismatch";
    case ErrorCode::UnexpectedTensor: return "UnexpectedTensor";
  }
  return "Unknown";
}

namespace {
std::string compose(ErrorCode code, const std::string& message, const std::string& context) {
  std::string out(to_string(code));
  out += ": ";
  out += message;
  if (!context.empty()) {
    out += " (";
    out += context;
    out += ")";
  }
  return out;
}
}  // namespace

Error::Error(ErrorCode code, const std::string& message, std::string context)
    : std::runtime_error(compose(code, message, context)),
      code_(code),
      message_(message),
      context_(std::move(context)) {}

}  // namespace henav
