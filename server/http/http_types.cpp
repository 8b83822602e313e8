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
      return problem(
          Error{request.method + " " + route->pattern + " takes a JSON body (Content-Type: application/json)",
                ErrorCode::unsupported_media});
    return route->handler(request);
  }
  if (!allowed.empty()) {
    std::string allow;
    for (const auto& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
    Response response =
        problem(Error{request.method + " is not allowed on " + request.path + " (allowed: " + allow + ")",
                      ErrorCode::method_not_allowed});
    response.headers["Allow"] = allow;
    return response;
  }
  return problem(Error{"no route for " + request.path, ErrorCode::not_found});
}

std::vector<std::pair<std::string, std::string>> Router::routes() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const Route& r : routes_) out.emplace_back(r.method, r.pattern);
  return out;
}

}  // namespace mien::http
