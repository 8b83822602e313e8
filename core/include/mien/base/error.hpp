// Errors that users can cause are values with readable messages (ACL style); programming
// errors are assertions. Result<T> holds either a value or an Error.
#pragma once

#include <cassert>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace mien {

// What kind of failure an Error is, for callers that act on it: the HTTP layer turns each into
// its one status (server/http/problem.cpp), a retry loop tells a lost race from a failure. The
// message is for people; code and issues are what programs read, never the message's words.
enum class ErrorCode {
  failed,                // anything not named below: the server's fault (500)
  invalid_input,         // the caller's data is wrong; issues say where and why (422)
  malformed_input,       // the caller's bytes are not the format asked for, e.g. not JSON (400)
  not_found,             // the thing asked for does not exist (404)
  stale_revision,        // a conditional change was based on an older revision (412)
  lost_race,             // a conditional write found that another writer came first
  nothing_to_do,         // e.g. undo with an empty history (409)
  conflict,              // the thing cannot be changed so in the state it is in (409)
  busy,                  // no capacity now; the same request may succeed later (503)
  unavailable,           // something the server needs cannot be reached now (503)
  unauthenticated,       // the request names no credentials, or not the ones needed (401)
  forbidden,             // the credentials do not open this thing (403)
  unsupported_media,     // the body's type is not one this takes (415)
  too_large,             // the body is larger than this takes (413)
  headers_too_large,     // too many or too long request headers (431)
  method_not_allowed,    // the path exists, not with this method (405)
  insufficient_storage,  // the server has no room to keep it (507)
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
  InputIssues issues = {};  // invalid_input, malformed_input: each bad field
  // stale_revision: the revision the thing is at now, when it still exists.
  std::optional<int64_t> current_revision = {};
  // busy, unavailable: seconds after which trying again may succeed (0: unknown).
  int retry_after_seconds = 0;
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
