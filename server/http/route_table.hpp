// A route as the API declares it: method and path, the handler, and what the OpenAPI document
// says of it (its body, every answer with its status and schema, every error status). The
// router and the document are both built from one list of these, so they cannot disagree.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "http/http_types.hpp"

namespace mien::http {

// One successful answer: its status, what it is, and its body.
struct Answer {
  int status = 200;
  std::string description = {};
  std::string schema = {};                        // a component schema's name; "" for no JSON body
  std::string content_type = "application/json";  // "" for no body (204, 304)
};

// A query-string parameter, with the JSON Schema of its value.
struct QueryParameter {
  std::string name = {};
  nlohmann::json schema = {};
  std::string description = {};
};

enum class Access {
  open,           // anyone
  api_key,        // the server's API key, when it has one
  session_token,  // the session's bearer token (routes under /sessions/{id} and /jobs/{job})
  model_token,    // an uploaded model's bearer token (its changes)
};

struct RouteSpec {
  std::string method = {};
  std::string path = {};  // "/api/v1/sessions/{id}/parameters": {name} matches one segment
  std::string summary = {};
  std::string request_schema = {};  // the JSON body's component schema; "" for no body
  bool body_required = true;        // with request_schema: false when an empty body means {}
  std::string form_schema = {};     // a multipart/form-data body's component schema; "" for none
  // Media types the body may be besides JSON: text/* ones as a string (text/csv), others as bytes.
  std::vector<std::string> other_bodies = {};
  size_t max_body_bytes = 0;  // 0: the server's limit (ServerLimits::max_body_bytes)
  std::vector<Answer> answers = {};
  std::vector<int> errors = {};  // every error status the handler can answer (the HTTP layer's own are added)
  std::vector<QueryParameter> query = {};
  Access access = Access::open;
  bool conditional = false;  // a session change: takes If-Match and X-Mien-Gesture
  Handler handler = {};
};

using RouteList = std::vector<RouteSpec>;

// {"$ref": "#/components/schemas/<name>"}: a component schema by name.
nlohmann::json schema_ref(const std::string& name);

// Registers every route's handler with the router, in order.
void install_routes(Router& router, const RouteList& routes);

// The OpenAPI 3.1 document of the routes, with `schemas` as its components.
nlohmann::json openapi_document(const RouteList& routes, const nlohmann::json& schemas);

}  // namespace mien::http
