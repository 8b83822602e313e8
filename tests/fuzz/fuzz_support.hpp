// What the fuzz harnesses share: the default model, loaded once, and for the HTTP harnesses
// the whole service (sessions in a scratch directory, render workers, every route) with one
// session to aim at, served on a loopback port of its own.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "http/api.hpp"
#include "http/http_server.hpp"
#include "mien/model/face_model.hpp"

namespace mien::fuzz {

const FaceModel& model();
std::shared_ptr<const FaceModel> shared_model();

inline std::string_view text(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

struct Service {
  http::Router router;
  std::string session_id, token;
  int port();  // starts serving over HTTP on first use

  struct Parts;
  std::unique_ptr<Parts> parts;
};
Service& service();

}  // namespace mien::fuzz

// Stops the service if a harness started it: the HTTP server's requests in flight finish, then
// the jobs and the render workers. The replay main calls it before returning, so that no
// worker is still rendering or serving while the libraries' static objects are destroyed
// (OSMesa's were freed under a render in flight: a use after free, and then a hang, in CI).
// Then it removes the service's scratch directory.
extern "C" void MienFuzzShutdown();

namespace mien::fuzz {}  // namespace mien::fuzz
