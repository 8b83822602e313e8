#include "http/api_routes.hpp"

#include <charconv>
#include <cmath>

#include "http/problem.hpp"
#include "mien/model_json.hpp"

namespace mien::http {
namespace {

using nlohmann::json;
using sessions::FieldProblem;
using sessions::Session;

std::string etag_of(int64_t revision) {
  return "\"r" + std::to_string(revision) + "\"";
}

std::optional<int64_t> revision_of_etag(const std::string& tag) {
  std::string t = tag;
  if (t.rfind("W/", 0) == 0) t = t.substr(2);
  if (t.size() < 4 || t.front() != '"' || t.back() != '"' || t[1] != 'r') return std::nullopt;
  int64_t revision = 0;
  const auto r = std::from_chars(t.data() + 2, t.data() + t.size() - 1, revision);
  if (r.ec != std::errc() || r.ptr != t.data() + t.size() - 1) return std::nullopt;
  return revision;
}

std::vector<FieldError> field_errors(const std::vector<FieldProblem>& problems) {
  std::vector<FieldError> out;
  for (const auto& p : problems) out.push_back({p.pointer, p.message});
  return out;
}

// The body as JSON: empty bodies are {} when allowed; malformed JSON is a 400 with its position.
std::optional<Response> parse_body(const Request& request, json& body, bool empty_allowed) {
  if (request.body.empty()) {
    if (empty_allowed) {
      body = json::object();
      return std::nullopt;
    }
    return problem(400, "Bad Request", "the request needs a JSON body");
  }
  try {
    body = json::parse(request.body);
  } catch (const json::parse_error& e) {
    return problem(400, "Bad Request", "malformed JSON at byte " + std::to_string(e.byte));
  } catch (const json::exception& e) {
    return problem(400, "Bad Request", std::string("malformed JSON: ") + e.what());
  }
  return std::nullopt;
}

// A real number from the query string, within a range, or an error message.
std::optional<std::string> query_number(const Request& request, const std::string& name, double min, double max,
                                        double& out) {
  const auto text = request.query_value(name);
  if (!text) return std::nullopt;
  double value = 0;
  const auto r = std::from_chars(text->data(), text->data() + text->size(), value);
  if (r.ec != std::errc() || r.ptr != text->data() + text->size() || !std::isfinite(value))
    return name + ": '" + *text + "' is not a number";
  if (value < min || value > max)
    return name + ": value " + format_number(value) + " is outside its range " + format_number(min) + ".." +
           format_number(max);
  out = value;
  return std::nullopt;
}

class Api {
 public:
  explicit Api(ApiContext& context) : c_(context) {}

  // --- helpers ------------------------------------------------------------------------------
  // Authorises a request on /sessions/{id}; returns a problem response when it may not proceed.
  std::optional<Response> authorise(const Request& request) const {
    const std::string& id = request.path_parameters.at("id");
    std::optional<std::string> bearer;
    if (const auto header = request.header("authorization"); header && header->rfind("Bearer ", 0) == 0)
      bearer = header->substr(7);
    switch (c_.sessions->check(id, bearer)) {
      case sessions::Access::granted:
        return std::nullopt;
      case sessions::Access::no_session:
        return not_found("no session " + id);
      case sessions::Access::missing_token: {
        Response r = problem(401, "Unauthorized", "this session needs 'Authorization: Bearer <token>'");
        r.headers["WWW-Authenticate"] = "Bearer";
        return r;
      }
      case sessions::Access::wrong_token:
        return problem(403, "Forbidden", "the token does not open this session");
    }
    return problem(403, "Forbidden", "no access");
  }

  std::optional<Response> if_match(const Request& request, std::optional<int64_t>& revision) const {
    const auto header = request.header("if-match");
    if (!header || *header == "*") return std::nullopt;
    revision = revision_of_etag(*header);
    if (!revision)
      return problem(400, "Bad Request", "If-Match: '" + *header + "' is not an ETag of this API (\"r<revision>\")");
    return std::nullopt;
  }

