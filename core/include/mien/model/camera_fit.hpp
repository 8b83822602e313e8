// Where the camera stands for a framing and a view: it looks at the centre of what the framing
// can reach and stands back until all of it fits. The server's renderer and the editor's WebGL
// view fit the same points the same way (GET /models/{id} serves them), so both show one picture.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "mien/model/framing.hpp"
#include "mien/model/scene.hpp"

namespace mien {

struct FaceModel;

// Vertical field of view. Narrow, like a portrait lens, so the face is not distorted.
inline constexpr float kFieldOfViewDegrees = 22.0f;

// Extra room around what a framing reaches: a little for the bust and the head, whose reach
// already holds every turn; more for the face, so the brows and the chin do not touch the edge.
constexpr float framing_margin(Framing framing) {
  return framing == Framing::face ? 1.16f : 1.08f;
}

// What one framing's camera keeps in the picture: the outermost of the points its vertices can
// reach along each of a few hundred directions (a fit only ever asks for the outermost point
// along its own axes), and their bounding box, whose centre the camera looks at.
struct FramingReach {
  glm::vec3 min{INFINITY}, max{-INFINITY};
  std::vector<glm::vec3> points;
};

struct FramingReaches {
  std::array<FramingReach, 3> of;  // by Framing
  const FramingReach& operator[](Framing f) const { return of[size_t(f)]; }
};
// Derived once per model and kept with it (FaceModel::derived). The bust: every combination of the extremes of the
// parameters that turn the outermost turning joint, so one fixed camera frames every pose and an animation never jumps.
// The head and face: close-ups at rest and at each other parameter's extremes one at a time, but not under the head
// turns, which leave a close-up as they do on film.
std::shared_ptr<const FramingReaches> framing_reaches(const FaceModel& model);

struct CameraFit {
  glm::mat4 view_projection;
  glm::vec3 position;
};
// The camera of `view` (azimuth, elevation, zoom) for a width × height picture of `reach`.
CameraFit fit_camera(const FramingReach& reach, const CameraView& view, int width, int height);

}  // namespace mien
