#include "http/problem.hpp"

#include <algorithm>
#include <cstring>

#include <nlohmann/json.hpp>

#include "mien/base/json_reader.hpp"

namespace mien::http {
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

namespace {

Response problem_body(int status, const std::string& detail, const InputIssues& errors) {
  nlohmann::json body = {{"type", "about:blank"},
                         {"title", status_title(status)},
                         {"status", status},
                         {"detail", without_server_paths(detail)}};
  if (!errors.empty()) {
    body["errors"] = nlohmann::json::array();
    for (const InputIssue& e : errors)
      body["errors"].push_back({{"pointer", e.pointer}, {"message", without_server_paths(e.message)}});
  }
  Response response = Response::json(status, body);
  response.content_type = "application/problem+json";
  return response;
}

}  // namespace

std::string etag_of(int64_t revision) {
  return "\"r" + std::to_string(revision) + "\"";
}

int status_of(ErrorCode code) {
  switch (code) {
    case ErrorCode::failed:
      return 500;
    case ErrorCode::invalid_input:
      return 422;
    case ErrorCode::malformed_input:
      return 400;
    case ErrorCode::not_found:
      return 404;
    case ErrorCode::stale_revision:
    case ErrorCode::lost_race:  // (a store's retry loop answers a race it lost for good as stale)
      return 412;
    case ErrorCode::nothing_to_do:
    case ErrorCode::conflict:
      return 409;
    case ErrorCode::busy:
    case ErrorCode::unavailable:
      return 503;
    case ErrorCode::unauthenticated:
      return 401;
    case ErrorCode::forbidden:
      return 403;
    case ErrorCode::unsupported_media:
      return 415;
    case ErrorCode::too_large:
      return 413;
    case ErrorCode::headers_too_large:
      return 431;
    case ErrorCode::method_not_allowed:
      return 405;
    case ErrorCode::insufficient_storage:
      return 507;
  }
  return 500;
}

Response problem(const Error& error) {
  const int status = status_of(error.code);
  std::string detail = error.message;
  if (detail.empty()) detail = error.issues.empty() ? status_title(status) : issues_error(error.issues).message;
  Response response = problem_body(status, detail, error.issues);
  if (status == 412 && error.current_revision) response.headers["ETag"] = etag_of(*error.current_revision);
  if (status == 503) response.headers["Retry-After"] = std::to_string(std::max(1, error.retry_after_seconds));
  if (status == 401) response.headers["WWW-Authenticate"] = "Bearer";
  return response;
}

Response transport_problem(int status, const std::string& detail) {
  return problem_body(status, detail, {});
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
    case 426:
      return "Upgrade Required";
    case 429:
      return "Too Many Requests";
    case 431:
      return "Request Header Fields Too Large";
    case 500:
      return "Internal Server Error";
    case 507:
      return "Insufficient Storage";
    case 503:
      return "Service Unavailable";
    default:
      return status >= 500 ? "Server Error" : "Client Error";
  }
}

}  // namespace mien::http
