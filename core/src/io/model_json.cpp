#include "mien/io/model_json.hpp"

#include <cmath>

#include "mien/model/camera_fit.hpp"

namespace mien {

using nlohmann::json;

json describe_parameter(const Parameter& p) {
  return json{{"name", p.name}, {"label", p.label},           {"group", p.group}, {"min", p.min},
              {"max", p.max},   {"default", p.default_value}, {"unit", p.unit},   {"description", p.description}};
}

json describe_model(const FaceModel& model) {
  json parameters = json::array();
  for (const Parameter& p : model.parameters) parameters.push_back(describe_parameter(p));
  json surfaces = json::array();
  for (const Surface& s : model.surfaces) {
    const glm::vec3 c = s.material.base_color;
    surfaces.push_back(
        {{"name", s.name},
         {"vertices", s.vertex_count},
         {"triangles", s.index_count / 3},
         {"material",
          {{"color", {c.r, c.g, c.b}},
           {"texture", s.material.texture.empty() ? json(nullptr) : json(s.material.texture.filename().string())},
           {"skin_tinted", s.material.skin_tinted},
           {"double_sided", s.material.double_sided}}}});
  }
  json targets = json::array();
  for (const MorphTarget& t : model.targets) targets.push_back({{"name", t.name}, {"vertices", t.vertices.size()}});
  json joints = json::array();
  for (const Joint& j : model.joints)
    joints.push_back({{"name", j.name},
                      {"parent", j.parent < 0 ? json(nullptr) : json(model.joints[size_t(j.parent)].name)},
                      {"pivot", {j.pivot.x, j.pivot.y, j.pivot.z}}});
  auto box = [](const FramedRegion& r) {
    return json{{"min", {r.min.x, r.min.y, r.min.z}}, {"max", {r.max.x, r.max.y, r.max.z}}};
  };
  // Each framing's reach and margin, which the camera fits (mien/model/camera_fit.hpp): a client
  // that fits them as the server does draws what the server's frames show.
  const auto reaches = framing_reaches(model);
  json framings = json::object();
  for (Framing f : kFramings) {
    json framing = box(model.framed(f));
    json points = json::array();
    const auto to_hundredth_mm = [](float v) { return std::round(double(v) * 1000.0) / 1000.0; };
    for (const glm::vec3& p : (*reaches)[f].points)
      points.push_back({to_hundredth_mm(p.x), to_hundredth_mm(p.y), to_hundredth_mm(p.z)});
    framing["reach"] = std::move(points);
    framing["margin"] = std::round(double(framing_margin(f)) * 1000.0) / 1000.0;
    framings[std::string(framing_name(f))] = std::move(framing);
  }
  // What the reader changed of the file's rest pose: an avatar's raised arms lowered.
  json rest_pose = json::array();
  for (const RestRotation& r : model.rest_pose)
    rest_pose.push_back({{"bone", r.bone},
                         {"axis", {r.axis.x, r.axis.y, r.axis.z}},
                         {"degrees", std::round(double(r.degrees) * 10.0) / 10.0},
                         {"from_vertical", std::round(double(r.from_vertical) * 10.0) / 10.0},
                         {"to_vertical", std::round(double(r.to_vertical) * 10.0) / 10.0}});
  return json{{"name", model.name},
              {"vertices", model.vertex_count()},
              {"triangles", model.triangle_count()},
              {"parameters", parameters},
              {"surfaces", surfaces},
              {"morph_targets", targets},
              {"joints", joints},
              {"bounds",
               {{"min", {model.bounds_min.x, model.bounds_min.y, model.bounds_min.z}},
                {"max", {model.bounds_max.x, model.bounds_max.y, model.bounds_max.z}}}},
              {"framing", box(model.framed(Framing::bust))},
              {"framings", framings},
              {"rest_pose", rest_pose}};
}

json describe_expressions(const FaceModel& model, const ExpressionLibrary& library) {
  json list = json::array();
  for (const Expression& e : library.expressions()) {
    json values = json::object();
    for (size_t i = 0; i < model.parameters.size(); ++i) values[model.parameters[i].name] = e.values[i];
    list.push_back({{"name", e.name}, {"description", e.description}, {"parameters", values}});
  }
  return list;
}

}  // namespace mien
