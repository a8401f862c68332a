// Status and Result<T>: how pmstream reports errors at its boundaries (files, the network).
// A Status is ok or carries a code and a message that says what went wrong and where.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace pm {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // the caller asked for something impossible (bad option, bad range)
  kIoError,          // a file could not be opened, read or written
  kParseError,       // a file or message is malformed (with what and where in the message)
  kTruncated,        // the data ended before a complete record
  kCorrupt,          // a checksum or an invariant of the data failed
  kUnsupported,      // a valid but unsupported input (newer format version, unknown format)
  kInternal,         // a bug in pmstream
};

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status ok() { return {}; }
  static Status invalid_argument(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
  static Status io_error(std::string m) { return {StatusCode::kIoError, std::move(m)}; }
  static Status parse_error(std::string m) { return {StatusCode::kParseError, std::move(m)}; }
  static Status truncated(std::string m) { return {StatusCode::kTruncated, std::move(m)}; }
  static Status corrupt(std::string m) { return {StatusCode::kCorrupt, std::move(m)}; }
  static Status unsupported(std::string m) { return {StatusCode::kUnsupported, std::move(m)}; }
  static Status internal(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

  bool is_ok() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // Prefixes the message with context, e.g. the file name: "bunny.ply: vertex 12 is NaN".
  Status with_context(const std::string& context) const {
    if (is_ok()) return *this;
    return {code_, context + ": " + message_};
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}            // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {}    // NOLINT: implicit by design

  bool is_ok() const { return status_.is_ok(); }
  explicit operator bool() const { return is_ok(); }
  const Status& status() const { return status_; }

  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }
  T& operator*() & { return *value_; }
  const T& operator*() const& { return *value_; }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace pm

#define PM_CONCAT_INNER_(a, b) a##b
#define PM_CONCAT_(a, b) PM_CONCAT_INNER_(a, b)

// Returns the Status from the enclosing function if it is an error.
#define PM_RETURN_IF_ERROR(expr)                  \
  do {                                            \
    ::pm::Status pm_status_ = (expr);             \
    if (!pm_status_.is_ok()) return pm_status_;   \
  } while (0)

// Declares `lhs` from a Result expression, or returns its Status.
#define PM_ASSIGN_OR_RETURN(lhs, expr)                              \
  auto PM_CONCAT_(pm_result_, __LINE__) = (expr);                   \
  if (!PM_CONCAT_(pm_result_, __LINE__).is_ok())                    \
    return PM_CONCAT_(pm_result_, __LINE__).status();               \
  lhs = std::move(PM_CONCAT_(pm_result_, __LINE__)).value()
