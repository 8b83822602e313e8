// mien serve: the HTTP service. Every option also comes from an environment variable
// (MIEN_HOST, MIEN_PORT, …); the command line wins.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <thread>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "http/api_routes.hpp"
#include "http/http_server.hpp"
#include "sessions/session_service.hpp"

namespace mien::cli {
namespace {

struct ServeOptions {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string data = "./var";
  std::string web;
  int threads = 8;
  std::string api_key;
};

http::HttpServer* running_server = nullptr;

extern "C" void on_signal(int) {
  // httplib's stop() only flips flags and shuts the listening socket: safe enough here.
  if (running_server) running_server->stop();
}

int run_serve(const ServeOptions& o) {
  if (o.port < 0 || o.port > 65535)
    return fail("serve: --port: value " + std::to_string(o.port) + " is outside its range 0..65535", kExitUsage);
  if (o.threads < 1 || o.threads > 256)
    return fail("serve: --threads: value " + std::to_string(o.threads) + " is outside its range 1..256", kExitUsage);
  auto loaded = load_default_model();
  if (!loaded.ok()) return fail(loaded.error().message);
  auto store = sessions::SessionStore::open(o.data);
  if (!store.ok()) return fail("serve: " + store.error().message);
  sessions::SessionService service(loaded->model, std::move(store).value());
  if (Status s = service.load(); !s.ok()) return fail("serve: " + s.error().message);

  http::Router router;
  http::ApiContext context;
  context.model = loaded->model;
  context.expressions = &loaded->expressions;
  context.sessions = &service;
  context.api_key = o.api_key;
  auto model = loaded->model;
  context.render = [model](const ParameterValues& values, const Scene& scene, int width, int height) -> Result<Image> {
    // One renderer (and GL context) per server thread, made on first use.
    thread_local std::unique_ptr<Renderer> renderer;
    if (!renderer) {
      auto created = Renderer::create(model);
      if (!created.ok()) return created.error();
      renderer = std::move(created).value();
    }
    return renderer->render_parameters(values, scene, width, height);
  };
  const auto routes = http::add_api_routes(router, context);
  context.openapi = http::openapi_document(routes);

  // The editor lives in web/ beside core/ in a checkout (and under share/mien/web when installed).
  const std::filesystem::path web =
      o.web.empty() ? default_data_dir().parent_path().parent_path() / "web" : std::filesystem::path(o.web);
  http::HttpServer server(router, http::ServerLimits{.threads = o.threads}, web, true);
  std::string error;
  if (!server.bind(o.host, o.port, error)) return fail("serve: " + error);
  running_server = &server;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::fprintf(stderr, "mien serve: listening on http://%s:%d (data in %s)\n", o.host.c_str(), server.port(),
               o.data.c_str());
  std::fflush(stderr);
  server.run();
  running_server = nullptr;
  std::fprintf(stderr, "mien serve: stopped\n");
  return 0;
}

}  // namespace

Command add_serve_command(CLI::App& app) {
  auto o = std::make_shared<ServeOptions>();
  CLI::App* c = app.add_subcommand("serve", "Serve the HTTP API (/api/v1) and the editor (/)");
  c->add_option("--host", o->host, "Address to listen on")->envname("MIEN_HOST")->capture_default_str();
  c->add_option("--port", o->port, "Port (0: any free port)")->envname("MIEN_PORT")->capture_default_str();
  c->add_option("--data", o->data, "Directory for the session database")->envname("MIEN_DATA")->capture_default_str();
  c->add_option("--web", o->web, "Directory of the editor's static files")->envname("MIEN_WEB");
  c->add_option("--threads", o->threads, "HTTP worker threads")->envname("MIEN_THREADS")->capture_default_str();
  c->add_option("--api-key", o->api_key, "Require this key (X-API-Key) to create sessions")->envname("MIEN_API_KEY");
  return [o]() { return run_serve(*o); };
}

}  // namespace mien::cli
