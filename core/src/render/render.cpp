#include "mien/render/render.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>

#include "mien/model/camera_fit.hpp"
#include "mien/model/deform.hpp"
#include "render/gl_context.hpp"

namespace mien {
namespace {

// Wireframe lines are drawn on top of a depth-only pass pushed back by this polygon offset, so
// hidden lines are removed without the visible ones flickering.
constexpr float kWireframeOffsetFactor = 1.0f;
constexpr float kWireframeOffsetUnits = 1.0f;

const char* const kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec3 color;
uniform mat4 view_projection;
out vec3 world_position;
out vec3 world_normal;
out vec2 texcoord;
out vec3 vertex_color;
void main() {
  world_position = position;
  world_normal = normal;
  texcoord = uv;
  vertex_color = color;
  gl_Position = view_projection * vec4(position, 1.0);
}
)";

// Blinn-Phong with one point light. Lighting is two-sided: a normal facing away from the eye is
// flipped, so interior surfaces seen through the mouth are lit like the rest. Diffuse light wraps
// past the terminator by `wrap` per colour channel ((n·l + w) / (1 + w), Green's "wrap lighting",
// GPU Gems ch. 16): on skin, red wraps furthest, so the shadow's edge is soft and warm as light
// scattered under the skin makes it. The editor's shaders do the same (web/src/viewport.js).
// Lighting modes are compiled as separate programs (FLAT, TEXTURED defined or not) rather than
// branching on a uniform: llvmpipe runs both sides of a branch across a pixel block.
const char* const kFragmentShader = R"(
in vec3 world_position;
in vec3 world_normal;
in vec2 texcoord;
in vec3 vertex_color;
uniform vec3 camera_position;
uniform vec3 light_position;
uniform vec3 light_color;
uniform float ambient;
uniform vec3 base_color;
uniform vec3 specular_color;
uniform float shininess;
uniform vec3 wrap;
uniform float anisotropy;
uniform int use_texture;
uniform vec3 texture_tint;
uniform sampler2D color_map;
out vec4 fragment;
void main() {
#ifdef FLAT
  vec3 n = normalize(cross(dFdx(world_position), dFdy(world_position)));
#else
  vec3 n = normalize(world_normal);
#endif
  vec3 v = normalize(camera_position - world_position);
  if (dot(n, v) < 0.0) n = -n;
  vec3 l = normalize(light_position - world_position);
  vec3 h = normalize(l + v);
  vec3 albedo = base_color;
#ifdef TEXTURED
  if (use_texture == 1) albedo = texture(color_map, texcoord).rgb * texture_tint;
#endif
  albedo *= vertex_color;  // glTF COLOR_0: the default head's baked ambient occlusion
  float facing = dot(n, l);
  vec3 diffuse = clamp((vec3(facing) + wrap) / (1.0 + wrap), 0.0, 1.0);
  // Hair's highlight runs across its strands, which follow the texture's v (Kajiya and Kay: the
  // sine of the angle between the strand and h in place of n·h). The strand is ∂p/∂v, from the
  // screen derivatives of the position and the texture coordinates, up to a scale.
  float round_lobe = max(dot(n, h), 0.0);
  vec3 strand = dFdy(world_position) * dFdx(texcoord).x - dFdx(world_position) * dFdy(texcoord).x;
  strand -= n * dot(n, strand);
  float strand_length = length(strand);
  float strand_cos = strand_length > 1e-12 ? dot(strand, h) / strand_length : 1.0;
  float strand_lobe = strand_length > 1e-12 ? sqrt(max(1.0 - strand_cos * strand_cos, 0.0)) : round_lobe;
  float specular = facing > 0.0 ? pow(mix(round_lobe, strand_lobe, anisotropy), shininess) : 0.0;
  vec3 color = albedo * (ambient + diffuse * light_color) + specular_color * light_color * specular;
  fragment = vec4(clamp(color, 0.0, 1.0), 1.0);
}
)";

