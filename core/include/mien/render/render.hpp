// Offscreen rendering with OpenGL 3.3 core, through OSMesa (default) or a surfaceless EGL
// context (same GL code; GPU hosts can use it). A Renderer owns one context and is used by one
// thread at a time; render from many threads with one Renderer each.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "mien/base/error.hpp"
#include "mien/media/image.hpp"
#include "mien/model/face_model.hpp"
#include "mien/model/scene.hpp"

namespace mien {

enum class ContextKind { osmesa, egl };
std::optional<ContextKind> parse_context_kind(std::string_view name);
std::string_view context_kind_name(ContextKind kind);

inline constexpr int kMinImageSize = 16;
inline constexpr int kMaxImageSize = 4096;
inline constexpr int kDefaultImageSize = 512;
// 4× is what llvmpipe offers (GL_MAX_SAMPLES) and hides stair-steps on the face's silhouette.
inline constexpr int kMsaaSamples = 4;

Status validate_image_size(int width, int height);

class Renderer {
 public:
  static Result<std::unique_ptr<Renderer>> create(std::shared_ptr<const FaceModel> model,
                                                  ContextKind kind = ContextKind::osmesa);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Draws already-deformed vertices (model.vertex_count() each).
  Result<Image> render(std::span<const glm::vec3> positions, std::span<const glm::vec3> normals, const Scene& scene,
                       int width, int height);
  // Deforms `parameters` into the renderer's own buffers, then draws.
  Result<Image> render_parameters(std::span<const double> parameters, const Scene& scene, int width, int height);

  // The camera's view-projection for an image of this size, seen from `view`: it frames everything
  // the head parameters can reach, so an animation never jumps.
  glm::mat4 view_projection(int width, int height, const CameraView& view = {}) const;

  std::string gl_renderer() const;  // e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  std::string gl_version() const;
  const FaceModel& model() const;

  struct State;

 private:
  explicit Renderer(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace mien
