// A 512×512 smooth render with readback, against a bare GL program that draws the same
// triangles into the same kind of target (4× MSAA, resolve, glReadPixels) with a trivial
// shader and one draw call. Target: Mien's frame ≤ 1.5× the bare one. Also: encode time per
// image format, and OpenImageIO's default PNG settings against ours.
#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <vector>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "mien/model/deform.hpp"
#include "mien/render/render.hpp"
#include "render/gl_context.hpp"

namespace {

using namespace mien;
constexpr int kSize = 512;

DeformedMesh busy_mesh() {
  const auto model = bench::default_model();
  return *deform(*model, bench::busy_pose(*model));
}

void BM_RenderSmooth(benchmark::State& state) {
  auto renderer = Renderer::create(bench::default_model());
  if (!renderer.ok()) throw std::runtime_error(renderer.error().message);
  const DeformedMesh mesh = busy_mesh();
  Scene scene = default_scene(*bench::default_model());
  scene.mode = RenderMode::smooth;
  for (auto _ : state) {
    auto image = (*renderer)->render(mesh.positions, mesh.normals, scene, kSize, kSize);
    benchmark::DoNotOptimize(image);
  }
}

// The bare program: no per-surface state, no lighting, positions only, one draw.
class BareProgram {
 public:
  explicit BareProgram(bool cull_back_faces) {
    // Mien's own camera, so that both programs rasterise the same pixels (before this context
    // exists: a Renderer makes its own context current).
    const glm::mat4 camera = (*Renderer::create(bench::default_model()))->view_projection(kSize, kSize);
    auto context = gl::Context::create(ContextKind::osmesa);
    if (!context.ok()) throw std::runtime_error(context.error().message);
    context_ = std::move(context).value();
    const gl::Api& g = context_->api();
    model_ = bench::default_model();
    mesh_ = busy_mesh();
    const char* vs =
        "#version 330 core\nlayout(location=0) in vec3 p;\nuniform mat4 m;\nvoid main(){gl_Position=m*vec4(p,1);}";
    const char* fs = "#version 330 core\nout vec4 c;\nvoid main(){c=vec4(1.0);}";
    GLuint program = g.CreateProgram();
    for (auto [type, source] : {std::pair{GL_VERTEX_SHADER, vs}, std::pair{GL_FRAGMENT_SHADER, fs}}) {
      GLuint shader = g.CreateShader(GLenum(type));
      g.ShaderSource(shader, 1, &source, nullptr);
      g.CompileShader(shader);
      g.AttachShader(program, shader);
    }
    g.LinkProgram(program);
    g.UseProgram(program);
    g.UniformMatrix4fv(g.GetUniformLocation(program, "m"), 1, GL_FALSE, &camera[0][0]);
    GLuint vao;
    g.GenVertexArrays(1, &vao);
    g.BindVertexArray(vao);
    g.GenBuffers(2, buffers_);
    g.BindBuffer(GL_ARRAY_BUFFER, buffers_[0]);
    g.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(mesh_.positions.size() * 12), mesh_.positions.data(), GL_DYNAMIC_DRAW);
    g.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 12, nullptr);
    g.EnableVertexAttribArray(0);
    g.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, buffers_[1]);
    g.BufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(model_->indices.size() * 4), model_->indices.data(),
                 GL_STATIC_DRAW);
    GLuint rb[3];
    g.GenFramebuffers(2, fbo_);
    g.GenRenderbuffers(3, rb);
    g.BindFramebuffer(GL_FRAMEBUFFER, fbo_[0]);
    g.BindRenderbuffer(GL_RENDERBUFFER, rb[0]);
    g.RenderbufferStorageMultisample(GL_RENDERBUFFER, kMsaaSamples, GL_RGBA8, kSize, kSize);
    g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[0]);
    g.BindRenderbuffer(GL_RENDERBUFFER, rb[1]);
    g.RenderbufferStorageMultisample(GL_RENDERBUFFER, kMsaaSamples, GL_DEPTH_COMPONENT24, kSize, kSize);
    g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb[1]);
    g.BindFramebuffer(GL_FRAMEBUFFER, fbo_[1]);
    g.BindRenderbuffer(GL_RENDERBUFFER, rb[2]);
    g.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, kSize, kSize);
    g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[2]);
    g.Enable(GL_DEPTH_TEST);
    if (cull_back_faces) g.Enable(GL_CULL_FACE);
    pixels_.resize(size_t(kSize) * kSize * 4);
  }

  void frame() {
    if (!context_->make_current().ok()) throw std::runtime_error("bare context");
    const gl::Api& g = context_->api();
    g.BindFramebuffer(GL_FRAMEBUFFER, fbo_[0]);
    g.Viewport(0, 0, kSize, kSize);
    g.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    g.BindBuffer(GL_ARRAY_BUFFER, buffers_[0]);
    g.BufferSubData(GL_ARRAY_BUFFER, 0, GLsizeiptr(mesh_.positions.size() * 12), mesh_.positions.data());
    g.DrawElements(GL_TRIANGLES, GLsizei(model_->indices.size()), GL_UNSIGNED_INT, nullptr);
    g.BindFramebuffer(GL_READ_FRAMEBUFFER, fbo_[0]);
    g.BindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo_[1]);
    g.BlitFramebuffer(0, 0, kSize, kSize, 0, 0, kSize, kSize, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    g.BindFramebuffer(GL_READ_FRAMEBUFFER, fbo_[1]);
    g.ReadPixels(0, 0, kSize, kSize, GL_RGBA, GL_UNSIGNED_BYTE, pixels_.data());
    benchmark::DoNotOptimize(pixels_.data());
  }

 private:
  std::unique_ptr<gl::Context> context_;
  std::shared_ptr<const FaceModel> model_;
  DeformedMesh mesh_;
  GLuint buffers_[2] = {}, fbo_[2] = {};
  std::vector<uint8_t> pixels_;
};