// Wireframe lines: the surface colour, lit flat toward the viewer, a little darker.
const char* const kLineFragmentShader = R"(#version 330 core
in vec3 world_position;
in vec3 world_normal;
in vec2 texcoord;
in vec3 vertex_color;
uniform vec3 base_color;
uniform vec3 light_color;
out vec4 fragment;
void main() {
  fragment = vec4(clamp(base_color * light_color * 0.95, 0.0, 1.0), 1.0);
}
)";

}  // namespace

struct Renderer::State {
  // A linked shader program and where its uniforms are (a member type: State is not in the
  // anonymous namespace, so what it holds cannot be either).
  struct Program {
    GLuint id = 0;
    std::map<std::string, GLint> uniforms;
  };
  std::shared_ptr<const FaceModel> model;
  std::unique_ptr<gl::Context> context;
  Program flat, smooth, textured, lines;
  const Program& lit_program(RenderMode mode) const {
    return mode == RenderMode::flat ? flat : mode == RenderMode::textured ? textured : smooth;
  }
  GLuint vao = 0, position_buffer = 0, normal_buffer = 0, uv_buffer = 0, color_buffer = 0, index_buffer = 0;
  std::vector<GLuint> surface_textures;  // per surface, 0 when untextured
  GLuint msaa_fbo = 0, msaa_color = 0, msaa_depth = 0, resolve_fbo = 0, resolve_color = 0;
  int fbo_width = 0, fbo_height = 0;
  std::shared_ptr<const FramingReaches> reaches;  // what the camera frames, per Framing
  // The last camera framed, for its view and size: framing measures every reachable point, and
  // consecutive frames (an animation, a session's edits) keep their view.
  struct FramedCamera {
    CameraView view{NAN, NAN};
    int width = 0, height = 0;
    CameraFit camera;
  } last_camera;
  std::vector<glm::vec3> positions, normals;  // render_parameters' own buffers
  DeformScratch deform_scratch;

  const gl::Api& gl() const { return context->api(); }

  ~State() {
    if (!context || !context->make_current().ok()) return;
    const gl::Api& g = gl();
    for (GLuint t : surface_textures)
      if (t) g.DeleteTextures(1, &t);
    GLuint buffers[] = {position_buffer, normal_buffer, uv_buffer, color_buffer, index_buffer};
    g.DeleteBuffers(5, buffers);
    g.DeleteVertexArrays(1, &vao);
    release_framebuffers();
    for (const Program* p : {&flat, &smooth, &textured})
      if (p->id) g.DeleteProgram(p->id);
    if (lines.id) g.DeleteProgram(lines.id);
  }

  void release_framebuffers() {
    const gl::Api& g = gl();
    if (msaa_fbo) g.DeleteFramebuffers(1, &msaa_fbo);
    if (resolve_fbo) g.DeleteFramebuffers(1, &resolve_fbo);
    GLuint renderbuffers[] = {msaa_color, msaa_depth, resolve_color};
    g.DeleteRenderbuffers(3, renderbuffers);
    msaa_fbo = resolve_fbo = msaa_color = msaa_depth = resolve_color = 0;
    fbo_width = fbo_height = 0;
  }

