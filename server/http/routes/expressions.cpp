// The session's own expressions: named parameter sets saved beside the presets.
#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"

namespace mien::http::routes {
namespace {

bool valid_name(const std::string& name) {
  if (name.empty() || name.size() > sessions::kMaxExpressionNameLength) return false;
  for (char ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_') return false;
  return true;
}

Response put_expression(const SessionAccess& access, const Request& request) {
  json body;
  if (auto bad = read_body(request, body, true)) return *bad;
  const std::string& name = request.path_parameters.at("name");
  const ExpressionLibrary& presets = *access.context().expressions;
  Creation creation{false, kV1 + "/sessions/" + request.path_parameters.at("id") + "/expressions/" + name};
  return access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        creation.created = !s.expressions.contains(name);
        if (!valid_name(name))
          return issues.push_back({"", "an expression name is 1.." +
                                           std::to_string(sessions::kMaxExpressionNameLength) +
                                           " letters, digits, - or _"});
        if (presets.find(name)) return issues.push_back({"", "'" + name + "' is a preset; choose another name"});
        if (creation.created && s.expressions.size() >= sessions::kMaxSessionExpressions)
          return issues.push_back({"", "the session already has the " +
                                           std::to_string(sessions::kMaxSessionExpressions) + " expressions allowed"});
        const JsonReader r(body, issues);
        if (!r.object("{parameters?}")) return;
        r.only({"parameters"});
        const ParameterValues values =
            r.has("parameters") ? sessions::patch_parameters(access.model(), presets.neutral().values, r["parameters"])
                                : s.parameters;
        if (issues.empty()) s.expressions[name] = values;
      },
      [&](const Session& s) {
        return json{{"name", name},
                    {"parameters", sessions::parameters_to_json(access.model(), s.expressions.at(name))}};
      },
      &creation);
}

Response delete_expression(const SessionAccess& access, const Request& request) {
  const std::string& name = request.path_parameters.at("name");
  bool missing = false;
  Response r = access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        if (s.expressions.erase(name) == 0) {
          missing = true;
          issues.push_back({"", "no such expression"});
        }
      },
      [](const Session& s) {
        json names = json::array();
        for (const auto& [n, v] : s.expressions) names.push_back(n);
        return json{{"expressions", names}};
      });
  if (missing) return problem(Error{"no expression '" + name + "' in this session", ErrorCode::not_found});
  return r;
}

}  // namespace

void add_expression_routes(RouteList& routes, ApiContext& c) {
  auto access = std::make_shared<SessionAccess>(c);
  const std::string path = kSessionPath + "/expressions/{name}";
  routes.push_back({
      .method = "GET",
      .path = path,
      .summary = "One of the session's own expressions",
      .answers = {{200, "The expression's parameters", "SessionExpression"}},
      .errors = kSessionReadErrors,
      .access = Access::session_token,
      .handler =
          [access](const Request& r) {
            const auto s = access->read(r);
            if (!s.ok()) return s.problem;
            const std::string& name = r.path_parameters.at("name");
            const auto found = s->expressions.find(name);
            if (found == s->expressions.end())
              return problem(Error{"no expression '" + name + "' in this session", ErrorCode::not_found});
            return access->with_etag(
                {{"name", name}, {"parameters", sessions::parameters_to_json(access->model(), found->second)}}, *s);
          },
  });
  routes.push_back({
      .method = "PUT",
      .path = path,
      .summary = "Save an expression (default: the current parameters)",
      .request_schema = "SessionExpressionInput",
      .body_required = false,
      .answers = {{201, "Saved under a new name; Location names it", "SessionExpression"},
                  {200, "Replaced the expression of that name", "SessionExpression"}},
      .errors = kSessionChangeErrors,
      .access = Access::session_token,
      .conditional = true,
      .handler = [access](const Request& r) { return put_expression(*access, r); },
  });
  routes.push_back({
      .method = "DELETE",
      .path = path,
      .summary = "Delete one of the session's expressions",
      .answers = {{200, "The names of the expressions that are left", "SessionExpressionNames"}},
      .errors = {401, 403, 404, 412},
      .access = Access::session_token,
      .conditional = true,
      .handler = [access](const Request& r) { return delete_expression(*access, r); },
  });
}

}  // namespace mien::http::routes
