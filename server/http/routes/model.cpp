// The face model every session shares: its description, rest mesh, textures and presets.
#include <fstream>

#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"
#include "mien/model_json.hpp"

namespace mien::http::routes {
namespace {

void append(std::vector<float>& out, const std::vector<glm::vec3>& v) {
  static_assert(sizeof(glm::vec3) == 3 * sizeof(float));
  const float* first = v.empty() ? nullptr : &v.front().x;
  out.insert(out.end(), first, first + 3 * v.size());
}

Response model_mesh(const FaceModel& m, const Request& request) {
  InputIssues issues;
  const std::string format = query_choice(request, "format", {"json", "f32"}, issues).value_or("json");
  if (!issues.empty()) return validation_problem(issues);
  if (format == "f32") {
    std::vector<float> out;
    append(out, m.rest_positions);
    append(out, m.rest_normals);
    Response r;
    r.content_type = "application/octet-stream";
    r.body.assign(reinterpret_cast<const char*>(out.data()), out.size() * sizeof(float));
    r.headers["X-Mien-Vertex-Count"] = std::to_string(m.vertex_count());
    r.headers["X-Mien-Frame-Count"] = "1";
    return r;
  }
  json surfaces = json::array();
  for (const Surface& s : m.surfaces) {
    const glm::vec3 c = s.material.base_color;
    surfaces.push_back({{"name", s.name},
                        {"first_vertex", s.first_vertex},
                        {"vertex_count", s.vertex_count},
                        {"first_index", s.first_index},
                        {"index_count", s.index_count},
                        {"material",
                         {{"color", {c.r, c.g, c.b}},
                          {"skin_tinted", s.material.skin_tinted},
                          {"specular", s.material.specular_scale},
                          {"double_sided", s.material.double_sided},
                          {"texture", s.material.texture.empty() ? json(nullptr)
                                                                 : json(kV1 + "/model/textures/" +
                                                                        s.material.texture.filename().string())}}}});
  }
  std::vector<float> positions, normals, uvs;
  append(positions, m.rest_positions);
  append(normals, m.rest_normals);
  for (const glm::vec2& uv : m.uvs) uvs.insert(uvs.end(), {uv.x, uv.y});
  return Response::json(200, {{"vertices", m.vertex_count()},
                              {"positions", positions},
                              {"normals", normals},
                              {"uvs", uvs},
                              {"indices", m.indices},
                              {"surfaces", surfaces},
                              {"skin_color", {m.skin_color.r, m.skin_color.g, m.skin_color.b}}});
}

Response model_texture(const FaceModel& m, const Request& request) {
  const std::string& file = request.path_parameters.at("file");
  for (const Surface& s : m.surfaces) {
    if (s.material.texture.empty() || s.material.texture.filename().string() != file) continue;
    std::ifstream in(s.material.texture, std::ios::binary);
    Response r;
    r.content_type = "image/png";
    r.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    r.headers["Cache-Control"] = "public, max-age=3600";
    return r;
  }
  return not_found("no texture " + file);
}

}  // namespace

void add_model_routes(RouteList& routes, ApiContext& c) {
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/model",
      .summary = "The face model: parameters, surfaces, morph targets, joints, counts",
      .answers = {{200, "The model", "Model"}},
      .handler = [&c](const Request&) { return Response::json(200, describe_model(*c.model)); },
  });
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/expressions",
      .summary = "The expression presets",
      .answers = {{200, "Every preset with its parameter values", "ExpressionPresets"}},
      .handler =
          [&c](const Request&) {
            return Response::json(200, {{"expressions", describe_expressions(*c.model, *c.expressions)}});
          },
  });
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/model/mesh",
      .summary = "Rest positions, normals, UVs, per-surface indices and materials",
      .answers = {{200, "The rest mesh as JSON (?format=json)", "ModelMesh"},
                  {200, "Positions then normals as little-endian float32 (?format=f32)", "",
                   "application/octet-stream"}},
      .errors = {422},
      .query = {{"format", enum_schema({"json", "f32"}), "json (default) or f32"}},
      .handler = [&c](const Request& r) { return model_mesh(*c.model, r); },
  });
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/model/textures/{file}",
      .summary = "A texture of the model",
      .answers = {{200, "The PNG file", "", "image/png"}},
      .errors = {404},
      .handler = [&c](const Request& r) { return model_texture(*c.model, r); },
  });
}

}  // namespace mien::http::routes
