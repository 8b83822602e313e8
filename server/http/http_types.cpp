#include <algorithm>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "http/http_types.hpp"
#include "http/problem.hpp"

namespace mien::http {

std::optional<std::string> Request::header(const std::string& lower_case_name) const {
  const auto found = headers.find(lower_case_name);
  return found == headers.end() ? std::nullopt : std::optional<std::string>(found->second);
}

std::optional<std::string> Request::query_value(const std::string& name) const {
  const auto found = query.find(name);
  return found == query.end() ? std::nullopt : std::optional<std::string>(found->second);
}

Response Response::json(int status, const nlohmann::json& body) {
  Response response;
  response.status = status;
  // Messages quote what the client sent (a path segment, a query value), which need not be
  // UTF-8: such bytes become U+FFFD instead of failing the answer.
  response.body = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return response;
}

namespace {
std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> segments;
  std::stringstream in(path);
  std::string segment;
  while (std::getline(in, segment, '/'))
    if (!segment.empty()) segments.push_back(segment);
  return segments;
}
}  // namespace

void Router::add(const std::string& method, const std::string& pattern, Handler handler, size_t max_body_bytes,
                 bool takes_form) {
  routes_.push_back({method, pattern, split_path(pattern), std::move(handler), max_body_bytes, takes_form});
}

size_t Router::largest_body_limit() const {
  size_t largest = 0;
  for (const Route& r : routes_) largest = std::max(largest, r.max_body_bytes);
  return largest;
}

const Router::Route* Router::find(const std::string& method, const std::string& path,
                                  std::map<std::string, std::string>& parameters,
                                  std::vector<std::string>& allowed) const {
  const std::vector<std::string> segments = split_path(path);
  for (const Route& route : routes_) {
    if (route.segments.size() != segments.size()) continue;
    parameters.clear();
    bool match = true;
    for (size_t i = 0; i < segments.size() && match; ++i) {
      const std::string& want = route.segments[i];
      if (want.size() > 2 && want.front() == '{' && want.back() == '}')
        parameters[want.substr(1, want.size() - 2)] = segments[i];
      else
        match = want == segments[i];
    }
    if (!match) continue;
    allowed.push_back(route.method);
    if (route.method == method || (method == "HEAD" && route.method == "GET")) return &route;
  }
  return nullptr;
}

size_t Router::body_limit(const std::string& method, const std::string& path) const {
  std::map<std::string, std::string> parameters;
  std::vector<std::string> allowed;
  const Route* route = find(method, path, parameters, allowed);
  return route ? route->max_body_bytes : 0;
}

Response Router::dispatch(Request& request) const {
  std::map<std::string, std::string> parameters;
  std::vector<std::string> allowed;
  if (const Route* route = find(request.method, request.path, parameters, allowed)) {
    request.path_parameters = std::move(parameters);
    request.route = route->pattern;
    const auto type = request.header("content-type");
    const bool has_body = route->method == "POST" || route->method == "PUT" || route->method == "PATCH";
    if (has_body && !route->takes_form && type && type->rfind("multipart/form-data", 0) == 0)
      return problem(415, status_title(415),
                     request.method + " " + route->pattern + " takes a JSON body (Content-Type: application/json)");
    return route->handler(request);
  }
  if (!allowed.empty()) {
    std::string allow;
    for (const auto& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
    Response response = problem(405, "Method Not Allowed",
                                request.method + " is not allowed on " + request.path + " (allowed: " + allow + ")");
    response.headers["Allow"] = allow;
    return response;
  }
  return not_found("no route for " + request.path);
}

std::vector<std::pair<std::string, std::string>> Router::routes() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const Route& r : routes_) out.emplace_back(r.method, r.pattern);
  return out;
}

namespace {

// Set once before the server answers anything (hide_server_paths), read by every problem after.
std::vector<std::string>& hidden_paths() {
  static std::vector<std::string> paths;
  return paths;
}

std::string without_server_paths(std::string text) {
  for (const std::string& path : hidden_paths())
    for (size_t at = text.find(path); at != std::string::npos; at = text.find(path, at + std::strlen(kHiddenPath)))
      text.replace(at, path.size(), kHiddenPath);
  return text;
}

}  // namespace

void hide_server_paths(const std::vector<std::filesystem::path>& paths) {
  std::vector<std::string> out;
  for (const auto& p : paths) {
    std::error_code ec;
    for (const auto& form : {std::filesystem::absolute(p, ec), std::filesystem::weakly_canonical(p, ec)}) {
      std::string text = form.string();
      while (text.size() > 1 && text.back() == '/') text.pop_back();
      if (text.size() > 1 && std::find(out.begin(), out.end(), text) == out.end()) out.push_back(text);
    }
  }
  // Longest first, so a folder inside another is replaced whole.
  std::sort(out.begin(), out.end(), [](const std::string& a, const std::string& b) { return a.size() > b.size(); });
  hidden_paths() = std::move(out);
}

Response problem(int status, const std::string& title, const std::string& detail, const InputIssues& errors) {
  nlohmann::json body = {
      {"type", "about:blank"}, {"title", title}, {"status", status}, {"detail", without_server_paths(detail)}};
  if (!errors.empty()) {
    body["errors"] = nlohmann::json::array();
    for (const InputIssue& e : errors)
      body["errors"].push_back({{"pointer", e.pointer}, {"message", without_server_paths(e.message)}});
  }
  Response response = Response::json(status, body);
  response.content_type = "application/problem+json";
  return response;
}

namespace {
std::string detail_of(const InputIssues& errors, const char* otherwise) {
  return errors.empty() ? std::string(otherwise) : issues_error(errors).message;
}
}  // namespace

Response validation_problem(const InputIssues& errors) {
  return problem(422, status_title(422), detail_of(errors, "the request is invalid"), errors);
}

Response malformed_body_problem(const InputIssues& errors) {
  return problem(400, status_title(400), detail_of(errors, "the body is not JSON"), errors);
}

Response not_found(const std::string& detail) {
  return problem(404, status_title(404), detail);
}

const char* status_title(int status) {
  switch (status) {
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 408:
      return "Request Timeout";
    case 409:
      return "Conflict";
    case 412:
      return "Precondition Failed";
    case 413:
      return "Content Too Large";
    case 414:
      return "URI Too Long";
    case 415:
      return "Unsupported Media Type";
    case 416:
      return "Range Not Satisfiable";
    case 422:
      return "Unprocessable Content";
    case 429:
      return "Too Many Requests";
    case 431:
      return "Request Header Fields Too Large";
    case 500:
      return "Internal Server Error";
    case 503:
      return "Service Unavailable";
    default:
      return status >= 500 ? "Server Error" : "Client Error";
  }
}

}  // namespace mien::http
