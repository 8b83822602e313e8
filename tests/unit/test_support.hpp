// Shared fixtures for the tests: the default model (loaded once), paths, small geometry helpers.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "mien/model/expressions.hpp"
#include "mien/model/face_model.hpp"

namespace mien::test {

std::filesystem::path source_dir();
std::filesystem::path data_dir();
std::shared_ptr<const FaceModel> default_model();
// The default head itself, for tests that only read it.
inline const FaceModel& model() {
  return *default_model();
}
const ExpressionLibrary& default_expressions();
const ExpressionLibrary& default_visemes();

// Vertices of the named surface, as global indices.
std::vector<uint32_t> surface_vertices(const FaceModel& model, const std::string& surface);
ParameterValues with(const FaceModel& model, const NamedValues& values);

// The surface whose triangle a ray from `origin` along `direction` hits first, or "" for none.
std::string first_hit_surface(const FaceModel& model, const std::vector<glm::vec3>& positions, glm::vec3 origin,
                              glm::vec3 direction);

// How many edges of surface `piercing` pass through a triangle of surface `pierced` (the same
// surface for self-intersection); edges that only touch a triangle where points coincide don't count.
int surface_crossings(const FaceModel& model, const std::vector<glm::vec3>& positions, const std::string& piercing,
                      const std::string& pierced);

// A fresh empty directory under the system's temporary directory, removed with everything in it
// when the test process exits normally (a crashed test leaves its files to be looked at). ctest
// runs every test in a process of its own, so without this each run left gigabytes in /tmp.
std::filesystem::path temporary_directory(const std::string& name);

// A binary glTF with its JSON chunk changed by `edit` (the binary chunk as it was), for files a
// hostile client could send.
std::string edited_glb(const std::string& glb, const std::function<void(nlohmann::json&)>& edit);
// `glb`'s first material given a base-colour texture from `images[0]` with this `uri`.
std::string glb_with_image_uri(const std::string& glb, const std::string& uri);

}  // namespace mien::test
