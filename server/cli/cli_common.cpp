#include "cli/cli_common.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace mien::cli {

Result<LoadedModel> load_default_model() {
  auto model = FaceModel::load(default_face_path());
  if (!model.ok()) return model.error();
  auto expressions = ExpressionLibrary::load(default_expressions_path(), **model);
  if (!expressions.ok()) return expressions.error();
  return LoadedModel{std::move(model).value(), std::move(expressions).value()};
}

Result<double> parse_number(std::string_view text, std::string_view what) {
  double value = 0;
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  while (begin < end && *begin == ' ') ++begin;
  if (begin < end && *begin == '+') ++begin;
  const auto result = std::from_chars(begin, end, value);
  if (result.ec != std::errc() || result.ptr != end || !std::isfinite(value))
    return Error{std::string(what) + ": '" + std::string(text) + "' is not a number"};
  return value;
}

Result<NamedValues> parse_assignments(std::string_view text, std::string_view what) {
  NamedValues values;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    const std::string_view item = text.substr(start, comma - start);
    const size_t equals = item.find('=');
    if (equals == std::string_view::npos || equals == 0)
      return Error{std::string(what) + ": expected NAME=VALUE, got '" + std::string(item) + "'"};
    auto value = parse_number(item.substr(equals + 1), std::string(what) + " " + std::string(item.substr(0, equals)));
    if (!value.ok()) return value.error();
    values.emplace_back(std::string(item.substr(0, equals)), *value);
    start = comma + 1;
  }
  return values;
}

Result<glm::vec3> parse_vec3(std::string_view text, std::string_view what) {
  glm::vec3 v(0.0f);
  size_t start = 0;
  for (int i = 0; i < 3; ++i) {
    const size_t comma = i < 2 ? text.find(',', start) : text.size();
    if (comma == std::string_view::npos) return Error{std::string(what) + ": expected three numbers x,y,z"};
    auto value = parse_number(text.substr(start, comma - start), what);
    if (!value.ok())
      return Error{std::string(what) + ": expected three numbers x,y,z, got '" + std::string(text) + "'"};
    v[i] = float(*value);
    start = comma + 1;
  }
  if (text.find(',', text.rfind(',') + 1) != std::string_view::npos || std::count(text.begin(), text.end(), ',') != 2)
    return Error{std::string(what) + ": expected three numbers x,y,z, got '" + std::string(text) + "'"};
  return v;
}

int fail(const std::string& message, int code) {
  std::fprintf(stderr, "mien: %s\n", message.c_str());
  return code;
}

}  // namespace mien::cli