void bare_gl(benchmark::State& state, bool cull_back_faces) {
  BareProgram bare(cull_back_faces);
  for (auto _ : state) bare.frame();
}

// The ratio itself: Mien's frame and both bare frames in turn, so that the neighbours' load on
// this shared machine falls on all three alike.
void BM_RenderRatioInterleaved(benchmark::State& state) {
  auto renderer = Renderer::create(bench::default_model());
  if (!renderer.ok()) throw std::runtime_error(renderer.error().message);
  const DeformedMesh mesh = busy_mesh();
  Scene scene = default_scene(*bench::default_model());
  scene.mode = RenderMode::smooth;
  BareProgram bare(false), bare_culled(true);
  using Clock = std::chrono::steady_clock;
  Clock::duration mien{}, plain{}, culled{};
  for (auto _ : state) {
    auto t0 = Clock::now();
    auto image = (*renderer)->render(mesh.positions, mesh.normals, scene, kSize, kSize);
    benchmark::DoNotOptimize(image);
    auto t1 = Clock::now();
    bare.frame();
    auto t2 = Clock::now();
    bare_culled.frame();
    auto t3 = Clock::now();
    mien += t1 - t0, plain += t2 - t1, culled += t3 - t2;
  }
  const double n = double(state.iterations());
  auto ms = [&](Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count() / n; };
  state.counters["mien_ms"] = ms(mien);
  state.counters["bare_ms"] = ms(plain);
  state.counters["bare_culled_ms"] = ms(culled);
  state.counters["ratio"] = ms(mien) / ms(plain);
  state.counters["ratio_culled"] = ms(mien) / ms(culled);
}

void BM_BareGl(benchmark::State& state) {
  bare_gl(state, false);
}
// The same with back faces culled, as Mien culls every surface but the ears and mouth cavity:
// what is left is Mien's shading and per-surface draws.
void BM_BareGlCulled(benchmark::State& state) {
  bare_gl(state, true);
}

Image frame() {
  static const Image image = [] {
    auto renderer = Renderer::create(bench::default_model());
    return *(*renderer)->render_parameters(bench::busy_pose(*bench::default_model()),
                                           default_scene(*bench::default_model()), kSize, kSize);
  }();
  return image;
}

void BM_Encode(benchmark::State& state) {
  const auto format = ImageFormat(state.range(0));
  const Image image = frame();
  size_t bytes = 0;
  for (auto _ : state) {
    auto encoded = encode_image(image, format);
    bytes = encoded->size();
    benchmark::DoNotOptimize(encoded);
  }
  state.SetLabel(std::string(image_format_name(format)));
  state.counters["bytes"] = double(bytes);
}

// What GET …/frame.png?width=512&height=512 does for a new session, in process: deform the
// neutral face, render it in the default scene, encode the PNG. bench/http/frames.mjs compares
// the same frame over fresh HTTP connections with this.
void BM_SessionFramePng512(benchmark::State& state) {
  const auto model = bench::default_model();
  auto renderer = Renderer::create(model);
  if (!renderer.ok()) throw std::runtime_error(renderer.error().message);
  const ParameterValues neutral = default_parameters(*model);
  const Scene scene = default_scene(*model);
  std::vector<double> ms;  // per frame, for the percentiles HTTP latencies compare with
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto image = (*renderer)->render_parameters(neutral, scene, kSize, kSize);
    auto png = encode_image(*image, ImageFormat::png);
    benchmark::DoNotOptimize(png);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  state.counters["p50_ms"] = ms[ms.size() / 2];
  state.counters["p95_ms"] = ms[std::min(ms.size() - 1, ms.size() * 95 / 100)];
}

// PNG with OpenImageIO's defaults, for comparison with kPngCompressionLevel and no filter.
void BM_EncodePngOiioDefaults(benchmark::State& state) {
  const Image image = frame();
  size_t bytes = 0;
  for (auto _ : state) {
    std::vector<unsigned char> out;
    OIIO::Filesystem::IOVecOutput proxy(out);
    auto writer = OIIO::ImageOutput::create("frame.png", &proxy);
    OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::UINT8);
    writer->open("frame.png", spec);
    writer->write_image(OIIO::TypeDesc::UINT8, image.rgba.data());
    writer->close();
    bytes = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["bytes"] = double(bytes);
}

}  // namespace

BENCHMARK(BM_RenderSmooth)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_BareGl)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_BareGlCulled)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_RenderRatioInterleaved)->Unit(benchmark::kMillisecond)->MinTime(4.0)->UseRealTime();
BENCHMARK(BM_Encode)->DenseRange(int(ImageFormat::png), int(ImageFormat::tiff))->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EncodePngOiioDefaults)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SessionFramePng512)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();
BENCHMARK_MAIN();
