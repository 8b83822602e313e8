#include "mien/model/scene.hpp"

#include <cmath>
#include <string>

#include "mien/model/parameters.hpp"

namespace mien {

std::optional<RenderMode> parse_render_mode(std::string_view name) {
  if (name == "wireframe") return RenderMode::wireframe;
  if (name == "flat") return RenderMode::flat;
  if (name == "smooth") return RenderMode::smooth;
  if (name == "textured") return RenderMode::textured;
  return std::nullopt;
}

std::string_view render_mode_name(RenderMode mode) {
  switch (mode) {
    case RenderMode::wireframe:
      return "wireframe";
    case RenderMode::flat:
      return "flat";
    case RenderMode::smooth:
      return "smooth";
    case RenderMode::textured:
      return "textured";
  }
  return "smooth";
}

Scene default_scene(const FaceModel& model) {
  Scene scene;
  scene.diffuse = model.skin_color;
  return scene;
}

Status validate_scene(const Scene& scene) {
  auto check_color = [](const char* name, glm::vec3 c) -> Status {
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(c[i]) || c[i] < 0.0f || c[i] > 1.0f)
        return Error{std::string(name) + ": component " + format_number(c[i]) + " is outside its range 0..1",
                     ErrorCode::invalid_input};
    return Status::success();
  };
  if (Status s = check_color("light.color", scene.light.color); !s.ok()) return s;
  if (Status s = check_color("diffuse", scene.diffuse); !s.ok()) return s;
  if (Status s = check_color("specular", scene.specular); !s.ok()) return s;
  if (Status s = check_color("background", scene.background); !s.ok()) return s;
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(scene.light.position[i]) || std::abs(scene.light.position[i]) > float(kMaxLightCoordinate))
      return Error{
          "light.position: component " + format_number(scene.light.position[i]) + " is outside its range -1000..1000",
          ErrorCode::invalid_input};
  if (!std::isfinite(scene.light.ambient) || scene.light.ambient < 0.0f || scene.light.ambient > 1.0f)
    return Error{"light.ambient: value " + format_number(scene.light.ambient) + " is outside its range 0..1",
                 ErrorCode::invalid_input};
  if (!std::isfinite(scene.camera.azimuth) || std::abs(scene.camera.azimuth) > float(kMaxCameraAzimuth))
    return Error{"camera.azimuth: value " + format_number(scene.camera.azimuth) + " is outside its range -180..180",
                 ErrorCode::invalid_input};
  if (!std::isfinite(scene.camera.elevation) || std::abs(scene.camera.elevation) > float(kMaxCameraElevation))
    return Error{"camera.elevation: value " + format_number(scene.camera.elevation) + " is outside its range -80..80",
                 ErrorCode::invalid_input};
  if (!std::isfinite(scene.camera.zoom) || scene.camera.zoom < float(kMinCameraZoom) ||
      scene.camera.zoom > float(kMaxCameraZoom))
    return Error{"camera.zoom: value " + format_number(scene.camera.zoom) + " is outside its range 0.25..4",
                 ErrorCode::invalid_input};
  if (!std::isfinite(scene.shininess) || scene.shininess < 1.0f || scene.shininess > 256.0f)
    return Error{"shininess: value " + format_number(scene.shininess) + " is outside its range 1..256",
                 ErrorCode::invalid_input};
  return Status::success();
}

}  // namespace mien
