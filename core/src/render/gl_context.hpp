// A current-able offscreen GL 3.3 core context: OSMesa or surfaceless EGL.
#pragma once

#include <memory>
#include <string>

#include "mien/base/error.hpp"
#include "mien/render/render.hpp"
#include "render/gl_api.hpp"

namespace mien::gl {

class Context {
 public:
  virtual ~Context() = default;
  virtual Status make_current() = 0;
  virtual void release() = 0;  // no longer current on this thread
  const Api& api() const { return api_; }

  static Result<std::unique_ptr<Context>> create(ContextKind kind);

 protected:
  Api api_;
};

}  // namespace mien::gl