  // Runs a validated change; maps stale revisions to 412 and problems to 422.
  Response mutate(const Request& request, const std::function<void(Session&, std::vector<FieldProblem>&)>& change,
                  const std::function<json(const Session&)>& reply) {
    if (auto denied = authorise(request)) return *denied;
    std::optional<int64_t> revision;
    if (auto bad = if_match(request, revision)) return *bad;
    std::vector<FieldProblem> problems;
    auto result = c_.sessions->mutate(request.path_parameters.at("id"), revision, [&](Session& s) {
      change(s, problems);
      return problems.empty() ? std::string() : std::string("invalid");
    });
    if (!result.ok()) {
      if (result.error().message == sessions::SessionService::kStale) {
        const auto current = c_.sessions->get(request.path_parameters.at("id"));
        Response r =
            problem(412, "Precondition Failed",
                    "the session changed: it is at revision " + std::to_string(current ? current->revision : 0) +
                        ", not " + std::to_string(*revision));
        if (current) r.headers["ETag"] = etag_of(current->revision);
        return r;
      }
      if (!problems.empty()) return validation_problem(field_errors(problems));
      return problem(500, "Internal Server Error", result.error().message);
    }
    json body = reply(*result);
    body["revision"] = result->revision;
    Response r = Response::json(200, body);
    r.headers["ETag"] = etag_of(result->revision);
    return r;
  }

  Response with_etag(json body, const Session& s) {
    body["revision"] = s.revision;
    Response r = Response::json(200, body);
    r.headers["ETag"] = etag_of(s.revision);
    return r;
  }

  const FaceModel& model() const { return *c_.model; }

  // --- routes -------------------------------------------------------------------------------
  Response health(const Request&) {
    return Response::json(200, {{"status", "ok"}, {"sessions", c_.sessions->count()}, {"version", "0.1.0"}});
  }

  Response openapi(const Request&) { return Response::json(200, c_.openapi); }

  Response model_info(const Request&) { return Response::json(200, describe_model(model())); }

  Response expressions(const Request&) {
    return Response::json(200, {{"expressions", describe_expressions(model(), *c_.expressions)}});
  }

  Response create_session(const Request& request) {
    if (!c_.api_key.empty()) {
      const auto key = request.header("x-api-key");
      const auto auth = request.header("authorization");
      if (!(key && *key == c_.api_key) && !(auth && *auth == "Bearer " + c_.api_key)) {
        Response r = problem(401, "Unauthorized", "creating sessions needs the server's API key (X-API-Key)");
        r.headers["WWW-Authenticate"] = "Bearer";
        return r;
      }
    }
    json body;
    if (auto bad = parse_body(request, body, true)) return *bad;
    if (!body.is_object()) return validation_problem({{"", "the body must be a JSON object"}});
    std::vector<FieldProblem> problems;
    for (const auto& [key, value] : body.items())
      if (key != "parameters" && key != "scene" && key != "animation")
        problems.push_back({"/" + key, "unknown field '" + key + "'"});
    Session initial;
    initial.parameters = c_.expressions->neutral().values;
    initial.scene = default_scene(model());
    if (body.contains("parameters"))
      initial.parameters =
          sessions::patch_parameters(model(), initial.parameters, body["parameters"], "/parameters", problems);
    if (body.contains("scene")) initial.scene = sessions::patch_scene(initial.scene, body["scene"], "/scene", problems);
    if (body.contains("animation")) {
      std::vector<AnimationIssue> issues;
      auto animation = animation_from_json(body["animation"], model(), &issues);
      for (const auto& i : issues) problems.push_back({"/animation" + i.pointer, i.message});
      if (animation.ok()) initial.animation = *animation;
    }
    if (!problems.empty()) return validation_problem(field_errors(problems));
    auto created = c_.sessions->create(initial);
    if (!created.ok()) return problem(500, "Internal Server Error", created.error().message);
    const auto& [session, token] = *created;
    json reply = sessions::state_to_json(session, model());
    reply["id"] = session.id;
    reply["token"] = token;
    Response r = Response::json(201, reply);
    r.headers["Location"] = "/api/v1/sessions/" + session.id;
    r.headers["ETag"] = etag_of(session.revision);
    return r;
  }

