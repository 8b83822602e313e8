#include "render/gl_context.hpp"

#include <mutex>

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/osmesa.h>

#include "base/shared_library.hpp"

namespace mien::gl {
namespace {

// Mesa's libraries are opened when the first context is made (base/shared_library.hpp): they
// bring libLLVM, the largest part of every start of `mien` while they were linked.
#define MIEN_OSMESA_FUNCTIONS(X) \
  X(OSMesaCreateContextAttribs)  \
  X(OSMesaDestroyContext)        \
  X(OSMesaMakeCurrent)           \
  X(OSMesaGetProcAddress)
#define MIEN_EGL_FUNCTIONS(X) \
  X(eglGetProcAddress)        \
  X(eglInitialize)            \
  X(eglBindAPI)               \
  X(eglChooseConfig)          \
  X(eglCreateContext)         \
  X(eglDestroyContext)        \
  X(eglMakeCurrent)
MIEN_LIBRARY_TABLE(OsmesaApi, MIEN_OSMESA_FUNCTIONS);
MIEN_LIBRARY_TABLE(EglApi, MIEN_EGL_FUNCTIONS);

const Result<const OsmesaApi*>& osmesa_library() {
  return base::load_library<OsmesaApi>("libOSMesa.so.8", "rendering with OSMesa");
}
const Result<const EglApi*>& egl_library() {
  return base::load_library<EglApi>("libEGL.so.1", "rendering with EGL");
}
// (Called only on contexts that were made, so after their library loaded.)
const OsmesaApi& osmesa() {
  return **osmesa_library();
}
const EglApi& egl() {
  return **egl_library();
}

// The context this thread made current last. OSMesa and EGL share Mesa's GL dispatch but each
// remembers only its own current context and skips a make-current of the one it thinks is
// current; so switching from one API's context to another's releases the old one through its
// own API first. Per thread because GL's own notion of "current" is per thread.
thread_local Context* current_context = nullptr;

void switch_away_from_current(Context* next) {
  if (current_context != nullptr && current_context != next) current_context->release();
  current_context = nullptr;
}

template <class GetProc>
Status load_api(Api& api, GetProc get_proc) {
#define MIEN_GL_LOAD(type, name)                           \
  api.name = reinterpret_cast<type>(get_proc("gl" #name)); \
  if (api.name == nullptr) return Error{"OpenGL function gl" #name " is missing"};
  MIEN_GL_FUNCTIONS(MIEN_GL_LOAD)
#undef MIEN_GL_LOAD
  return Status::success();
}

// OSMesa needs a colour buffer to make a context current even though we draw only into
// framebuffer objects; one pixel suffices.
class OsmesaContext final : public Context {
 public:
  ~OsmesaContext() override {
    if (current_context == this) switch_away_from_current(nullptr);
    if (context_) osmesa().OSMesaDestroyContext(context_);
  }

  void release() override { osmesa().OSMesaMakeCurrent(nullptr, nullptr, GL_UNSIGNED_BYTE, 0, 0); }

  Status init() {
    const int attributes[] = {OSMESA_FORMAT,
                              OSMESA_RGBA,
                              OSMESA_DEPTH_BITS,
                              0,
                              OSMESA_PROFILE,
                              OSMESA_CORE_PROFILE,
                              OSMESA_CONTEXT_MAJOR_VERSION,
                              3,
                              OSMESA_CONTEXT_MINOR_VERSION,
                              3,
                              0};
    context_ = osmesa().OSMesaCreateContextAttribs(attributes, nullptr);
    if (!context_) return Error{"OSMesa could not create an OpenGL 3.3 core context"};
    if (Status s = make_current(); !s.ok()) return s;
    return load_api(api_,
                    [](const char* name) { return reinterpret_cast<void*>(osmesa().OSMesaGetProcAddress(name)); });
  }

  Status make_current() override {
    if (current_context == this) return Status::success();
    switch_away_from_current(this);
    if (!osmesa().OSMesaMakeCurrent(context_, pixel_, GL_UNSIGNED_BYTE, 1, 1)) return Error{"OSMesaMakeCurrent failed"};
    current_context = this;
    return Status::success();
  }

 private:
  OSMesaContext context_ = nullptr;
  unsigned char pixel_[4] = {};
};

class EglContext final : public Context {
 public:
  ~EglContext() override {
    if (display_ != EGL_NO_DISPLAY) {
      if (current_context == this) switch_away_from_current(nullptr);
      if (context_ != EGL_NO_CONTEXT) egl().eglDestroyContext(display_, context_);
      // The display is shared by every EGL renderer of the process; it is never terminated.
    }
  }

  Status init() {
    display_ = shared_display();
    if (display_ == EGL_NO_DISPLAY) return Error{"EGL: no surfaceless display (EGL_MESA_platform_surfaceless)"};
    if (!egl().eglBindAPI(EGL_OPENGL_API)) return Error{"EGL: desktop OpenGL is not available"};
    const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint count = 0;
    if (!egl().eglChooseConfig(display_, config_attributes, &config, 1, &count) || count == 0) config = nullptr;
    const EGLint context_attributes[] = {
        EGL_CONTEXT_MAJOR_VERSION,           3,       EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
        EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context_ = egl().eglCreateContext(display_, config, EGL_NO_CONTEXT, context_attributes);
    if (context_ == EGL_NO_CONTEXT) return Error{"EGL could not create an OpenGL 3.3 core context"};
    if (Status s = make_current(); !s.ok()) return s;
    return load_api(api_, [](const char* name) { return reinterpret_cast<void*>(egl().eglGetProcAddress(name)); });
  }

  void release() override { egl().eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT); }

  Status make_current() override {
    if (current_context == this) return Status::success();
    switch_away_from_current(this);
    if (!egl().eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      return Error{"eglMakeCurrent failed"};
    current_context = this;
    return Status::success();
  }

 private:
  static EGLDisplay shared_display() {
    static std::once_flag once;
    static EGLDisplay display = EGL_NO_DISPLAY;
    std::call_once(once, [] {
      auto get_platform_display =
          reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(egl().eglGetProcAddress("eglGetPlatformDisplayEXT"));
      if (!get_platform_display) return;
      EGLDisplay d = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
      EGLint major = 0, minor = 0;
      if (d != EGL_NO_DISPLAY && egl().eglInitialize(d, &major, &minor)) display = d;
    });
    return display;
  }

  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
};

}  // namespace

Result<std::unique_ptr<Context>> Context::create(ContextKind kind) {
  if (kind == ContextKind::osmesa) {
    if (!osmesa_library().ok()) return osmesa_library().error();
    auto context = std::make_unique<OsmesaContext>();
    if (Status s = context->init(); !s.ok()) return s.error();
    return std::unique_ptr<Context>(std::move(context));
  }
  if (!egl_library().ok()) return egl_library().error();
  auto context = std::make_unique<EglContext>();
  if (Status s = context->init(); !s.ok()) return s.error();
  return std::unique_ptr<Context>(std::move(context));
}

}  // namespace mien::gl
