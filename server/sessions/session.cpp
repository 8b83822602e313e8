#include "sessions/session.hpp"

#include <cmath>

namespace mien::sessions {

using nlohmann::json;

namespace {
json vec3(glm::vec3 v) {
  return json::array({v.x, v.y, v.z});
}

std::string token(const std::string& key) {
  std::string out;
  for (char c : key) out += c == '~' ? "~0" : c == '/' ? "~1" : std::string(1, c);
  return out;
}

bool read_vec3(const json& value, const std::string& pointer, double min, double max, glm::vec3& out,
               std::vector<FieldProblem>& errors) {
  if (!value.is_array() || value.size() != 3) {
    errors.push_back({pointer, "must be an array of three numbers"});
    return false;
  }
  glm::vec3 v;
  for (int i = 0; i < 3; ++i) {
    const json& c = value[size_t(i)];
    if (!c.is_number() || !std::isfinite(c.get<double>()) || c.get<double>() < min || c.get<double>() > max) {
      errors.push_back(
          {pointer + "/" + std::to_string(i), "must be a number in " + format_number(min) + ".." + format_number(max)});
      return false;
    }
    v[i] = c.get<float>();
  }
  out = v;
  return true;
}

bool read_number(const json& value, const std::string& pointer, double min, double max, float& out,
                 std::vector<FieldProblem>& errors) {
  if (!value.is_number() || !std::isfinite(value.get<double>())) {
    errors.push_back({pointer, "must be a number"});
    return false;
  }
  const double v = value.get<double>();
  if (v < min || v > max) {
    errors.push_back({pointer, "value " + format_number(v) + " is outside its range " + format_number(min) + ".." +
                                   format_number(max)});
    return false;
  }
  out = float(v);
  return true;
}

}  // namespace

void reject_unknown_fields(const json& object, const std::string& pointer, std::initializer_list<const char*> allowed,
                           std::vector<FieldProblem>& errors) {
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (const char* a : allowed) known |= key == a;
    if (!known) errors.push_back({pointer + "/" + token(key), "unknown field '" + key + "'"});
  }
}

json parameters_to_json(const FaceModel& model, const ParameterValues& values) {
  json out = json::object();
  for (size_t i = 0; i < model.parameters.size() && i < values.size(); ++i) out[model.parameters[i].name] = values[i];
  return out;
}

json scene_to_json(const Scene& s) {
  return json{
      {"mode", std::string(render_mode_name(s.mode))},
      {"light", {{"position", vec3(s.light.position)}, {"color", vec3(s.light.color)}, {"ambient", s.light.ambient}}},
      {"material", {{"diffuse", vec3(s.diffuse)}, {"specular", vec3(s.specular)}, {"shininess", s.shininess}}},
      {"background", s.transparent ? json("transparent") : vec3(s.background)}};
}

