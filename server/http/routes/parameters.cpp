// A session's face and scene: parameter values, expressions applied or blended, and the scene
// (mode, light, material, background).
#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"
#include "mien/animation/animation.hpp"

namespace mien::http::routes {
namespace {

json parameters_reply(const FaceModel& model, const Session& s) {
  return {{"parameters", sessions::parameters_to_json(model, s.parameters)}};
}

Response get_parameters(const SessionAccess& access, const Request& request) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  InputIssues issues;
  const auto frame = query_number(request, "frame", 0, kMaxFrame, issues);
  if (!issues.empty()) return problem(issues_error(issues));
  if (!frame) return access.with_etag(parameters_reply(access.model(), *s), *s);
  auto clip = AnimationClip::compile(s->animation, access.model(), s->parameters, s->scene.light);
  if (!clip.ok()) return problem(clip.error());
  const SampledFrame sampled = clip->sample(*frame);
  const glm::vec3 p = sampled.light.position, c = sampled.light.color;
  return access.with_etag({{"frame", *frame},
                           {"parameters", sessions::parameters_to_json(access.model(), sampled.parameters)},
                           {"light", {{"position", {p.x, p.y, p.z}}, {"color", {c.r, c.g, c.b}}}}},
                          *s);
}

// PUT replaces (unnamed parameters return to neutral), PATCH merges.
Response set_parameters(const SessionAccess& access, const Request& request, bool merge) {
  json body;
  if (auto bad = read_body(request, body, false)) return *bad;
  const ParameterValues& neutral = access.context().expressions->neutral().values;
  return access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        s.parameters =
            sessions::patch_parameters(access.model(), merge ? s.parameters : neutral, JsonReader(body, issues));
      },
      [&](const Session& s) { return parameters_reply(access.model(), s); });
}

// {"name": "happy"} sets an expression (a preset or the session's own); {"blend": {...}}
// blends them in parameter space.
Response apply_expression(const SessionAccess& access, const Request& request) {
  json body;
  if (auto bad = read_body(request, body, false)) return *bad;
  const ExpressionLibrary& presets = *access.context().expressions;
  return access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        const JsonReader r(body, issues);
        if (!r.object("{name} or {blend}")) return;
        r.only({"name", "blend"});
        if (r.has("name") == r.has("blend"))
          return r.issue("give either {\"name\": \"happy\"} or {\"blend\": {\"fear\": 0.5, \"sad\": 0.5}}");
        auto lookup = [&](const std::string& name) -> const ParameterValues* {
          if (const auto custom = s.expressions.find(name); custom != s.expressions.end()) return &custom->second;
          const Expression* preset = presets.find(name);
          return preset ? &preset->values : nullptr;
        };
        if (r.has("name")) {
          const auto name = r["name"].string(sessions::kMaxExpressionNameLength);
          if (!name) return;
          const ParameterValues* values = lookup(*name);
          if (!values) return r["name"].issue("unknown expression '" + *name + "'");
          s.parameters = *values;
          return;
        }
        const JsonReader blend = r["blend"];
        if (!blend.object("of expression weights, e.g. {\"fear\": 0.5}")) return;
        if (blend.value().empty()) return blend.issue("must name at least one expression");
        std::vector<BlendTerm> terms;
        for (const auto& [name, weight] : blend.members()) {
          const ParameterValues* values = lookup(name);
          if (!values) {
            weight.issue("unknown expression '" + name + "'");
            continue;
          }
          if (const auto w = weight.number(0, 1)) terms.push_back({values, *w});
        }
        if (!issues.empty()) return;
        auto blended = blend_parameters(access.model(), presets.neutral().values, terms);
        if (!blended.ok()) return blend.issue(blended.error().message);
        s.parameters = *blended;
      },
      [&](const Session& s) { return parameters_reply(access.model(), s); });
}

}  // namespace

void add_parameter_routes(RouteList& routes, ApiContext& c) {
  auto access = std::make_shared<SessionAccess>(c);
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/parameters",
      .summary = "Current parameters, or the animation sampled at ?frame=",
      .answers = {{200, "The parameters (with the sampled light when ?frame= is given)", "ParametersAt"}},
      .errors = {401, 403, 404, 422},
      .query = {{"frame", number_schema(0, kMaxFrame), "sample the animation at this frame"}},
      .access = Access::session_token,
      .handler = [access](const Request& r) { return get_parameters(*access, r); },
  });
  for (const bool merge : {false, true})
    routes.push_back({
        .method = merge ? "PATCH" : "PUT",
        .path = kSessionPath + "/parameters",
        .summary = merge ? "Merge parameter values" : "Replace the parameters (unnamed ones return to neutral)",
        .request_schema = "Parameters",
        .answers = {{200, "The parameters after the change", "ParametersChanged"}},
        .errors = kSessionChangeErrors,
        .access = Access::session_token,
        .conditional = true,
        .handler = [access, merge](const Request& r) { return set_parameters(*access, r, merge); },
    });
  routes.push_back({
      .method = "POST",
      .path = kSessionPath + "/expression",
      .summary = "Apply an expression by name, or a blend of expressions",
      .request_schema = "ExpressionChoice",
      .answers = {{200, "The parameters after the change", "ParametersChanged"}},
      .errors = kSessionChangeErrors,
      .access = Access::session_token,
      .conditional = true,
      .handler = [access](const Request& r) { return apply_expression(*access, r); },
  });
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/scene",
      .summary = "Mode, light, material, background",
      .answers = {{200, "The scene", "SceneRevised"}},
      .errors = kSessionReadErrors,
      .access = Access::session_token,
      .handler =
          [access](const Request& r) {
            return access->reply(r, [](const Session& s) { return json{{"scene", sessions::scene_to_json(s.scene)}}; });
          },
  });
  routes.push_back({
      .method = "PATCH",
      .path = kSessionPath + "/scene",
      .summary = "Change the scene",
      .request_schema = "ScenePatch",
      .answers = {{200, "The scene after the change", "SceneRevised"}},
      .errors = kSessionChangeErrors,
      .access = Access::session_token,
      .conditional = true,
      .handler =
          [access](const Request& request) {
            json body;
            if (auto bad = read_body(request, body, false)) return *bad;
            return access->change(
                request,
                [&](Session& s, InputIssues& issues) {
                  s.scene = sessions::patch_scene(s.scene, JsonReader(body, issues));
                },
                [](const Session& s) {
                  return json{{"scene", sessions::scene_to_json(s.scene)}};
                });
          },
  });
}

}  // namespace mien::http::routes
