#pragma once
// Status: the value returned for expected outcomes and by Options::validate().
#include <string>
#include <utility>

namespace henav {

class Status {
 public:
  Status() = default;  // ok
  static Status ok() { return Status(); }
  static Status failure(std::string message) { return Status(std::move(message)); }

  bool is_ok() const noexcept { return ok_; }
  explicit operator bool() const noexcept { return ok_; }
  const std::string& message() const noexcept { return message_; }

 private:
  explicit Status(std::string message) : ok_(false), message_(std::move(message)) {}
  bool ok_ = true;
  std::string message_;
};

}  // namespace henav
