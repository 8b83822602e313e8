// What the route files share: reading bodies and query strings, ETags, and access to a
// session (authorisation, reads, and changes with If-Match and undo steps).
#pragma once

#include <functional>
#include <optional>
#include <string>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "http/api.hpp"
#include "http/problem.hpp"
#include "sessions/session.hpp"

namespace mien::http::routes {

using nlohmann::json;
using sessions::Session;

inline const std::string kV1 = "/api/v1";
inline const std::string kSessionPath = "/api/v1/sessions/{id}";

// Error statuses that routes share.
inline const std::vector<int> kSessionReadErrors = {401, 403, 404};
inline const std::vector<int> kSessionChangeErrors = {400, 401, 403, 404, 412, 413, 422};

// 304 Not Modified with `etag` when If-None-Match names it; nullopt otherwise.
std::optional<Response> not_modified(const Request& request, const std::string& etag);

// The body as I-JSON: an empty body is {} when allowed; anything else that is not I-JSON is
// a 400 problem with the pointer and reason.
std::optional<Response> read_body(const Request& request, json& body, bool empty_allowed);

// A number from the query string (nullopt when absent); a bad one is an issue at "/name".
std::optional<double> query_number(const Request& request, const std::string& name, double min, double max,
                                   InputIssues& issues);
// A query value that must be one of `allowed` (nullopt when absent).
std::optional<std::string> query_choice(const Request& request, const std::string& name,
                                        std::initializer_list<std::string_view> allowed, InputIssues& issues);

// The token of an `Authorization: Bearer <token>` header (nullopt without one).
std::optional<std::string> bearer_token(const Request& request);
// What a route answers when the database does not: 503, try again in a moment.
Error database_unreachable();
// Nullopt when the server has no API key or the request carries it (X-API-Key or as its bearer
// token); otherwise the 401 that says `doing` needs it.
std::optional<Response> check_api_key(const ApiContext& context, const Request& request, const std::string& doing);

// A session read, or the problem response that stopped it.
struct SessionRead {
  std::optional<Session> session;
  Response problem;
  bool ok() const { return session.has_value(); }
  const Session& operator*() const { return *session; }
  const Session* operator->() const { return &*session; }
};

// What a change made, when it made a resource: 201 with its Location instead of 200.
struct Creation {
  bool created = false;
  std::string location;
};

// The helpers of every route under /sessions/{id}.
class SessionAccess {
 public:
  explicit SessionAccess(ApiContext& context) : context_(context) {}

  // The built-in head: the parameters (names, ranges) every model shares.
  const FaceModel& model() const { return *context_.model; }
  // The face the session animates: its geometry, textures and rig.
  std::shared_ptr<const FaceModel> face(const Session& session) const { return context_.models->face(session.model); }
  ApiContext& context() const { return context_; }

  // The bearer token's verdict for the path's session: nullopt when the request may proceed.
  std::optional<Response> authorise(const Request& request) const;
  SessionRead read(const Request& request) const;
  // `body` with the session's revision, and its ETag.
  Response with_etag(json body, const Session& session) const;
  // A read of the path's session answered with `reply(session)` and its ETag.
  Response reply(const Request& request, const std::function<json(const Session&)>& reply) const;

  // The revision an If-Match names, for the service's compare: nullopt without If-Match (or
  // with "*"); the current revision when the header lists its strong ETag; otherwise a revision
  // no session has, so the change fails as stale (RFC 9110 §13.1.1: 412).
  std::optional<int64_t> if_match(const Request& request) const;

  // Runs a change on a copy of the session: issues it reports make a 422 and leave the
  // session as it was; otherwise the copy is stored (a new revision and undo step) and
  // `reply` makes the body. A stale If-Match is 412 with the current ETag.
  using Change = std::function<void(Session&, InputIssues&)>;
  Response change(const Request& request, const Change& change, const std::function<json(const Session&)>& reply,
                  const Creation* creation = nullptr) const;

 private:
  ApiContext& context_;
};

}  // namespace mien::http::routes

namespace mien::http::routes {

// Appends the vectors' coordinates (x, y, z each) to a float buffer: vertex buffers as sent.
inline void append_floats(std::vector<float>& out, const std::vector<glm::vec3>& v) {
  static_assert(sizeof(glm::vec3) == 3 * sizeof(float));
  const float* first = v.empty() ? nullptr : &v.front().x;
  out.insert(out.end(), first, first + 3 * v.size());
}

// JSON Schemas of query values, for the route table.
inline json number_schema(double min, double max) {
  return {{"type", "number"}, {"minimum", min}, {"maximum", max}};
}
inline json integer_schema(double min, double max) {
  return {{"type", "integer"}, {"minimum", min}, {"maximum", max}};
}
inline json enum_schema(std::initializer_list<const char*> values) {
  json list = json::array();
  for (const char* v : values) list.push_back(v);
  return {{"type", "string"}, {"enum", list}};
}

}  // namespace mien::http::routes
