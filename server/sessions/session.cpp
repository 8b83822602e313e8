#include "sessions/session.hpp"

#include <cmath>

namespace mien::sessions {

using nlohmann::json;

namespace {
json vec3(glm::vec3 v) {
  return json::array({v.x, v.y, v.z});
}

}  // namespace

json parameters_to_json(const FaceModel& model, const ParameterValues& values) {
  json out = json::object();
  for (size_t i = 0; i < model.parameters.size() && i < values.size(); ++i) out[model.parameters[i].name] = values[i];
  return out;
}

json scene_to_json(const Scene& s) {
  return json{
      {"mode", std::string(render_mode_name(s.mode))},
      {"camera",
       {{"azimuth", s.camera.azimuth},
        {"elevation", s.camera.elevation},
        {"framing", std::string(framing_name(s.camera.framing))},
        {"zoom", s.camera.zoom}}},
      {"light", {{"position", vec3(s.light.position)}, {"color", vec3(s.light.color)}, {"ambient", s.light.ambient}}},
      {"material", {{"diffuse", vec3(s.diffuse)}, {"specular", vec3(s.specular)}, {"shininess", s.shininess}}},
      {"background", s.transparent ? json("transparent") : vec3(s.background)}};
}

Scene patch_scene(const Scene& scene, const JsonReader& patch) {
  Scene s = scene;
  if (!patch.object("{mode?, camera?, light?, material?, background?}")) return s;
  patch.only({"mode", "camera", "light", "material", "background"});
  if (patch.has("mode")) {
    const JsonReader mode = patch["mode"];
    if (const auto name = mode.string(kMaxNameLength)) {
      if (const auto parsed = parse_render_mode(*name))
        s.mode = *parsed;
      else
        mode.issue("must be one of wireframe, flat, smooth, textured");
    }
  }
  if (patch.has("camera")) {
    const JsonReader camera = patch["camera"];
    if (camera.object("{azimuth?, elevation?, framing?, zoom?}")) {
      camera.only({"azimuth", "elevation", "framing", "zoom"});
      if (camera.has("framing")) {
        const JsonReader framing = camera["framing"];
        if (const auto name = framing.string(kMaxNameLength)) {
          if (const auto parsed = parse_framing(*name))
            s.camera.framing = *parsed;
          else
            framing.issue(kFramingChoices);
        }
      }
      if (auto v = camera.optional_number("azimuth", -kMaxCameraAzimuth, kMaxCameraAzimuth))
        s.camera.azimuth = float(*v);
      if (auto v = camera.optional_number("elevation", -kMaxCameraElevation, kMaxCameraElevation))
        s.camera.elevation = float(*v);
      if (auto v = camera.optional_number("zoom", kMinCameraZoom, kMaxCameraZoom)) s.camera.zoom = float(*v);
    }
  }
  if (patch.has("light")) {
    const JsonReader light = patch["light"];
    if (light.object("{position?, color?, ambient?}")) {
      light.only({"position", "color", "ambient"});
      if (light.has("position"))
        if (auto v = light["position"].vec3(-kMaxLightCoordinate, kMaxLightCoordinate)) s.light.position = *v;
      if (light.has("color"))
        if (auto v = light["color"].vec3(0, 1)) s.light.color = *v;
      if (auto v = light.optional_number("ambient", 0, 1)) s.light.ambient = float(*v);
    }
  }
  if (patch.has("material")) {
    const JsonReader material = patch["material"];
    if (material.object("{diffuse?, specular?, shininess?}")) {
      material.only({"diffuse", "specular", "shininess"});
      if (material.has("diffuse"))
        if (auto v = material["diffuse"].vec3(0, 1)) s.diffuse = *v;
      if (material.has("specular"))
        if (auto v = material["specular"].vec3(0, 1)) s.specular = *v;
      if (auto v = material.optional_number("shininess", kMinShininess, kMaxShininess)) s.shininess = float(*v);
    }
  }
  if (patch.has("background")) {
    const JsonReader background = patch["background"];
    if (background.value() == "transparent") {
      s.transparent = true;
    } else if (background.value().is_string()) {
      background.issue("must be \"transparent\" or an array of three numbers in 0..1");
    } else if (auto v = background.vec3(0, 1)) {
      s.background = *v;
      s.transparent = false;
    }
  }
  return s;
}

ParameterValues patch_parameters(const FaceModel& model, const ParameterValues& values, const JsonReader& patch) {
  ParameterValues out = values;
  if (!patch.object("of parameter values, e.g. {\"jawangle\": 12}")) return out;
  for (const auto& [name, value] : patch.members()) {
    const int index = model.find_parameter(name);
    if (index < 0) {
      value.issue("unknown parameter '" + name + "'");
      continue;
    }
    const Parameter& p = model.parameters[size_t(index)];
    if (const auto v = value.number(p.min, p.max)) out[size_t(index)] = *v;
  }
  return out;
}

json state_to_json(const Session& session, const FaceModel& model) {
  json expressions = json::object();
  for (const auto& [name, values] : session.expressions)
    expressions[name] = {{"parameters", parameters_to_json(model, values)}};
  return json{{"revision", session.revision},
              {"model", session.model.empty() ? "default" : session.model},
              {"parameters", parameters_to_json(model, session.parameters)},
              {"scene", scene_to_json(session.scene)},
              {"animation", animation_to_json(session.animation)},
              {"expressions", expressions},
              {"created_at", session.created_at},
              {"updated_at", session.updated_at}};
}

Result<Session> state_from_json(const json& state, const FaceModel& model) {
  Session session;
  InputIssues issues;
  const JsonReader stored(state, issues);
  if (!stored.object("(a stored session)")) return Error{"stored state: " + issues_error(issues).message};
  // Revisions count up from 1; times are unix seconds (int64 both, and never past 2^53 so that
  // a JSON number holds them exactly).
  constexpr int64_t kMaxStoredNumber = int64_t(1) << 53;
  if (stored.has("revision")) session.revision = stored["revision"].whole_number(1, kMaxStoredNumber).value_or(1);
  if (stored.has("created_at")) session.created_at = stored["created_at"].whole_number(0, kMaxStoredNumber).value_or(0);
  if (stored.has("updated_at")) session.updated_at = stored["updated_at"].whole_number(0, kMaxStoredNumber).value_or(0);
  if (stored.has("model"))
    if (auto model_id = stored["model"].string(kMaxNameLength)) session.model = *model_id == "default" ? "" : *model_id;
  if (stored.has("parameters"))
    session.parameters = patch_parameters(model, default_parameters(model), stored["parameters"]);
  else
    session.parameters = default_parameters(model);
  session.scene = stored.has("scene") ? patch_scene(default_scene(model), stored["scene"]) : default_scene(model);
  if (stored.has("animation")) {
    auto animation = animation_from_json(state["animation"], model);
    if (!animation.ok()) return Error{"stored animation: " + animation.error().message};
    session.animation = *animation;
  }
  if (stored.has("expressions") && stored["expressions"].object("of the session's expressions")) {
    for (const auto& [name, value] : stored["expressions"].members()) {
      if (!value.object("{parameters}")) continue;
      session.expressions[name] = value.has("parameters")
                                      ? patch_parameters(model, default_parameters(model), value["parameters"])
                                      : default_parameters(model);
    }
  }
  if (!issues.empty()) return Error{"stored state: " + issues_error(issues).message};
  return session;
}

}  // namespace mien::sessions
