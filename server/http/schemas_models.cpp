// The models' schemas (schema_parts.hpp): a model's description, its summary as GET /models
// lists it, its rig mapping and its mesh.
#include "http/schema_parts.hpp"

#include "http/route_table.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/model/rig_table.hpp"

namespace mien::http::schemas {
namespace {

json model_schema() {
  json parameter = object({{"name", {{"type", "string"}}},
                           {"label", {{"type", "string"}}},
                           {"group", {{"type", "string"}}},
                           {"min", {{"type", "number"}}},
                           {"max", {{"type", "number"}}},
                           {"default", {{"type", "number"}}},
                           {"unit", {{"type", "string"}}},
                           {"description", {{"type", "string"}}}},
                          {"name", "label", "group", "min", "max", "default", "unit", "description"});
  json surface = object({{"name", {{"type", "string"}}},
                         {"vertices", whole()},
                         {"triangles", whole()},
                         {"material", object({{"color", vec3(0, 1)},
                                              {"texture", nullable({{"type", "string"}})},
                                              {"skin_tinted", {{"type", "boolean"}}},
                                              {"double_sided", {{"type", "boolean"}}}},
                                             {"color", "texture", "skin_tinted", "double_sided"})}},
                        {"name", "vertices", "triangles", "material"});
  json target = object({{"name", {{"type", "string"}}}, {"vertices", whole()}}, {"name", "vertices"});
  json joint =
      object({{"name", {{"type", "string"}}}, {"parent", nullable({{"type", "string"}})}, {"pivot", vec3(-1e6, 1e6)}},
             {"name", "parent", "pivot"});
  json reach = {{"type", "array"},
                {"items", vec3(-1e6, 1e6)},
                {"description",
                 "The outermost points the framing's vertices can reach, along a few hundred directions: the "
                 "camera looks at their bounding box's centre and stands back until they fit, times `margin`, "
                 "then zoom divides the gap to their nearest point (a client fitting them so draws the "
                 "server's picture)"}};
  json box = object({{"min", vec3(-1e6, 1e6)}, {"max", vec3(-1e6, 1e6)}, {"reach", reach}, {"margin", number(1, 2)}},
                    {"min", "max", "reach", "margin"});
  return object(
      {{"name", {{"type", "string"}}},
       {"vertices", whole()},
       {"triangles", whole()},
       {"parameters", {{"type", "array"}, {"items", parameter}}},
       {"surfaces", {{"type", "array"}, {"items", surface}}},
       {"morph_targets", {{"type", "array"}, {"items", target}}},
       {"joints", {{"type", "array"}, {"items", joint}}},
       {"bounds", object({{"min", vec3(-1e6, 1e6)}, {"max", vec3(-1e6, 1e6)}}, {"min", "max"})},
       {"framing", object({{"min", vec3(-1e6, 1e6)}, {"max", vec3(-1e6, 1e6)}}, {"min", "max"},
                          "The rest bounds of what the bust framing shows: the head and neck, not a full-body "
                          "avatar's body")},
       {"rest_pose",
        {{"type", "array"},
         {"items", object({{"bone", {{"type", "string"}}},
                           {"axis", vec3(-1, 1)},
                           {"degrees", number(-180, 180)},
                           {"from_vertical", number(0, 180)},
                           {"to_vertical", number(0, 180)}},
                          {"bone", "axis", "degrees", "from_vertical", "to_vertical"})},
         {"description",
          "What the reader changed of the file's rest pose: each upper arm the file left raised (a T- or A-pose, "
          "from_vertical degrees from hanging down) turned about its shoulder by `degrees` to hang to_vertical "
          "from down. Empty when nothing changed. A glb export with rest_pose: file gives the file's own rest"}}},
       {"framings", object({{"face", box}, {"head", box}, {"bust", box}}, {"face", "head", "bust"},
                           "The rest bounds of what each framing shows (scene.camera.framing): face, brows to chin; "
                           "head; bust, the head and neck")}},
      {"name", "vertices", "triangles", "parameters", "surfaces", "morph_targets", "joints", "bounds", "framing",
       "framings", "rest_pose"});
}

// An uploaded model or the built-in head, as GET /models lists it.
json model_summary_properties() {
  return {{"id", {{"type", "string"}, {"description", "\"default\" for the built-in head"}}},
          {"name", {{"type", "string"}}},
          {"builtin", {{"type", "boolean"}}},
          {"created_at", {{"type", "integer"}, {"description", "Unix seconds (0 for the built-in head)"}}},
          {"file_bytes", {{"type", "integer"}, {"minimum", 0}, {"description", "The .glb as uploaded"}}},
          {"vertices", whole()},
          {"triangles", whole()},
          {"morph_targets", whole()},
          {"joints", whole()},
          {"driven_parameters",
           {{"type", "array"}, {"items", {{"type", "string"}}}, {"description", "Parameters that move something"}}},
          {"mapping_edited", {{"type", "boolean"}, {"description", "Its rig was set by PUT …/mapping"}}},
          {"sessions", {{"type", "integer"}, {"minimum", 0}, {"description", "Sessions that animate it"}}}};
}
const std::vector<std::string> kModelSummaryRequired = {
    "id",        "name",          "builtin", "created_at",        "file_bytes",     "vertices",
    "triangles", "morph_targets", "joints",  "driven_parameters", "mapping_edited", "sessions"};

json rig_mapping(const FaceModel& model) {
  const json keys = {
      {"type", "array"},
      {"minItems", 1},
      {"maxItems", kMaxKeysPerDriver},
      {"items",
       {{"type", "array"},
        {"prefixItems", json::array({{{"type", "number"}}, number(-kMaxDriverWeight, kMaxDriverWeight)})},
        {"minItems", 2},
        {"maxItems", 2}}},
      {"description", "[parameter value, weight] pairs, values increasing"}};
  const json morph = object({{"target", string(kMaxRigNameLength)}, {"keys", keys}}, {"target", "keys"});
  const json bone = object({{"joint", string(kMaxRigNameLength)},
                            {"axis", vec3(-1e6, 1e6)},
                            {"degrees_per_unit", number(-kMaxDegreesPerUnit, kMaxDegreesPerUnit)}},
                           {"joint", "axis", "degrees_per_unit"});
  json drivers = object({{"morphs", {{"type", "array"}, {"items", morph}, {"maxItems", kMaxDriversPerParameter}}},
                         {"bones", {{"type", "array"}, {"items", bone}, {"maxItems", kMaxDriversPerParameter}}}});
  json names = json::array();
  for (const Parameter& p : model.parameters) names.push_back(p.name);
  for (const VisemeShape& v : kVisemeShapes) names.push_back(v.shape);  // an avatar's own (mien/animation/lipsync.hpp)
  json parameters = {{"type", "object"},
                     {"propertyNames", {{"enum", names}}},
                     {"additionalProperties", drivers},
                     {"description", "Each parameter's drivers; one left out drives nothing"}};
  const json list = {{"type", "array"}, {"items", {{"type", "string"}}}};
  return object({{"parameters", parameters}, {"morph_targets", list}, {"joints", list}}, {"parameters"},
                "The rig: what each parameter drives (morph_targets and joints list what the model has; PUT ignores "
                "them)");
}

json model_mesh() {
  json surface =
      object({{"name", {{"type", "string"}}},
              {"first_vertex", whole()},
              {"vertex_count", whole()},
              {"first_index", whole()},
              {"index_count", whole()},
              {"material",
               object({{"color", vec3(0, 1)},
                       {"skin_tinted", {{"type", "boolean"}}},
                       {"specular", {{"type", "number"}}},
                       {"wrap", vec3(0, 1)},
                       {"gloss", {{"type", "number"}, {"minimum", 0.1}, {"maximum", 16}}},
                       {"anisotropy", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}}},
                       {"double_sided", {{"type", "boolean"}}},
                       {"texture", nullable({{"type", "string"}})}},
                      {"color", "skin_tinted", "specular", "wrap", "gloss", "anisotropy", "double_sided", "texture"})}},
             {"name", "first_vertex", "vertex_count", "first_index", "index_count", "material"});
  return object({{"vertices", whole()},
                 {"positions", numbers()},
                 {"normals", numbers()},
                 {"uvs", numbers()},
                 {"colors", nullable(numbers())},
                 {"indices", {{"type", "array"}, {"items", whole()}}},
                 {"surfaces", {{"type", "array"}, {"items", surface}}},
                 {"skin_color", vec3(0, 1)}},
                {"vertices", "positions", "normals", "uvs", "colors", "indices", "surfaces", "skin_color"});
}

}  // namespace

void add_model_schemas(json& s, const FaceModel& model) {
  s["Model"] = model_schema();
  s["ModelSummary"] = object(model_summary_properties(), kModelSummaryRequired);
  s["ModelList"] = object({{"models", {{"type", "array"}, {"items", http::schema_ref("ModelSummary")}}}}, {"models"});
  {
    json created = model_summary_properties();
    created["token"] = {{"type", "string"}, {"description", "The model's bearer token; shown only once"}};
    std::vector<std::string> required = kModelSummaryRequired;
    required.push_back("token");
    s["ModelCreated"] = object(created, required);
    json detail = model_schema();
    const json summary = model_summary_properties();
    for (const auto& [key, value] : summary.items())
      if (!detail["properties"].contains(key)) detail["properties"][key] = value;
    for (const char* key :
         {"id", "builtin", "created_at", "file_bytes", "driven_parameters", "mapping_edited", "sessions"})
      detail["required"].push_back(key);
    s["ModelDetail"] = detail;
  }
  s["RigMapping"] = rig_mapping(model);
  s["ModelMesh"] = model_mesh();
}

}  // namespace mien::http::schemas