  Result<GLuint> compile(GLenum type, const char* source) {
    const gl::Api& g = gl();
    GLuint shader = g.CreateShader(type);
    g.ShaderSource(shader, 1, &source, nullptr);
    g.CompileShader(shader);
    GLint ok = 0;
    g.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      char log[2048];
      g.GetShaderInfoLog(shader, sizeof log, nullptr, log);
      g.DeleteShader(shader);
      return Error{std::string("shader compile failed: ") + log};
    }
    return shader;
  }

  Result<Program> link(const char* vertex, const char* fragment, std::initializer_list<const char*> uniform_names) {
    const gl::Api& g = gl();
    auto vs = compile(GL_VERTEX_SHADER, vertex);
    if (!vs.ok()) return vs.error();
    auto fs = compile(GL_FRAGMENT_SHADER, fragment);
    if (!fs.ok()) return fs.error();
    Program program;
    program.id = g.CreateProgram();
    g.AttachShader(program.id, *vs);
    g.AttachShader(program.id, *fs);
    g.LinkProgram(program.id);
    g.DeleteShader(*vs);
    g.DeleteShader(*fs);
    GLint ok = 0;
    g.GetProgramiv(program.id, GL_LINK_STATUS, &ok);
    if (!ok) {
      char log[2048];
      g.GetProgramInfoLog(program.id, sizeof log, nullptr, log);
      return Error{std::string("shader link failed: ") + log};
    }
    for (const char* name : uniform_names) program.uniforms[name] = g.GetUniformLocation(program.id, name);
    return program;
  }

  Status upload_static() {
    const gl::Api& g = gl();
    const FaceModel& m = *model;
    g.GenVertexArrays(1, &vao);
    g.BindVertexArray(vao);
    auto make_buffer = [&](GLuint& buffer, GLenum target, const void* data, size_t size, GLenum usage) {
      g.GenBuffers(1, &buffer);
      g.BindBuffer(target, buffer);
      g.BufferData(target, GLsizeiptr(size), data, usage);
    };
    make_buffer(position_buffer, GL_ARRAY_BUFFER, m.rest_positions.data(), m.vertex_count() * 12, GL_DYNAMIC_DRAW);
    g.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 12, nullptr);
    g.EnableVertexAttribArray(0);
    make_buffer(normal_buffer, GL_ARRAY_BUFFER, m.rest_normals.data(), m.vertex_count() * 12, GL_DYNAMIC_DRAW);
    g.VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 12, nullptr);
    g.EnableVertexAttribArray(1);
    make_buffer(uv_buffer, GL_ARRAY_BUFFER, m.uvs.data(), m.vertex_count() * 8, GL_STATIC_DRAW);
    g.VertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, 8, nullptr);
    g.EnableVertexAttribArray(2);
    const bool colored = m.vertex_colors.size() == m.vertex_count();  // else white
    const std::vector<glm::vec3> white(colored ? 0 : m.vertex_count(), glm::vec3(1.0f));
    make_buffer(color_buffer, GL_ARRAY_BUFFER, (colored ? m.vertex_colors : white).data(), m.vertex_count() * 12,
                GL_STATIC_DRAW);
    g.VertexAttribPointer(3, 3, GL_FLOAT, GL_FALSE, 12, nullptr);
    g.EnableVertexAttribArray(3);
    make_buffer(index_buffer, GL_ELEMENT_ARRAY_BUFFER, m.indices.data(), m.indices.size() * 4, GL_STATIC_DRAW);

    std::map<std::filesystem::path, GLuint> loaded;
    for (const Surface& surface : m.surfaces) {
      GLuint texture = 0;
      if (!surface.material.texture.empty()) {
        auto found = loaded.find(surface.material.texture);
        if (found != loaded.end()) {
          texture = found->second;
        } else {
          auto image = read_image(surface.material.texture);
          if (!image.ok()) return Error{"texture for surface '" + surface.name + "': " + image.error().message};
          g.GenTextures(1, &texture);
          g.BindTexture(GL_TEXTURE_2D, texture);
          g.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
          g.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, image->width, image->height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                       image->rgba.data());
          g.GenerateMipmap(GL_TEXTURE_2D);
          g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
          g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
          g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
          g.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
          loaded[surface.material.texture] = texture;
        }
      }
      surface_textures.push_back(texture);
    }
    return Status::success();
  }

  Status ensure_framebuffers(int width, int height) {
    if (width == fbo_width && height == fbo_height) return Status::success();
    const gl::Api& g = gl();
    release_framebuffers();
    g.GenFramebuffers(1, &msaa_fbo);
    g.BindFramebuffer(GL_FRAMEBUFFER, msaa_fbo);
    GLuint renderbuffers[2];
    g.GenRenderbuffers(2, renderbuffers);
    msaa_color = renderbuffers[0];
    msaa_depth = renderbuffers[1];
    g.BindRenderbuffer(GL_RENDERBUFFER, msaa_color);
    g.RenderbufferStorageMultisample(GL_RENDERBUFFER, kMsaaSamples, GL_RGBA8, width, height);
    g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, msaa_color);
    g.BindRenderbuffer(GL_RENDERBUFFER, msaa_depth);
    g.RenderbufferStorageMultisample(GL_RENDERBUFFER, kMsaaSamples, GL_DEPTH_COMPONENT24, width, height);
    g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, msaa_depth);
    if (g.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      return Error{"the multisampled framebuffer is incomplete"};
    g.GenFramebuffers(1, &resolve_fbo);
    g.BindFramebuffer(GL_FRAMEBUFFER, resolve_fbo);
    g.GenRenderbuffers(1, &resolve_color);
    g.BindRenderbuffer(GL_RENDERBUFFER, resolve_color);
    g.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
    g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolve_color);
    if (g.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      return Error{"the resolve framebuffer is incomplete"};
    fbo_width = width;
    fbo_height = height;
    return Status::success();
  }

  glm::vec3 surface_color(const Surface& surface, const Scene& scene) const {
    if (!surface.material.skin_tinted) return surface.material.base_color;
    return scene.diffuse * surface.material.base_color / glm::max(model->skin_color, glm::vec3(1e-3f));
  }
  glm::vec3 texture_tint(const Surface& surface, const Scene& scene) const {
    if (!surface.material.skin_tinted) return glm::vec3(1.0f);
    return scene.diffuse / glm::max(model->skin_color, glm::vec3(1e-3f));
  }
};