  Response get_session(const Request& request) {
    if (auto denied = authorise(request)) return *denied;
    const auto s = c_.sessions->get(request.path_parameters.at("id"));
    if (!s) return not_found("no session " + request.path_parameters.at("id"));
    json body = sessions::state_to_json(*s, model());
    body["id"] = s->id;
    return with_etag(body, *s);
  }

  Response delete_session(const Request& request) {
    if (auto denied = authorise(request)) return *denied;
    if (Status st = c_.sessions->remove(request.path_parameters.at("id")); !st.ok())
      return problem(500, "Internal Server Error", st.error().message);
    Response r;
    r.status = 204;
    r.content_type = "";
    return r;
  }

  Response get_parameters(const Request& request) {
    if (auto denied = authorise(request)) return *denied;
    const auto s = c_.sessions->get(request.path_parameters.at("id"));
    if (!s) return not_found("no session");
    double frame = 0;
    if (auto bad = query_number(request, "frame", 0, 1e9, frame)) return validation_problem({{"/frame", *bad}});
    if (request.query_value("frame")) {
      auto clip = AnimationClip::compile(s->animation, model(), s->parameters, s->scene.light);
      if (!clip.ok()) return problem(500, "Internal Server Error", clip.error().message);
      const SampledFrame sampled = clip->sample(frame);
      return with_etag({{"frame", frame}, {"parameters", sessions::parameters_to_json(model(), sampled.parameters)}},
                       *s);
    }
    return with_etag({{"parameters", sessions::parameters_to_json(model(), s->parameters)}}, *s);
  }

