#include "mien/model/camera_fit.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "mien/model/deform.hpp"
#include "mien/model/face_model.hpp"
#include "mien/model/parameters.hpp"

namespace mien {
namespace {

// The grid (cm) the reachable points are first kept on: far finer than the framing margin.
constexpr float kReachGrid = 0.25f;
// Directions the outermost points are kept along: the six axes (so a front, side or top view
// fits exactly what it would fit with every point) and a Fibonacci sphere between them.
constexpr int kReachDirections = 250;

std::vector<glm::vec3> outermost_points(const std::vector<glm::vec3>& points) {
  if (points.empty()) return {};
  std::vector<glm::vec3> directions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const float golden = float(M_PI) * (3.0f - std::sqrt(5.0f));
  for (int i = 0; i < kReachDirections; ++i) {
    const float y = 1.0f - 2.0f * (float(i) + 0.5f) / float(kReachDirections);
    const float r = std::sqrt(std::max(0.0f, 1.0f - y * y));
    directions.push_back({r * std::cos(golden * float(i)), y, r * std::sin(golden * float(i))});
  }
  std::set<size_t> kept;
  for (const glm::vec3& d : directions) {
    size_t best = 0;
    for (size_t i = 1; i < points.size(); ++i)
      if (glm::dot(points[i], d) > glm::dot(points[best], d)) best = i;
    kept.insert(best);
  }
  std::vector<glm::vec3> out;
  for (size_t i : kept) out.push_back(points[i]);
  return out;
}

std::array<FramingReach, 3> reachable_points(const FaceModel& model) {
  const std::vector<size_t> turning = model.head_turning_parameters();
  std::array<FramingReach, 3> reaches;
  std::array<std::set<std::array<int, 3>>, 3> seen;
  auto add = [&](Framing framing, const DeformedMesh& mesh) {
    FramingReach& reach = reaches[size_t(framing)];
    for (uint32_t v : model.framed(framing).vertices) {
      const glm::vec3 p = mesh.positions[v];
      reach.min = glm::min(reach.min, p);
      reach.max = glm::max(reach.max, p);
      const glm::vec3 cell = glm::round(p / kReachGrid);
      if (seen[size_t(framing)].insert({int(cell.x), int(cell.y), int(cell.z)}).second) reach.points.push_back(p);
    }
  };
  size_t combinations = 1;
  for (size_t i = 0; i < turning.size() && i < 6; ++i) combinations *= 3;
  const ParameterValues rest = default_parameters(model);
  ParameterValues values = rest;
  for (size_t c = 0; c < combinations; ++c) {
    size_t code = c;
    for (size_t i = 0; i < turning.size() && i < 6; ++i, code /= 3) {
      const Parameter& p = model.parameters[turning[i]];
      values[turning[i]] = code % 3 == 0 ? p.default_value : (code % 3 == 1 ? p.min : p.max);
    }
    auto mesh = deform(model, values);
    if (!mesh.ok()) continue;
    add(Framing::bust, *mesh);
    if (c > 0) continue;
    add(Framing::head, *mesh);
    add(Framing::face, *mesh);
  }
  for (size_t p = 0; p < model.parameters.size(); ++p) {
    if (std::find(turning.begin(), turning.end(), p) != turning.end()) continue;
    for (const double extreme : {model.parameters[p].min, model.parameters[p].max}) {
      values = rest;
      values[p] = extreme;
      if (auto mesh = deform(model, values); mesh.ok()) {
        add(Framing::head, *mesh);
        add(Framing::face, *mesh);
      }
    }
  }
  for (FramingReach& reach : reaches) reach.points = outermost_points(reach.points);
  return reaches;
}

}  // namespace

std::shared_ptr<const FramingReaches> framing_reaches(const FaceModel& model) {
  return model.derived.get<FramingReaches>(
      [&] { return std::make_shared<const FramingReaches>(FramingReaches{reachable_points(model)}); });
}

CameraFit fit_camera(const FramingReach& reach, const CameraView& view, int width, int height) {
  const glm::vec3 center = 0.5f * (reach.min + reach.max);
  const float azimuth = glm::radians(view.azimuth), elevation = glm::radians(view.elevation);
  const glm::vec3 toward_camera(std::sin(azimuth) * std::cos(elevation), std::sin(elevation),
                                std::cos(azimuth) * std::cos(elevation));
  // The reachable points as the camera sees them: in the camera's axes, about the centre.
  const glm::mat3 orientation(glm::lookAt(toward_camera, glm::vec3(0.0f), glm::vec3(0, 1, 0)));
  glm::vec3 seen(0.0f);
  float front = 0.0f;
  for (const glm::vec3& p : reach.points) {
    const glm::vec3 q = orientation * (p - center);
    seen = glm::max(seen, glm::abs(q));
    front = std::max(front, q.z);
  }
  const float aspect = float(width) / float(height);
  // Fit the reach's width and height as seen (not a bounding sphere, which wastes room).
  const float radius = std::max(seen.y, seen.x / aspect) * framing_margin(view.framing);
  // The field of view applies to the narrower side, so the sphere fits either way.
  const float fov = glm::radians(kFieldOfViewDegrees);
  const float fovy = aspect < 1.0f ? 2.0f * std::atan(std::tan(fov * 0.5f) / aspect) : fov;
  // Measured from the reach's nearest point, which is nearer the camera than the centre; zoom
  // divides that gap, so the camera never enters what it frames.
  const float gap = radius / std::tan(fov * 0.5f) / view.zoom;
  const float distance = gap + front;
  const float depth = std::max(radius, seen.z) * 1.2f;
  const glm::vec3 eye = center + toward_camera * distance;
  const glm::mat4 camera_view = glm::lookAt(eye, center, glm::vec3(0, 1, 0));
  const float near = std::max(distance - depth, 0.5f * gap);
  const glm::mat4 projection = glm::perspective(fovy, aspect, near, distance + depth);
  return {projection * camera_view, eye};
}

}  // namespace mien
