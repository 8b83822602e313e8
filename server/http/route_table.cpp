#include "http/route_table.hpp"

#include <map>
#include <set>

#include "http/problem.hpp"

namespace mien::http {

using nlohmann::json;

json schema_ref(const std::string& name) {
  return {{"$ref", "#/components/schemas/" + name}};
}

void install_routes(Router& router, const RouteList& routes) {
  for (const RouteSpec& route : routes)
    router.add(route.method, route.path, route.handler, route.max_body_bytes, !route.form_schema.empty());
}

namespace {

// Statuses the HTTP layer itself may answer on any route, before or around its handler: a
// request httplib cannot parse, a URI or headers past their limits, an unexpected failure.
const std::vector<int> kLayerErrors = {400, 414, 431, 500};

// operationId: the method and path as an identifier, e.g. patch_api_v1_sessions_id_parameters.
std::string operation_id(const RouteSpec& route) {
  std::string compact;
  for (char ch : route.method + route.path) {
    const char c = std::isalnum(static_cast<unsigned char>(ch)) ? char(std::tolower(ch)) : '_';
    if (!(c == '_' && (compact.empty() || compact.back() == '_'))) compact += c;
  }
  while (!compact.empty() && compact.back() == '_') compact.pop_back();
  return compact;
}

json answer_schema(const Answer& a) {
  if (!a.schema.empty()) return schema_ref(a.schema);
  if (a.content_type == "application/json") return json::object();  // any JSON (this document)
  if (a.content_type.rfind("text/", 0) == 0) return {{"type", "string"}};
  return {{"type", "string"}, {"contentMediaType", a.content_type}};
}

json responses_of(const RouteSpec& route) {
  json responses = json::object();
  for (const Answer& a : route.answers) {
    json& r = responses[std::to_string(a.status)];
    const std::string description = r.contains("description") ? r["description"].get<std::string>() + "; " : "";
    r["description"] = description + a.description;
    if (!a.content_type.empty()) r["content"][a.content_type] = {{"schema", answer_schema(a)}};
    if (a.status == 201)
      r["headers"]["Location"] = {{"description", "The new resource"}, {"schema", {{"type", "string"}}}};
    if (a.schema.find("Revised") != std::string::npos || route.conditional || route.access == Access::session_token)
      if (a.status == 200 || a.status == 201)
        r["headers"]["ETag"] = {{"description", "The session's revision (\"r<revision>\")"},
                                {"schema", {{"type", "string"}}}};
  }
  std::set<int> errors(route.errors.begin(), route.errors.end());
  errors.insert(kLayerErrors.begin(), kLayerErrors.end());
  // A form sent where JSON goes (Router::dispatch).
  if (route.form_schema.empty() && (route.method == "POST" || route.method == "PUT" || route.method == "PATCH"))
    errors.insert(415);
  for (int status : errors) {
    json r = {{"description", status_title(status)},
              {"content", {{"application/problem+json", {{"schema", schema_ref("Problem")}}}}}};
    if (status == 401) r["headers"]["WWW-Authenticate"] = {{"description", "Bearer"}, {"schema", {{"type", "string"}}}};
    if (status == 412)
      r["headers"]["ETag"] = {{"description", "The session's current revision"}, {"schema", {{"type", "string"}}}};
    if (status == 503)
      r["headers"]["Retry-After"] = {{"description", "Seconds to wait"}, {"schema", {{"type", "integer"}}}};
    responses[std::to_string(status)] = r;
  }
  return responses;
}

json parameters_of(const RouteSpec& route) {
  json parameters = json::array();
  for (size_t open = route.path.find('{'); open != std::string::npos; open = route.path.find('{', open + 1)) {
    const std::string name = route.path.substr(open + 1, route.path.find('}', open) - open - 1);
    parameters.push_back({{"name", name}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}});
  }
  for (const QueryParameter& q : route.query)
    parameters.push_back({{"name", q.name}, {"in", "query"}, {"description", q.description}, {"schema", q.schema}});
  if (route.conditional) {
    parameters.push_back({{"name", "If-Match"},
                          {"in", "header"},
                          {"description",
                           "The ETag (\"r<revision>\") the change is based on, or a list of them; 412 when none is "
                           "current. Compared strongly: a weak tag never matches"},
                          {"schema", {{"type", "string"}}}});
    parameters.push_back({{"name", "X-Mien-Gesture"},
                          {"in", "header"},
                          {"description", "Changes in a row with the same value (a slider drag) are one undo step"},
                          {"schema", {{"type", "string"}, {"maxLength", 64}}}});
  }
  for (const Answer& a : route.answers)
    if (a.status == 304)
      parameters.push_back({{"name", "If-None-Match"},
                            {"in", "header"},
                            {"description", "An ETag of this image: 304 when it is still current"},
                            {"schema", {{"type", "string"}}}});
  return parameters;
}

}  // namespace

json openapi_document(const RouteList& routes, const json& schemas) {
  json paths = json::object();
  for (const RouteSpec& route : routes) {
    json operation = {
        {"summary", route.summary}, {"operationId", operation_id(route)}, {"responses", responses_of(route)}};
    if (json parameters = parameters_of(route); !parameters.empty()) operation["parameters"] = parameters;
    if (!route.request_schema.empty())
      operation["requestBody"] = {{"required", route.body_required},
                                  {"content", {{"application/json", {{"schema", schema_ref(route.request_schema)}}}}}};
    for (const std::string& type : route.other_bodies) {
      operation["requestBody"]["required"] = true;
      operation["requestBody"]["content"][type] = {{"schema", type.rfind("text/", 0) == 0
                                                                  ? json{{"type", "string"}}
                                                                  : json{{"type", "string"}, {"format", "binary"}}}};
    }
    if (!route.form_schema.empty()) {
      operation["requestBody"]["required"] = true;
      operation["requestBody"]["content"]["multipart/form-data"] = {{"schema", schema_ref(route.form_schema)}};
    }
    switch (route.access) {
      case Access::open:
        operation["security"] = json::array();
        break;
      case Access::api_key:
        // Needed only when the server runs with --api-key; `{}` says it may be left out.
        operation["security"] = json::array({{{"apiKey", json::array()}}, json::object()});
        break;
      case Access::session_token:
      case Access::model_token:
        operation["security"] = json::array({{{"bearer", json::array()}}});
        break;
    }
    std::string method = route.method;
    for (char& ch : method) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    paths[route.path][method] = operation;
  }
  return json{{"openapi", "3.1.0"},
              {"info",
               {{"title", "Mien"},
                {"version", "0.1.0"},
                {"description", "Parametric facial animation service"},
                {"license", {{"name", "GPL-3.0-or-later"}, {"identifier", "GPL-3.0-or-later"}}}}},
              {"servers", json::array({{{"url", "/"}, {"description", "This server"}}})},
              {"paths", paths},
              {"components",
               {{"securitySchemes",
                 {{"bearer", {{"type", "http"}, {"scheme", "bearer"}, {"description", "A session's token"}}},
                  {"apiKey", {{"type", "apiKey"}, {"in", "header"}, {"name", "X-API-Key"}}}}},
                {"schemas", schemas}}}};
}

}  // namespace mien::http