Scene patch_scene(const Scene& scene, const json& patch, const std::string& prefix, std::vector<FieldProblem>& errors) {
  Scene s = scene;
  if (!patch.is_object()) {
    errors.push_back({prefix, "must be an object"});
    return s;
  }
  reject_unknown_fields(patch, prefix, {"mode", "light", "material", "background"}, errors);
  if (patch.contains("mode")) {
    const auto mode = patch["mode"].is_string() ? parse_render_mode(patch["mode"].get<std::string>()) : std::nullopt;
    if (!mode)
      errors.push_back({prefix + "/mode", "must be one of wireframe, flat, smooth, textured"});
    else
      s.mode = *mode;
  }
  if (patch.contains("light")) {
    const json& light = patch["light"];
    if (!light.is_object()) {
      errors.push_back({prefix + "/light", "must be an object"});
    } else {
      reject_unknown_fields(light, prefix + "/light", {"position", "color", "ambient"}, errors);
      if (light.contains("position"))
        read_vec3(light["position"], prefix + "/light/position", -1000, 1000, s.light.position, errors);
      if (light.contains("color")) read_vec3(light["color"], prefix + "/light/color", 0, 1, s.light.color, errors);
      if (light.contains("ambient"))
        read_number(light["ambient"], prefix + "/light/ambient", 0, 1, s.light.ambient, errors);
    }
  }
  if (patch.contains("material")) {
    const json& material = patch["material"];
    if (!material.is_object()) {
      errors.push_back({prefix + "/material", "must be an object"});
    } else {
      reject_unknown_fields(material, prefix + "/material", {"diffuse", "specular", "shininess"}, errors);
      if (material.contains("diffuse"))
        read_vec3(material["diffuse"], prefix + "/material/diffuse", 0, 1, s.diffuse, errors);
      if (material.contains("specular"))
        read_vec3(material["specular"], prefix + "/material/specular", 0, 1, s.specular, errors);
      if (material.contains("shininess"))
        read_number(material["shininess"], prefix + "/material/shininess", 1, 256, s.shininess, errors);
    }
  }
  if (patch.contains("background")) {
    if (patch["background"] == "transparent") {
      s.transparent = true;
    } else if (read_vec3(patch["background"], prefix + "/background", 0, 1, s.background, errors)) {
      s.transparent = false;
    }
  }
  return s;
}

ParameterValues patch_parameters(const FaceModel& model, const ParameterValues& values, const json& patch,
                                 const std::string& prefix, std::vector<FieldProblem>& errors) {
  ParameterValues out = values;
  if (!patch.is_object()) {
    errors.push_back({prefix, "must be an object of parameter values, e.g. {\"jawangle\": 12}"});
    return out;
  }
  for (const auto& [name, value] : patch.items()) {
    const std::string pointer = prefix + "/" + token(name);
    const int index = model.find_parameter(name);
    if (index < 0) {
      errors.push_back({pointer, "unknown parameter '" + name + "'"});
      continue;
    }
    if (!value.is_number()) {
      errors.push_back({pointer, "must be a number"});
      continue;
    }
    const Parameter& p = model.parameters[size_t(index)];
    if (Status s = validate_parameter(p, value.get<double>()); !s.ok()) {
      errors.push_back({pointer, "value " + format_number(value.get<double>()) + " is outside its range " +
                                     format_number(p.min) + ".." + format_number(p.max)});
      continue;
    }
    out[size_t(index)] = value.get<double>();
  }
  return out;
}

json state_to_json(const Session& session, const FaceModel& model) {
  json expressions = json::object();
  for (const auto& [name, values] : session.expressions)
    expressions[name] = {{"parameters", parameters_to_json(model, values)}};
  return json{{"revision", session.revision},
              {"parameters", parameters_to_json(model, session.parameters)},
              {"scene", scene_to_json(session.scene)},
              {"animation", animation_to_json(session.animation)},
              {"expressions", expressions},
              {"created_at", session.created_at},
              {"updated_at", session.updated_at}};
}

Result<Session> state_from_json(const json& state, const FaceModel& model) {
  Session session;
  std::vector<FieldProblem> errors;
  session.revision = state.value("revision", int64_t(1));
  session.created_at = state.value("created_at", int64_t(0));
  session.updated_at = state.value("updated_at", int64_t(0));
  session.parameters = patch_parameters(model, default_parameters(model), state.value("parameters", json::object()),
                                        "/parameters", errors);
  session.scene = patch_scene(default_scene(model), state.value("scene", json::object()), "/scene", errors);
  if (state.contains("animation")) {
    auto animation = animation_from_json(state["animation"], model);
    if (!animation.ok()) return Error{"stored animation: " + animation.error().message};
    session.animation = *animation;
  }
  const json custom = state.value("expressions", json::object());
  for (const auto& [name, value] : custom.items())
    session.expressions[name] = patch_parameters(model, default_parameters(model),
                                                 value.value("parameters", json::object()), "/expressions", errors);
  if (!errors.empty()) return Error{"stored state: " + errors.front().pointer + ": " + errors.front().message};
  return session;
}

}  // namespace mien::sessions