Renderer::Renderer(std::unique_ptr<State> state) : state_(std::move(state)) {}
Renderer::~Renderer() = default;

const FaceModel& Renderer::model() const {
  return *state_->model;
}

Result<std::unique_ptr<Renderer>> Renderer::create(std::shared_ptr<const FaceModel> model, ContextKind kind) {
  if (!model) return Error{"renderer: no model"};
  auto state = std::make_unique<State>();
  state->model = std::move(model);
  auto context = gl::Context::create(kind);
  if (!context.ok()) return context.error();
  state->context = std::move(context).value();
  for (auto [program, defines] : {std::pair{&state->flat, "#define FLAT\n"}, std::pair{&state->smooth, ""},
                                  std::pair{&state->textured, "#define TEXTURED\n"}}) {
    const std::string fragment = std::string("#version 330 core\n") + defines + kFragmentShader;
    auto lit =
        state->link(kVertexShader, fragment.c_str(),
                    {"view_projection", "camera_position", "light_position", "light_color", "ambient", "base_color",
                     "specular_color", "shininess", "wrap", "anisotropy", "use_texture", "texture_tint", "color_map"});
    if (!lit.ok()) return lit.error();
    *program = std::move(lit).value();
  }
  auto lines = state->link(kVertexShader, kLineFragmentShader, {"view_projection", "base_color", "light_color"});
  if (!lines.ok()) return lines.error();
  state->lines = std::move(lines).value();
  if (Status s = state->upload_static(); !s.ok()) return s.error();
  state->reaches = framing_reaches(*state->model);
  state->positions.resize(state->model->vertex_count());
  state->normals.resize(state->model->vertex_count());
  return std::unique_ptr<Renderer>(new Renderer(std::move(state)));
}

glm::mat4 Renderer::view_projection(int width, int height, const CameraView& view) const {
  return fit_camera((*state_->reaches)[view.framing], view, width, height).view_projection;
}

std::string Renderer::gl_renderer() const {
  if (!state_->context->make_current().ok()) return "";
  return reinterpret_cast<const char*>(state_->gl().GetString(GL_RENDERER));
}

std::string Renderer::gl_version() const {
  if (!state_->context->make_current().ok()) return "";
  return reinterpret_cast<const char*>(state_->gl().GetString(GL_VERSION));
}

Result<Image> Renderer::render_parameters(std::span<const double> parameters, const Scene& scene, int width,
                                          int height) {
  if (Status s = deform_into(*state_->model, parameters, state_->positions, state_->normals, state_->deform_scratch);
      !s.ok())
    return s.error();
  return render(state_->positions, state_->normals, scene, width, height);
}

