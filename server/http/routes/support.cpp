#include "http/routes/support.hpp"

#include <charconv>
#include <cmath>

#include "mien/model/parameters.hpp"

namespace mien::http::routes {
namespace {

// A revision no session has: what an If-Match that names no current ETag is compared as.
constexpr int64_t kNoRevision = -1;
// X-Mien-Gesture: a client's name for one drag or similar run of changes.
constexpr size_t kMaxGestureLength = 64;

std::string trim(std::string_view s) {
  const size_t first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return "";
  return std::string(s.substr(first, s.find_last_not_of(" \t") - first + 1));
}

// The revision of a strong ETag of this API ("r12"); a weak one (W/"r12") never matches.
std::optional<int64_t> revision_of_etag(const std::string& t) {
  if (t.size() < 4 || t.front() != '"' || t.back() != '"' || t[1] != 'r') return std::nullopt;
  int64_t revision = 0;
  const auto r = std::from_chars(t.data() + 2, t.data() + t.size() - 1, revision);
  if (r.ec != std::errc() || r.ptr != t.data() + t.size() - 1) return std::nullopt;
  return revision;
}

// What a change touched, for the events: the path segment after the session id.
std::string changed_part(const Request& request) {
  const std::string marker = "/sessions/" + request.path_parameters.at("id") + "/";
  const size_t at = request.path.find(marker);
  if (at == std::string::npos) return "state";
  const std::string rest = request.path.substr(at + marker.size());
  return rest.substr(0, rest.find('/'));
}

}  // namespace

Error database_unreachable() {
  return Error{.message = "the database cannot be reached; try again shortly",
               .code = ErrorCode::unavailable,
               .retry_after_seconds = 2};
}

std::optional<Response> not_modified(const Request& request, const std::string& etag) {
  const auto none_match = request.header("if-none-match");
  if (!none_match || *none_match != etag) return std::nullopt;
  Response r;
  r.status = 304;
  r.content_type = "";
  r.headers["ETag"] = etag;
  return r;
}

std::optional<Response> read_body(const Request& request, json& body, bool empty_allowed) {
  if (request.body.empty()) {
    if (empty_allowed) {
      body = json::object();
      return std::nullopt;
    }
    return problem(Error{.code = ErrorCode::malformed_input, .issues = {{"", "the request needs a JSON body"}}});
  }
  InputIssues issues;
  auto parsed = parse_json(request.body, issues);
  if (!parsed) return problem(Error{.code = ErrorCode::malformed_input, .issues = issues});
  body = std::move(*parsed);
  return std::nullopt;
}

std::optional<double> query_number(const Request& request, const std::string& name, double min, double max,
                                   InputIssues& issues) {
  const auto text = request.query_value(name);
  if (!text) return std::nullopt;
  double value = 0;
  const auto r = std::from_chars(text->data(), text->data() + text->size(), value);
  if (r.ec != std::errc() || r.ptr != text->data() + text->size() || !std::isfinite(value)) {
    issues.push_back({"/" + name, "'" + text->substr(0, 64) + "' is not a number"});
    return std::nullopt;
  }
  if (value < min || value > max) {
    issues.push_back({"/" + name, "value " + format_number(value) + " is outside its range " + format_number(min) +
                                      ".." + format_number(max)});
    return std::nullopt;
  }
  return value;
}

std::optional<std::string> query_choice(const Request& request, const std::string& name,
                                        std::initializer_list<std::string_view> allowed, InputIssues& issues) {
  const auto text = request.query_value(name);
  if (!text) return std::nullopt;
  std::string list;
  for (std::string_view a : allowed) {
    if (*text == a) return *text;
    list += (list.empty() ? "" : ", ") + std::string(a);
  }
  issues.push_back({"/" + name, "must be one of " + list});
  return std::nullopt;
}

std::optional<std::string> bearer_token(const Request& request) {
  const auto header = request.header("authorization");
  if (!header || header->rfind("Bearer ", 0) != 0) return std::nullopt;
  return header->substr(7);
}

std::optional<Response> check_api_key(const ApiContext& context, const Request& request, const std::string& doing) {
  if (context.api_key.empty()) return std::nullopt;
  const auto key = request.header("x-api-key");
  if ((key && *key == context.api_key) || bearer_token(request) == context.api_key) return std::nullopt;
  return problem(Error{doing + " needs the server's API key (X-API-Key)", ErrorCode::unauthenticated});
}

std::optional<Response> SessionAccess::authorise(const Request& request) const {
  const std::string& id = request.path_parameters.at("id");
  switch (context_.sessions->check(id, bearer_token(request))) {
    case sessions::Access::granted:
      return std::nullopt;
    case sessions::Access::no_session:
      return problem(Error{"no session " + id, ErrorCode::not_found});
    case sessions::Access::missing_token:
      return problem(Error{"this session needs 'Authorization: Bearer <token>'", ErrorCode::unauthenticated});
    case sessions::Access::wrong_token:
      break;
    case sessions::Access::unavailable:
      return problem(database_unreachable());
  }
  return problem(Error{"the token does not open this session", ErrorCode::forbidden});
}

SessionRead SessionAccess::read(const Request& request) const {
  if (auto denied = authorise(request)) return {std::nullopt, *denied};
  auto s = context_.sessions->get(request.path_parameters.at("id"));
  if (!s) return {std::nullopt, problem(Error{"no session " + request.path_parameters.at("id"), ErrorCode::not_found})};
  return {std::move(s), {}};
}

Response SessionAccess::with_etag(json body, const Session& s) const {
  body["revision"] = s.revision;
  Response r = Response::json(200, body);
  r.headers["ETag"] = etag_of(s.revision);
  return r;
}

Response SessionAccess::reply(const Request& request, const std::function<json(const Session&)>& reply) const {
  const auto s = read(request);
  if (!s.ok()) return s.problem;
  return with_etag(reply(*s), *s);
}

std::optional<int64_t> SessionAccess::if_match(const Request& request) const {
  const auto header = request.header("if-match");
  if (!header || trim(*header) == "*") return std::nullopt;
  const auto current = context_.sessions->get(request.path_parameters.at("id"));
  if (!current) return kNoRevision;
  size_t start = 0;
  while (start <= header->size()) {
    const size_t comma = std::min(header->find(',', start), header->size());
    if (revision_of_etag(trim(std::string_view(*header).substr(start, comma - start))) == current->revision)
      return current->revision;
    start = comma + 1;
  }
  return kNoRevision;
}

Response SessionAccess::change(const Request& request, const Change& change,
                               const std::function<json(const Session&)>& reply, const Creation* creation) const {
  if (auto denied = authorise(request)) return *denied;
  const std::optional<int64_t> revision = if_match(request);
  const std::string gesture = request.header("x-mien-gesture").value_or("");
  if (gesture.size() > kMaxGestureLength)
    return problem(issues_error(
        {{"/headers/X-Mien-Gesture", "must be at most " + std::to_string(kMaxGestureLength) + " characters"}}));
  InputIssues issues;
  const std::string& id = request.path_parameters.at("id");
  auto result = context_.sessions->mutate(
      id, revision,
      [&](Session& s) {
        change(s, issues);
        return issues.empty();
      },
      changed_part(request), gesture);
  if (!result.ok()) {
    Error error = result.error();
    if (error.code == ErrorCode::invalid_input && !issues.empty()) error = issues_error(issues);
    return problem(error);
  }
  json body = reply(*result);
  body["revision"] = result->revision;
  const bool created = creation && creation->created;
  Response r = Response::json(created ? 201 : 200, body);
  r.headers["ETag"] = etag_of(result->revision);
  if (created) r.headers["Location"] = creation->location;
  return r;
}

}  // namespace mien::http::routes
