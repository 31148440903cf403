// Status and Result<T>: how expected failures travel in taxirl (LevelDB's habit).
//
// A Status is OK or carries a code and a message that says what was wanted and what
// came. Result<T> holds either a T or a non-OK Status. Both are [[nodiscard]]: a
// failure is never silently dropped. Programmer errors are not Statuses; they abort.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace taxirl {

class [[nodiscard]] Status {
 public:
  enum class Code {
    kOk,
    kInvalidArgument,  // bad input from a user or a peer: a flag, a file, a message
    kCorruption,       // a file or frame whose bytes do not check out
    kIoError,          // the operating system said no
    kUnavailable,      // a peer did not answer in time
    kFailedPrecondition,
  };

  Status() = default;
  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string message) {
    return Status(Code::kInvalidArgument, std::move(message));
  }
  static Status Corruption(std::string message) {
    return Status(Code::kCorruption, std::move(message));
  }
  static Status IoError(std::string message) { return Status(Code::kIoError, std::move(message)); }
  static Status Unavailable(std::string message) {
    return Status(Code::kUnavailable, std::move(message));
  }
  static Status FailedPrecondition(std::string message) {
    return Status(Code::kFailedPrecondition, std::move(message));
  }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  std::string ToString() const;

 private:
  Status(Code code, std::string message) : code_(code), message_(std::move(message)) {}

  Code code_ = Code::kOk;
  std::string message_;
};

namespace status_internal {
// Prints "Result: <what>: <status>" to stderr and aborts: how a Result reports a
// programmer error.
[[noreturn]] void AbortResult(const char* what, const Status& status);
}  // namespace status_internal

// Either a value or the Status that explains why there is none. Reading the value of a
// Result that holds a Status (value(), operator*, operator->), or making one from an OK
// Status, is a programmer error: it prints the Status and aborts.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}         // NOLINT: implicit, like absl::StatusOr
  Result(Status status) : status_(std::move(status)) {  // NOLINT
    if (status_.ok()) {
      status_internal::AbortResult("made from an OK Status, which carries no value", status_);
    }
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  T& value() & {
    CheckValue();
    return *value_;
  }
  const T& value() const& {
    CheckValue();
    return *value_;
  }
  T&& value() && {
    CheckValue();
    return std::move(*value_);
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  void CheckValue() const {
    if (!value_) [[unlikely]] {
      status_internal::AbortResult("value read from a Result that holds an error", status_);
    }
  }

  std::optional<T> value_;
  Status status_;
};

}  // namespace taxirl