Result<Image> Renderer::render(std::span<const glm::vec3> positions, std::span<const glm::vec3> normals,
                               const Scene& scene, int width, int height) {
  State& s = *state_;
  const FaceModel& m = *s.model;
  if (positions.size() != m.vertex_count() || normals.size() != m.vertex_count())
    return Error{"render: expected " + std::to_string(m.vertex_count()) + " positions and normals"};
  if (Status v = validate_image_size(width, height); !v.ok()) return v.error();
  if (Status v = validate_scene(scene); !v.ok()) return v.error();
  if (Status c = s.context->make_current(); !c.ok()) return c.error();
  if (Status f = s.ensure_framebuffers(width, height); !f.ok()) return f.error();
  const gl::Api& g = s.gl();

  g.BindBuffer(GL_ARRAY_BUFFER, s.position_buffer);
  g.BufferSubData(GL_ARRAY_BUFFER, 0, GLsizeiptr(positions.size_bytes()), positions.data());
  g.BindBuffer(GL_ARRAY_BUFFER, s.normal_buffer);
  g.BufferSubData(GL_ARRAY_BUFFER, 0, GLsizeiptr(normals.size_bytes()), normals.data());

  g.BindFramebuffer(GL_FRAMEBUFFER, s.msaa_fbo);
  g.Viewport(0, 0, width, height);
  if (scene.transparent)
    g.ClearColor(0, 0, 0, 0);
  else
    g.ClearColor(scene.background.r, scene.background.g, scene.background.b, 1.0f);
  g.Enable(GL_DEPTH_TEST);
  g.DepthFunc(GL_LEQUAL);
  g.DepthMask(GL_TRUE);
  g.Enable(GL_MULTISAMPLE);
  g.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  g.BindVertexArray(s.vao);

  State::FramedCamera& last = s.last_camera;
  if (last.view.azimuth != scene.camera.azimuth || last.view.elevation != scene.camera.elevation ||
      last.view.framing != scene.camera.framing || last.view.zoom != scene.camera.zoom || last.width != width ||
      last.height != height)
    last = {scene.camera, width, height, fit_camera((*s.reaches)[scene.camera.framing], scene.camera, width, height)};
  const CameraFit& camera = last.camera;
  auto draw_surfaces = [&](const State::Program& program, bool lit) {
    g.UseProgram(program.id);
    g.UniformMatrix4fv(program.uniforms.at("view_projection"), 1, GL_FALSE, glm::value_ptr(camera.view_projection));
    g.Uniform3fv(program.uniforms.at("light_color"), 1, glm::value_ptr(scene.light.color));
    if (lit) {
      g.Uniform3fv(program.uniforms.at("camera_position"), 1, glm::value_ptr(camera.position));
      g.Uniform3fv(program.uniforms.at("light_position"), 1, glm::value_ptr(scene.light.position));
      g.Uniform1f(program.uniforms.at("ambient"), scene.light.ambient);
      g.Uniform1i(program.uniforms.at("color_map"), 0);
      g.ActiveTexture(GL_TEXTURE0);
    }
    for (size_t i = 0; i < m.surfaces.size(); ++i) {
      const Surface& surface = m.surfaces[i];
      g.Uniform3fv(program.uniforms.at("base_color"), 1, glm::value_ptr(s.surface_color(surface, scene)));
      if (lit) {
        const glm::vec3 specular = scene.specular * surface.material.specular_scale;
        g.Uniform3fv(program.uniforms.at("specular_color"), 1, glm::value_ptr(specular));
        g.Uniform1f(program.uniforms.at("shininess"), std::min(scene.shininess * surface.material.gloss, 1024.0f));
        g.Uniform3fv(program.uniforms.at("wrap"), 1, glm::value_ptr(surface.material.wrap));
        g.Uniform1f(program.uniforms.at("anisotropy"), surface.material.anisotropy);
        const bool textured = scene.mode == RenderMode::textured && s.surface_textures[i] != 0;
        g.Uniform1i(program.uniforms.at("use_texture"), textured ? 1 : 0);
        g.Uniform3fv(program.uniforms.at("texture_tint"), 1, glm::value_ptr(s.texture_tint(surface, scene)));
        g.BindTexture(GL_TEXTURE_2D, textured ? s.surface_textures[i] : 0);
      }
      // Culling back faces halves what llvmpipe rasterises for the closed surfaces.
      if (surface.material.double_sided)
        g.Disable(GL_CULL_FACE);
      else
        g.Enable(GL_CULL_FACE);
      g.DrawElements(GL_TRIANGLES, GLsizei(surface.index_count), GL_UNSIGNED_INT,
                     reinterpret_cast<const void*>(uintptr_t(surface.first_index) * sizeof(uint32_t)));
    }
  };

  if (scene.mode == RenderMode::wireframe) {
    // Depth only, pushed back; then the lines with the depth test: hidden-line removal.
    g.ColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    g.Enable(GL_POLYGON_OFFSET_FILL);
    g.PolygonOffset(kWireframeOffsetFactor, kWireframeOffsetUnits);
    draw_surfaces(s.lines, false);
    g.Disable(GL_POLYGON_OFFSET_FILL);
    g.ColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    g.PolygonMode(GL_FRONT_AND_BACK, GL_LINE);
    draw_surfaces(s.lines, false);
    g.PolygonMode(GL_FRONT_AND_BACK, GL_FILL);
  } else {
    draw_surfaces(s.lit_program(scene.mode), true);
  }

  g.BindFramebuffer(GL_READ_FRAMEBUFFER, s.msaa_fbo);
  g.BindFramebuffer(GL_DRAW_FRAMEBUFFER, s.resolve_fbo);
  g.BlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  g.BindFramebuffer(GL_READ_FRAMEBUFFER, s.resolve_fbo);
  g.ReadBuffer(GL_COLOR_ATTACHMENT0);
  g.PixelStorei(GL_PACK_ALIGNMENT, 1);
  Image image;
  image.width = width;
  image.height = height;
  image.rgba.resize(size_t(width) * size_t(height) * 4);
  g.ReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, image.rgba.data());
  if (GLenum error = g.GetError(); error != GL_NO_ERROR)
    return Error{"OpenGL error " + std::to_string(error) + " while rendering"};

  // GL's rows run bottom-up; images run top-down. A transparent background leaves colours
  // premultiplied by coverage at the silhouette; images carry straight alpha.
  const size_t row = size_t(width) * 4;
  for (int y = 0; y < height / 2; ++y)
    std::swap_ranges(&image.rgba[size_t(y) * row], &image.rgba[size_t(y) * row] + row,
                     &image.rgba[size_t(height - 1 - y) * row]);
  if (scene.transparent) {
    for (size_t i = 0; i < image.rgba.size(); i += 4) {
      const int a = image.rgba[i + 3];
      if (a == 0 || a == 255) continue;
      for (int c = 0; c < 3; ++c)
        image.rgba[i + size_t(c)] = uint8_t(std::min(255, (image.rgba[i + size_t(c)] * 255 + a / 2) / a));
    }
  }
  return image;
}

std::optional<ContextKind> parse_context_kind(std::string_view name) {
  if (name == "osmesa") return ContextKind::osmesa;
  if (name == "egl") return ContextKind::egl;
  return std::nullopt;
}

std::string_view context_kind_name(ContextKind kind) {
  return kind == ContextKind::egl ? "egl" : "osmesa";
}

Status validate_image_size(int width, int height) {
  for (auto [name, value] : {std::pair{"width", width}, std::pair{"height", height}})
    if (value < kMinImageSize || value > kMaxImageSize)
      return Error{std::string(name) + ": value " + std::to_string(value) + " is outside its range " +
                       std::to_string(kMinImageSize) + ".." + std::to_string(kMaxImageSize),
                   ErrorCode::invalid_input};
  return Status::success();
}

}  // namespace mien
