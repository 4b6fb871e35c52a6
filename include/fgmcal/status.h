// Status and Result: error values for every fallible call in fgmcal.
//
// No exceptions cross a thread or the per-frame path; functions return a Status
// (or a Result<T> carrying either a value or a Status). "Full" and "would
// block" are ordinary values of the callers' own types, never Status errors.
//
// Copies share the message (immutable): copying a Status, or a Result holding
// one, allocates nothing, so an error found once can be handed out per sample
// (SpinHarmonicSource's months without a table).
//
// Thread-safety: values; safe to copy between threads.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <variant>

#include "fgmcal/check.h"

namespace fgmcal {

// [[nodiscard]]: a Status dropped on the floor is an error nobody handles.
class [[nodiscard]] Status {
 public:
  enum class Code { kOk = 0, kInvalidArgument, kParseError, kNotFound, kIoError, kUnavailable };

  Status() = default;
  static Status ok() { return Status(); }
  static Status invalid_argument(std::string msg) { return Status(Code::kInvalidArgument, std::move(msg)); }
  static Status parse_error(std::string msg) { return Status(Code::kParseError, std::move(msg)); }
  static Status not_found(std::string msg) { return Status(Code::kNotFound, std::move(msg)); }
  static Status io_error(std::string msg) { return Status(Code::kIoError, std::move(msg)); }
  static Status unavailable(std::string msg) { return Status(Code::kUnavailable, std::move(msg)); }

  // Returns true iff the status is success.
  bool is_ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  // The message names the place of the error (file:line, row, field); empty for ok.
  const std::string& message() const { return message_ ? *message_ : empty_message(); }

 private:
  Status(Code code, std::string msg) : code_(code), message_(std::make_shared<const std::string>(std::move(msg))) {}
  static const std::string& empty_message() {
    static const std::string kEmpty;
    return kEmpty;
  }
  Code code_ = Code::kOk;
  std::shared_ptr<const std::string> message_;  // null for ok
};

// Result<T>: a T or a non-ok Status (a small stand-in for std::expected, which
// clang 14 cannot use with libstdc++ 12, and clang builds the fuzzers).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}         // NOLINT: implicit by design
  Result(Status status) : v_(std::move(status)) {}  // NOLINT: implicit by design

  bool is_ok() const { return std::holds_alternative<T>(v_); }
  // REQUIRES: is_ok().
  T& value() {
    FGMCAL_DCHECK(is_ok(), "Result::value() of an error");
    return std::get<T>(v_);
  }
  const T& value() const {
    FGMCAL_DCHECK(is_ok(), "Result::value() of an error");
    return std::get<T>(v_);
  }
  // Returns the error, or an ok Status when a value is held.
  Status status() const { return is_ok() ? Status::ok() : std::get<Status>(v_); }

 private:
  std::variant<T, Status> v_;
};

}  // namespace fgmcal
