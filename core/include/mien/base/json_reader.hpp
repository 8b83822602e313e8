// Reading JSON that comes from outside (request bodies, animation files, stored sessions):
// parse_json() accepts only I-JSON (RFC 7493: no member name twice, bounded nesting), and a
// JsonReader walks the parsed value, reporting every problem as an InputIssue at its RFC 6901
// pointer instead of stopping at the first. Every reader of outside JSON uses these, so a
// problem reads the same wherever it is found.
#pragma once

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "mien/base/error.hpp"

namespace mien {

// Deeper nesting than this is refused: no document of ours nests past 6, and a bound keeps
// recursive walks (dump, destruction, our readers) far from the stack's end.
inline constexpr size_t kMaxJsonDepth = 64;

// One problem with an input document: where (an RFC 6901 pointer, "" for the whole document)
// and what, in words a person can act on.

// RFC 6901: "~" → "~0", "/" → "~1".
std::string json_pointer_token(std::string_view key);

// The issues from `first` on as one Error (ErrorCode::invalid_input): the first one's pointer
// and message, and how many more there are.
Error issues_error(const InputIssues& issues, size_t first = 0);

// Parses I-JSON text. On failure returns nullopt and adds one issue: malformed JSON (with its
// line, column and byte), a member name given twice (at that member's pointer), or nesting
// deeper than kMaxJsonDepth.
std::optional<nlohmann::json> parse_json(std::string_view text, InputIssues& issues);

// A JSON file of the project's own data (core/data/): the error names the file and the reason.
Result<nlohmann::json> read_json_file(const std::filesystem::path& file);

// A view of one value of a parsed document and where it is. Reads check type and range; a
// failed read records an issue and returns nullopt (or false), so callers read on and every
// problem of a document is reported at once.
class JsonReader {
 public:
  JsonReader(const nlohmann::json& value, InputIssues& issues, std::string pointer = "");

  const nlohmann::json& value() const { return *value_; }
  const std::string& pointer() const { return pointer_; }
  InputIssues& issues() const { return *issues_; }
  void issue(std::string message) const;  // at this value

  // Objects. object() records "must be an object <shape>" for anything else.
  bool object(std::string_view shape) const;
  // Records "unknown field 'x'" for every member not named.
  void only(std::initializer_list<std::string_view> names) const;
  bool has(std::string_view name) const;               // false for non-objects
  JsonReader operator[](std::string_view name) const;  // a member that has() found
  // Each member in document order, as (name, reader).
  std::vector<std::pair<std::string, JsonReader>> members() const;

  // Arrays. array() records "must be an array <shape>" for anything else, and "has N items,
  // more than the M allowed" past max_items.
  bool array(std::string_view shape, size_t max_items) const;
  size_t size() const { return value_->size(); }
  JsonReader operator[](size_t index) const;

  // Scalars.
  std::optional<double> number(double min, double max) const;  // finite, in min..max
  std::optional<int64_t> whole_number(int64_t min, int64_t max) const;
  std::optional<std::string> string(size_t max_length) const;  // at most max_length bytes
  std::optional<bool> boolean() const;
  std::optional<glm::vec3> vec3(double min, double max) const;  // [x, y, z], each in min..max

  // A member that may be absent: nullopt without an issue when it is.
  std::optional<double> optional_number(std::string_view name, double min, double max) const;
  std::optional<std::string> optional_string(std::string_view name, size_t max_length) const;
  // A member that must be present: "is required" when it is not.
  std::optional<double> required_number(std::string_view name, double min, double max) const;
  std::optional<std::string> required_string(std::string_view name, size_t max_length) const;

 private:
  const nlohmann::json* value_;
  InputIssues* issues_;
  std::string pointer_;
};

}  // namespace mien
