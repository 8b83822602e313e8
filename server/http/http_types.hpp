// The server's own request and response types. Handlers are plain functions of these; httplib
// stays inside http_server.cpp (docs/architecture.md, style; as llama.cpp's server does it).
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace mien::http {

// One part of a multipart/form-data body (RFC 7578).
struct FormPart {
  std::string name;
  std::string filename;      // "" for a plain field
  std::string content_type;  // "" when the part does not say
  std::string content;
};

struct Request {
  std::string method;
  std::string path;
  std::string route;  // the pattern the router matched ("" before routing, or for none)
  std::map<std::string, std::string> path_parameters;  // {id} and friends from the route
  std::multimap<std::string, std::string> query;
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;                            // empty for a multipart/form-data body: its parts are in `parts`
  std::vector<FormPart> parts;                 // a multipart/form-data body's, in no particular order

  std::optional<std::string> header(const std::string& lower_case_name) const;
  std::optional<std::string> query_value(const std::string& name) const;
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::map<std::string, std::string> headers;
  std::string body;
  // A streamed body (server-sent events): called once; it writes chunks until it returns, or
  // until `write` returns false because the client went away.
  std::function<void(const std::function<bool(const std::string&)>& write)> stream;

  static Response json(int status, const nlohmann::json& body);
};

using Handler = std::function<Response(const Request&)>;

// Routes like "/api/v1/sessions/{id}/parameters"; a {name} segment matches one path segment.
class Router {
 public:
  // `max_body_bytes` 0: the server's limit (ServerLimits::max_body_bytes). A route that does not
  // `take_form` answers a multipart/form-data body with 415.
  void add(const std::string& method, const std::string& pattern, Handler handler, size_t max_body_bytes = 0,
           bool takes_form = false);
  // The largest body the route for method and path takes (0: the server's limit, or no route).
  size_t body_limit(const std::string& method, const std::string& path) const;
  size_t largest_body_limit() const;  // of every route
  // The handler for method and path, or a 404/405 problem response.
  Response dispatch(Request& request) const;
  // "GET /api/v1/health", … in registration order (the OpenAPI test compares against these).
  std::vector<std::pair<std::string, std::string>> routes() const;

 private:
  struct Route {
    std::string method;
    std::string pattern;
    std::vector<std::string> segments;
    Handler handler;
    size_t max_body_bytes = 0;
    bool takes_form = false;
  };
  // The route for method and path (its {name} values into `parameters`); nullptr with
  // `path_matched` telling whether another method has the path.
  const Route* find(const std::string& method, const std::string& path, std::map<std::string, std::string>& parameters,
                    std::vector<std::string>& allowed) const;
  std::vector<Route> routes_;
};

}  // namespace mien::http
