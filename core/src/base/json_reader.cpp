#include "mien/base/json_reader.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>

#include "mien/base/numbers.hpp"

namespace mien {

using nlohmann::json;

std::string json_pointer_token(std::string_view key) {
  std::string out;
  out.reserve(key.size());
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

Error issues_error(const InputIssues& issues, size_t first) {
  if (first >= issues.size()) return Error{"invalid input", ErrorCode::invalid_input};
  const InputIssue& i = issues[first];
  std::string message = (i.pointer.empty() ? "/" : i.pointer) + ": " + i.message;
  if (issues.size() - first > 1) message += " (and " + std::to_string(issues.size() - first - 1) + " more)";
  return Error{message, ErrorCode::invalid_input, InputIssues(issues.begin() + std::ptrdiff_t(first), issues.end())};
}

namespace {

// Thrown from the parser callback to stop at the first I-JSON violation.
struct Refused {};

// Follows the parser through the document to know where it is: a frame per open container.
class DocumentWalk {
 public:
  explicit DocumentWalk(InputIssues& issues) : issues_(issues) {}

  bool operator()(int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        enter_child();
        if (frames_.size() >= kMaxJsonDepth) {
          issues_.push_back({pointer(), "nests deeper than the " + std::to_string(kMaxJsonDepth) + " levels allowed"});
          throw Refused{};
        }
        frames_.push_back({event == json::parse_event_t::array_start, 0, {}, {}});
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        frames_.pop_back();
        break;
      case json::parse_event_t::key: {
        Frame& object = frames_.back();
        object.child = json_pointer_token(parsed.get<std::string>());
        if (!object.names.insert(parsed.get<std::string>()).second) {
          issues_.push_back({pointer(), "the member name '" + parsed.get<std::string>() +
                                            "' appears twice in one object (I-JSON, RFC 7493, forbids it)"});
          throw Refused{};
        }
        break;
      }
      case json::parse_event_t::value:
        enter_child();
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool array = false;
    size_t items = 0;             // arrays: children started so far
    std::string child;            // the current child's pointer token
    std::set<std::string> names;  // objects: member names seen
  };

  // A value or container starts: in an array, it is the next item.
  void enter_child() {
    if (!frames_.empty() && frames_.back().array) frames_.back().child = std::to_string(frames_.back().items++);
  }

  std::string pointer() const {
    std::string out;
    for (const Frame& f : frames_) out += "/" + f.child;
    return out;
  }

  InputIssues& issues_;
  std::vector<Frame> frames_;
};

std::string position_of(std::string_view text, size_t byte) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column) + " (byte " + std::to_string(byte) + ")";
}

// Whole bounds in full ("0..1000000", not "0..1e+06"): they are what a person types.
std::string bound_text(double bound) {
  if (bound == std::floor(bound) && std::fabs(bound) < 1e15) return std::to_string(int64_t(bound));
  return format_number(bound);
}

std::string range_text(double min, double max) {
  return bound_text(min) + ".." + bound_text(max);
}

}  // namespace

std::optional<json> parse_json(std::string_view text, InputIssues& issues) {
  try {
    return json::parse(text, DocumentWalk(issues));
  } catch (const Refused&) {
  } catch (const json::parse_error& e) {
    issues.push_back({"", "malformed JSON at " + position_of(text, e.byte)});
  } catch (const json::exception& e) {
    // e.g. a number too large for a double ("1e999"), which nlohmann reports as out_of_range.
    std::string what = e.what();
    if (const size_t bracket = what.find("] "); bracket != std::string::npos) what = what.substr(bracket + 2);
    issues.push_back({"", "malformed JSON: " + what});
  }
  return std::nullopt;
}

JsonReader::JsonReader(const json& value, InputIssues& issues, std::string pointer)
    : value_(&value), issues_(&issues), pointer_(std::move(pointer)) {}

void JsonReader::issue(std::string message) const {
  issues_->push_back({pointer_, std::move(message)});
}

bool JsonReader::object(std::string_view shape) const {
  if (value_->is_object()) return true;
  issue("must be an object" + (shape.empty() ? std::string() : " " + std::string(shape)));
  return false;
}

void JsonReader::only(std::initializer_list<std::string_view> names) const {
  if (!value_->is_object()) return;
  for (const auto& [key, member] : value_->items()) {
    bool known = false;
    for (std::string_view n : names) known |= key == n;
    if (!known) issues_->push_back({pointer_ + "/" + json_pointer_token(key), "unknown field '" + key + "'"});
  }
}

bool JsonReader::has(std::string_view name) const {
  return value_->is_object() && value_->contains(name);
}

JsonReader JsonReader::operator[](std::string_view name) const {
  return JsonReader(value_->at(std::string(name)), *issues_, pointer_ + "/" + json_pointer_token(name));
}