  Response put_parameters(const Request& request, bool merge) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          const ParameterValues base = merge ? s.parameters : c_.expressions->neutral().values;
          s.parameters = sessions::patch_parameters(model(), base, body, "", problems);
        },
        [&](const Session& s) {
          return json{{"parameters", sessions::parameters_to_json(model(), s.parameters)}};
        });
  }

  Response apply_expression(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          if (!body.is_object() || (body.contains("name") == body.contains("blend"))) {
            problems.push_back({"", "give either {\"name\": \"happy\"} or {\"blend\": {\"fear\": 0.5, \"sad\": 0.5}}"});
            return;
          }
          for (const auto& [key, value] : body.items())
            if (key != "name" && key != "blend") problems.push_back({"/" + key, "unknown field '" + key + "'"});
          auto lookup = [&](const std::string& name) -> const ParameterValues* {
            if (const auto custom = s.expressions.find(name); custom != s.expressions.end()) return &custom->second;
            const Expression* preset = c_.expressions->find(name);
            return preset ? &preset->values : nullptr;
          };
          if (body.contains("name")) {
            if (!body["name"].is_string()) return problems.push_back({"/name", "must be a string"});
            const ParameterValues* values = lookup(body["name"].get<std::string>());
            if (!values)
              return problems.push_back({"/name", "unknown expression '" + body["name"].get<std::string>() + "'"});
            s.parameters = *values;
            return;
          }
          if (!body["blend"].is_object() || body["blend"].empty())
            return problems.push_back({"/blend", "must be an object of expression weights, e.g. {\"fear\": 0.5}"});
          std::vector<BlendTerm> terms;
          for (const auto& [name, weight] : body["blend"].items()) {
            const std::string at = "/blend/" + name;
            const ParameterValues* values = lookup(name);
            if (!values) {
              problems.push_back({at, "unknown expression '" + name + "'"});
              continue;
            }
            if (!weight.is_number() || !(weight.get<double>() >= 0.0 && weight.get<double>() <= 1.0)) {
              problems.push_back({at, "weight must be a number in 0..1"});
              continue;
            }
            terms.push_back({values, weight.get<double>()});
          }
          if (!problems.empty()) return;
          auto blended = blend_parameters(model(), c_.expressions->neutral().values, terms);
          if (!blended.ok()) return problems.push_back({"/blend", blended.error().message});
          s.parameters = *blended;
        },
        [&](const Session& s) {
          return json{{"parameters", sessions::parameters_to_json(model(), s.parameters)}};
        });
  }

  Response get_scene(const Request& request) {
    if (auto denied = authorise(request)) return *denied;
    const auto s = c_.sessions->get(request.path_parameters.at("id"));
    if (!s) return not_found("no session");
    return with_etag({{"scene", sessions::scene_to_json(s->scene)}}, *s);
  }

  Response patch_scene(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          s.scene = sessions::patch_scene(s.scene, body, "", problems);
        },
        [&](const Session& s) {
          return json{{"scene", sessions::scene_to_json(s.scene)}};
        });
  }

  Response frame(const Request& request, ImageFormat format) {
    if (auto denied = authorise(request)) return *denied;
    const auto s = c_.sessions->get(request.path_parameters.at("id"));
    if (!s) return not_found("no session");
    std::vector<FieldError> errors;
    double width = kDefaultImageSize, height = kDefaultImageSize, frame_number = 0;
    if (auto bad = query_number(request, "width", kMinImageSize, kMaxImageSize, width))
      errors.push_back({"/width", *bad});
    if (auto bad = query_number(request, "height", kMinImageSize, kMaxImageSize, height))
      errors.push_back({"/height", *bad});
    if (auto bad = query_number(request, "frame", 0, 1e9, frame_number)) errors.push_back({"/frame", *bad});
    Scene scene = s->scene;
    if (const auto mode = request.query_value("mode")) {
      if (const auto m = parse_render_mode(*mode))
        scene.mode = *m;
      else
        errors.push_back({"/mode", "must be one of wireframe, flat, smooth, textured"});
    }
    if (const auto background = request.query_value("background")) {
      if (*background == "transparent") {
        scene.transparent = true;
      } else {
        glm::vec3 c(0.0f);
        int parsed = std::sscanf(background->c_str(), "%f,%f,%f", &c.x, &c.y, &c.z);
        if (parsed != 3 || c.x < 0 || c.x > 1 || c.y < 0 || c.y > 1 || c.z < 0 || c.z > 1)
          errors.push_back({"/background", "must be r,g,b in 0..1 or 'transparent'"});
        scene.background = c;
        scene.transparent = false;
      }
    }
    if (scene.transparent && !image_format_keeps_alpha(format))
      errors.push_back(
          {"/background", std::string(image_format_name(format)) + " has no alpha channel; use png or webp"});
    if (!errors.empty()) return validation_problem(errors);

    const std::string etag = "\"r" + std::to_string(s->revision) + "-" +
                             sessions::sha256_hex(request.path + "?" +
                                                  [&] {
                                                    std::string q;
                                                    for (const auto& [k, v] : request.query) q += k + "=" + v + "&";
                                                    return q;
                                                  }())
                                 .substr(0, 16) +
                             "\"";
    if (const auto none_match = request.header("if-none-match"); none_match && *none_match == etag) {
      Response r;
      r.status = 304;
      r.content_type = "";
      r.headers["ETag"] = etag;
      return r;
    }
    ParameterValues values = s->parameters;
    if (request.query_value("frame")) {
      auto clip = AnimationClip::compile(s->animation, model(), s->parameters, s->scene.light);
      if (!clip.ok()) return problem(500, "Internal Server Error", clip.error().message);
      const SampledFrame sampled = clip->sample(frame_number);
      values = sampled.parameters;
      scene.light = sampled.light;
    }
    auto image = c_.render(values, scene, int(width), int(height));
    if (!image.ok()) return problem(500, "Internal Server Error", image.error().message);
    auto bytes = encode_image(*image, format);
    if (!bytes.ok()) return problem(500, "Internal Server Error", bytes.error().message);
    Response r;
    r.content_type = std::string(image_mime_type(format));
    r.body.assign(bytes->begin(), bytes->end());
    r.headers["ETag"] = etag;
    r.headers["Cache-Control"] = "no-cache";
    return r;
  }

 private:
  ApiContext& c_;
};

}  // namespace

