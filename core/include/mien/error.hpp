// Errors that users can cause are values with readable messages (ACL style); programming
// errors are assertions. Result<T> holds either a value or an Error.
#pragma once

#include <cassert>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace mien {

// What kind of failure an Error is, for callers that act on it (an HTTP layer choosing a
// status, a retry loop). The message is for people; code is what programs switch on.
enum class ErrorCode {
  failed,          // anything not named below
  invalid_input,   // the caller's data is wrong; the message says where and why
  not_found,       // the thing asked for does not exist
  stale_revision,  // a conditional change was based on an older revision
  nothing_to_do,   // e.g. undo with an empty history
  busy,            // no capacity now; the same request may succeed later
};

// One thing wrong with the caller's input: where (an RFC 6901 pointer into the document it
// sent, "" for the whole of it) and why.
struct InputIssue {
  std::string pointer;
  std::string message;

  bool operator==(const InputIssue&) const = default;
};
using InputIssues = std::vector<InputIssue>;

struct Error {
  std::string message;
  ErrorCode code = ErrorCode::failed;
  InputIssues issues = {};  // for invalid_input: each bad field, when the input is a document
};

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : state_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : state_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(state_); }
  explicit operator bool() const { return ok(); }

  const T& value() const& {
    assert(ok());
    return std::get<T>(state_);
  }
  T& value() & {
    assert(ok());
    return std::get<T>(state_);
  }
  T&& value() && {
    assert(ok());
    return std::get<T>(std::move(state_));
  }
  const T& operator*() const& { return value(); }
  const T* operator->() const { return &value(); }

  const Error& error() const {
    assert(!ok());
    return std::get<Error>(state_);
  }

 private:
  std::variant<T, Error> state_;
};

// A Result without a value: success, or an Error.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)), failed_(true) {}  // NOLINT: implicit by design
  static Status success() { return {}; }

  bool ok() const { return !failed_; }
  explicit operator bool() const { return ok(); }
  const Error& error() const {
    assert(failed_);
    return error_;
  }

 private:
  Error error_;
  bool failed_ = false;
};

}  // namespace mien