std::vector<std::pair<std::string, JsonReader>> JsonReader::members() const {
  std::vector<std::pair<std::string, JsonReader>> out;
  if (!value_->is_object()) return out;
  for (const auto& [key, member] : value_->items())
    out.emplace_back(key, JsonReader(member, *issues_, pointer_ + "/" + json_pointer_token(key)));
  return out;
}

bool JsonReader::array(std::string_view shape, size_t max_items) const {
  if (!value_->is_array()) {
    issue("must be an array" + (shape.empty() ? std::string() : " " + std::string(shape)));
    return false;
  }
  if (value_->size() > max_items) {
    issue("has " + std::to_string(value_->size()) + " items, more than the " + std::to_string(max_items) + " allowed");
    return false;
  }
  return true;
}

JsonReader JsonReader::operator[](size_t index) const {
  return JsonReader(value_->at(index), *issues_, pointer_ + "/" + std::to_string(index));
}

std::optional<double> JsonReader::number(double min, double max) const {
  if (!value_->is_number()) {
    issue("must be a number in " + range_text(min, max));
    return std::nullopt;
  }
  const double v = value_->get<double>();
  if (!std::isfinite(v) || v < min || v > max) {
    issue("value " + format_number(v) + " is outside its range " + range_text(min, max));
    return std::nullopt;
  }
  return v;
}

std::optional<int64_t> JsonReader::whole_number(int64_t min, int64_t max) const {
  const std::string range = std::to_string(min) + ".." + std::to_string(max);
  if (!value_->is_number_integer()) {
    // 12.0 is a whole number too.
    if (value_->is_number_float()) {
      const double v = value_->get<double>();
      if (std::isfinite(v) && v == std::floor(v) && v >= double(min) && v <= double(max)) return int64_t(v);
    }
    issue("must be a whole number in " + range);
    return std::nullopt;
  }
  // Unsigned values past int64's range are too large for any bound.
  const bool fits = value_->is_number_unsigned() ? value_->get<uint64_t>() <= uint64_t(std::max<int64_t>(max, 0)) &&
                                                       int64_t(value_->get<uint64_t>()) >= min
                                                 : value_->get<int64_t>() >= min && value_->get<int64_t>() <= max;
  if (!fits) {
    issue("value " + value_->dump() + " is outside its range " + range);
    return std::nullopt;
  }
  return value_->get<int64_t>();
}

std::optional<std::string> JsonReader::string(size_t max_length) const {
  if (!value_->is_string()) {
    issue("must be a string");
    return std::nullopt;
  }
  const std::string& s = value_->get_ref<const std::string&>();
  if (s.size() > max_length) {
    issue("is " + std::to_string(s.size()) + " bytes long, more than the " + std::to_string(max_length) + " allowed");
    return std::nullopt;
  }
  return s;
}

std::optional<bool> JsonReader::boolean() const {
  if (!value_->is_boolean()) {
    issue("must be true or false");
    return std::nullopt;
  }
  return value_->get<bool>();
}

std::optional<glm::vec3> JsonReader::vec3(double min, double max) const {
  if (!value_->is_array() || value_->size() != 3) {
    issue("must be an array of three numbers in " + range_text(min, max));
    return std::nullopt;
  }
  glm::vec3 out(0.0f);
  bool ok = true;
  for (size_t i = 0; i < 3; ++i) {
    const auto c = (*this)[i].number(min, max);
    ok &= c.has_value();
    if (c) out[int(i)] = float(*c);
  }
  return ok ? std::optional<glm::vec3>(out) : std::nullopt;
}

std::optional<double> JsonReader::optional_number(std::string_view name, double min, double max) const {
  return has(name) ? (*this)[name].number(min, max) : std::nullopt;
}

std::optional<std::string> JsonReader::optional_string(std::string_view name, size_t max_length) const {
  return has(name) ? (*this)[name].string(max_length) : std::nullopt;
}

std::optional<double> JsonReader::required_number(std::string_view name, double min, double max) const {
  if (!has(name)) {
    issues_->push_back({pointer_ + "/" + json_pointer_token(name), "is required"});
    return std::nullopt;
  }
  return (*this)[name].number(min, max);
}

std::optional<std::string> JsonReader::required_string(std::string_view name, size_t max_length) const {
  if (!has(name)) {
    issues_->push_back({pointer_ + "/" + json_pointer_token(name), "is required"});
    return std::nullopt;
  }
  return (*this)[name].string(max_length);
}

Result<nlohmann::json> read_json_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return Error{file.string() + ": cannot open the file"};
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return Error{file.string() + ": " + e.what()};
  }
}

}  // namespace mien
