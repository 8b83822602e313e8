// What a frame is drawn with besides the face: the drawing mode, the light, the material
// colours and the background. Plain data, shared by the renderer, animations (which key the
// light) and sessions, so none of those needs the renderer to know what a scene is.
#pragma once

#include <optional>
#include <string_view>

#include <glm/vec3.hpp>

#include "mien/base/error.hpp"
#include "mien/model/face_model.hpp"

namespace mien {

enum class RenderMode { wireframe, flat, smooth, textured };
std::optional<RenderMode> parse_render_mode(std::string_view name);
std::string_view render_mode_name(RenderMode mode);

// Light positions are bounded (centimetres, model space): far past the camera, never absurd.
inline constexpr double kMaxLightCoordinate = 1000.0;
inline constexpr double kMinShininess = 1.0, kMaxShininess = 256.0;

struct Light {
  glm::vec3 position{25.0f, 30.0f, 70.0f};  // model space, centimetres
  glm::vec3 color{1.0f, 1.0f, 1.0f};
  float ambient = 0.28f;
};

// The camera orbits the framed head, always looking at its centre: azimuth turns it about the
// vertical axis (+ toward the subject's left, 90 is a profile from the left), elevation raises it
// (+ from above, − from below the chin). 0, 0 is the front view. Elevation stops short of the
// poles, where "up" would be undefined. Framing says how close it stands (mien/model/framing.hpp);
// zoom scales what it shows about that: 2 shows half as much (the camera comes in, never past the
// nearest point the framing can reach), 0.5 twice as much.
inline constexpr double kMaxCameraAzimuth = 180.0, kMaxCameraElevation = 80.0;
inline constexpr double kMinCameraZoom = 0.25, kMaxCameraZoom = 4.0;

struct CameraView {
  float azimuth = 0.0f;    // degrees
  float elevation = 0.0f;  // degrees
  Framing framing = Framing::bust;
  float zoom = 1.0f;
};

struct Scene {
  RenderMode mode = RenderMode::smooth;
  CameraView camera;
  Light light;
  glm::vec3 diffuse{0.87f, 0.66f, 0.55f};  // the skin's colour; skin-toned surfaces follow it
  glm::vec3 specular{0.35f, 0.35f, 0.35f};
  float shininess = 24.0f;
  glm::vec3 background{0.16f, 0.17f, 0.19f};
  bool transparent = false;
};

// The scene a new session starts with: the asset's own skin colour as diffuse.
Scene default_scene(const FaceModel& model);
// "scene.shininess: value 0 is outside its range 1..256" and friends.
Status validate_scene(const Scene& scene);

}  // namespace mien