std::vector<RouteInfo> add_api_routes(Router& router, ApiContext& context) {
  auto api = std::make_shared<Api>(context);
  std::vector<RouteInfo> info;
  auto add = [&](const char* method, const std::string& path, const char* summary, auto handler) {
    router.add(method, path, [api, handler](const Request& r) { return handler(*api, r); });
    info.push_back({method, path, summary});
  };
  const std::string v1 = "/api/v1", session = "/api/v1/sessions/{id}";
  add("GET", v1 + "/health", "Liveness and a session count", [](Api& a, const Request& r) { return a.health(r); });
  add("GET", v1 + "/openapi.json", "This document", [](Api& a, const Request& r) { return a.openapi(r); });
  add("GET", v1 + "/model", "The face model: parameters, surfaces, counts",
      [](Api& a, const Request& r) { return a.model_info(r); });
  add("GET", v1 + "/expressions", "The expression presets", [](Api& a, const Request& r) { return a.expressions(r); });
  add("POST", v1 + "/sessions", "Create a session (optional parameters, scene, animation)",
      [](Api& a, const Request& r) { return a.create_session(r); });
  add("GET", session, "The whole session state", [](Api& a, const Request& r) { return a.get_session(r); });
  add("DELETE", session, "Delete the session", [](Api& a, const Request& r) { return a.delete_session(r); });
  add("GET", session + "/parameters", "Current parameters, or the animation sampled at ?frame=",
      [](Api& a, const Request& r) { return a.get_parameters(r); });
  add("PUT", session + "/parameters", "Replace the parameters (unnamed ones return to neutral)",
      [](Api& a, const Request& r) { return a.put_parameters(r, false); });
  add("PATCH", session + "/parameters", "Merge parameter values",
      [](Api& a, const Request& r) { return a.put_parameters(r, true); });
  add("POST", session + "/expression", "Apply an expression by name, or a blend of expressions",
      [](Api& a, const Request& r) { return a.apply_expression(r); });
  add("GET", session + "/scene", "Mode, light, material, background",
      [](Api& a, const Request& r) { return a.get_scene(r); });
  add("PATCH", session + "/scene", "Change the scene", [](Api& a, const Request& r) { return a.patch_scene(r); });
  for (ImageFormat format : {ImageFormat::png, ImageFormat::bmp, ImageFormat::jpeg, ImageFormat::webp})
    add("GET", session + "/frame." + std::string(image_format_extension(format)), "A rendered frame",
        [format](Api& a, const Request& r) { return a.frame(r, format); });
  return info;
}

nlohmann::json openapi_document(const std::vector<RouteInfo>& routes) {
  json paths = json::object();
  for (const RouteInfo& route : routes) {
    json operation = {
        {"summary", route.summary},
        {"operationId", route.method + route.path},
        {"responses",
         {{"default",
           {{"description", "An error (RFC 9457 problem details)"},
            {"content", {{"application/problem+json", {{"schema", {{"$ref", "#/components/schemas/Problem"}}}}}}}}},
          {route.method == "POST" && route.path == "/api/v1/sessions" ? "201"
           : route.method == "DELETE"                                 ? "204"
                                                                      : "200",
           {{"description", "Success"}}}}}};
    if (route.path.find("{id}") != std::string::npos) {
      operation["parameters"] =
          json::array({{{"name", "id"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}}});
      operation["security"] = json::array({{{"bearer", json::array()}}});
    }
    std::string method = route.method;
    for (char& ch : method) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    paths[route.path][method] = operation;
  }
  return json{
      {"openapi", "3.1.0"},
      {"info", {{"title", "Mien"}, {"version", "0.1.0"}, {"description", "Parametric facial animation service"}}},
      {"paths", paths},
      {"components",
       {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}},
        {"schemas",
         {{"Problem",
           {{"type", "object"},
            {"properties",
             {{"type", {{"type", "string"}}},
              {"title", {{"type", "string"}}},
              {"status", {{"type", "integer"}}},
              {"detail", {{"type", "string"}}},
              {"errors",
               {{"type", "array"},
                {"items",
                 {{"type", "object"},
                  {"properties", {{"pointer", {{"type", "string"}}}, {"message", {{"type", "string"}}}}}}}}}}}}}}}}}};
}

}  // namespace mien::http
