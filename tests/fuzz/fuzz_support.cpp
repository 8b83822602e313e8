#include "fuzz_support.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <thread>

#include <unistd.h>

#include "mien/model/expressions.hpp"
#include "render/render_pool.hpp"
#include "sessions/export_jobs.hpp"
#include "sessions/session_service.hpp"
#include "storage/store.hpp"

namespace mien::fuzz {

std::shared_ptr<const FaceModel> shared_model() {
  static const std::shared_ptr<const FaceModel> loaded = [] {
    auto m = FaceModel::load(default_face_path());
    if (!m.ok()) {
      std::fprintf(stderr, "fuzz: %s\n", m.error().message.c_str());
      std::abort();
    }
    return *m;
  }();
  return loaded;
}

const FaceModel& model() {
  return *shared_model();
}

struct Service::Parts {
  std::filesystem::path data;
  ExpressionLibrary expressions;
  std::unique_ptr<sessions::SessionService> sessions;
  std::unique_ptr<models::ModelLibrary> models;
  std::unique_ptr<server::RenderPool> renders;
  std::unique_ptr<sessions::JobQueue> jobs;
  http::ApiContext context;
  std::unique_ptr<http::HttpServer> http;
  std::thread serving;
};

namespace {
Service* started = nullptr;  // set once service() has made it
}  // namespace

Service& service() {
  static Service* made = [] {
    auto* s = new Service;  // lives for the whole fuzzing process
    s->parts = std::make_unique<Service::Parts>();
    Service::Parts& p = *s->parts;
    p.data = std::filesystem::temp_directory_path() / ("mien-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(p.data);
    auto store = storage::Store::open((p.data / "mien.sqlite3").string());
    auto expressions = ExpressionLibrary::load(default_expressions_path(), model());
    if (!store.ok() || !expressions.ok()) std::abort();
    p.expressions = *expressions;
    std::shared_ptr<storage::Store> shared_store = std::move(store).value();
    p.sessions = std::make_unique<sessions::SessionService>(shared_model(), shared_store);
    p.models = std::make_unique<models::ModelLibrary>(shared_model(), shared_store, p.data / "model-textures");
    p.renders = std::make_unique<server::RenderPool>(1, 4);
    p.jobs = std::make_unique<sessions::JobQueue>(shared_store, sessions::JobQueueOptions{});
    p.context.render_frame = [&p](std::shared_ptr<const FaceModel> m, const ParameterValues& v, const Scene& scene,
                                  int w, int h) { return p.renders->render_when_free(std::move(m), v, scene, w, h); };
    p.context.model = shared_model();
    p.context.expressions = &p.expressions;
    p.context.sessions = p.sessions.get();
    p.context.models = p.models.get();
    p.context.jobs = p.jobs.get();
    p.context.render = [&p](std::shared_ptr<const FaceModel> m, const ParameterValues& v, const Scene& scene, int w,
                            int h, ImageFormat format) {
      return p.renders->render_encoded(std::move(m), v, scene, w, h, format);
    };
    p.context.metrics = [] { return std::string(); };
    const http::RouteList routes = http::api_routes(p.context);
    http::install_routes(s->router, routes);
    p.jobs->start();
    p.context.openapi = http::openapi_document(routes, http::api_schemas(model()));
    sessions::Session initial;
    initial.parameters = p.expressions.neutral().values;
    initial.scene = default_scene(model());
    auto created = p.sessions->create(initial);
    if (!created.ok()) std::abort();
    s->session_id = created->first.id;
    s->token = created->second;
    started = s;
    return s;
  }();
  return *made;
}

int Service::port() {
  Parts& p = *parts;
  if (!p.http) {
    p.http = std::make_unique<http::HttpServer>(router, http::ServerLimits{.threads = 4, .cors_origin = ""},
                                                std::filesystem::path(), false);
    std::string error;
    if (!p.http->bind("127.0.0.1", 0, error)) std::abort();
    p.serving = std::thread([&p] { p.http->run(); });
  }
  return p.http->port();
}

}  // namespace mien::fuzz

extern "C" void MienFuzzShutdown() {
  using mien::fuzz::started;
  if (!started) return;
  mien::fuzz::Service::Parts& p = *started->parts;
  if (p.http) {
    p.http->stop();
    p.serving.join();
    p.http.reset();
  }
  p.jobs.reset();
  p.renders.reset();
  std::error_code ignored;  // the scratch sessions go with the process, not into the next run's /tmp
  std::filesystem::remove_all(p.data, ignored);
}
