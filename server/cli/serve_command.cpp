// mien serve: the HTTP service. Every option also comes from an environment variable
// (MIEN_HOST, MIEN_PORT, …); the command line wins.
#include <atomic>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <thread>

#include <unistd.h>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "http/api.hpp"
#include "http/http_server.hpp"
#include "http/metrics.hpp"
#include "http/problem.hpp"
#include "live/live_service.hpp"
#include "render/render_pool.hpp"
#include "sessions/session_service.hpp"
#include "storage/store.hpp"

namespace mien::cli {
namespace {

struct ServeOptions {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string data = "./var";
  std::string database;  // a postgresql:// URL, or an SQLite file; default DATA/mien.sqlite3
  std::string replica;   // this replica's name; default the host name and process id
  int database_pool = 8;
  double job_lease_seconds = 30;
  std::string web;
  // One per open connection: an editor tab holds one for its event stream and a few kept-alive
  // ones (Chromium opens up to six per host), so a handful would starve with two tabs.
  int threads = 64;
  // Each open connection has a thread; more start while all are busy, up to this many, so
  // clients that connect and then stall (or hold event streams) cannot starve the rest.
  int max_connections = 1024;
  int render_workers = 2;
  int max_live = 32;    // live streams open at once (docs/live.md)
  bool warm_up = true;  // each render worker draws once before the server answers
  std::string api_key;
  std::string cors_origin;
  double session_ttl_days = 30;
  int recording_mib = int(sessions::kMaxSessionRecordingBytes >> 20);  // per session
  int model_mib = int(AvatarLimits{}.max_bytes >> 20);                 // per uploaded model
};

// How many renders may wait for a worker before requests get 503 (per worker). With the
// default two workers, 32 connections asking for frames at once all wait instead of some
// being refused (the soak, bench/http/soak.mjs, saw 503s at 8); a frame at the back waits
// about 16 renders, well under 0.2 s.
constexpr int kQueuedRendersPerWorker = 16;
// How often idle sessions are looked for.
constexpr auto kExpiryInterval = std::chrono::minutes(10);

std::atomic<bool> stop_requested = false;

std::string host_name() {
  char name[256] = {};
  return ::gethostname(name, sizeof name - 1) == 0 && name[0] ? name : "mien";
}

extern "C" void on_signal(int) {
  stop_requested = true;
}

int run_serve(ServeOptions o) {
  use_speech_worker();
  if (o.port < 0 || o.port > 65535)
    return fail("serve: --port: value " + std::to_string(o.port) + " is outside its range 0..65535", kExitUsage);
  // (CLI11's environment names do not negate a "!" flag: read by hand.)
  if (const char* cold = std::getenv("MIEN_NO_WARM_UP"); cold && *cold && std::string_view(cold) != "0")
    o.warm_up = false;
  if (o.render_workers < 1 || o.render_workers > 64)
    return fail("serve: --render-workers: value " + std::to_string(o.render_workers) + " is outside its range 1..64",
                kExitUsage);
  if (!(o.session_ttl_days > 0) || o.session_ttl_days > 36500)
    return fail(
        "serve: --session-ttl: value " + format_number(o.session_ttl_days) + " is outside its range (0, 36500] days",
        kExitUsage);
  if (o.recording_mib < 1 || o.recording_mib > 65536)
    return fail(
        "serve: --recording-storage: value " + std::to_string(o.recording_mib) + " is outside its range 1..65536 MiB",
        kExitUsage);
  if (o.model_mib < 1 || o.model_mib > 1024)
    return fail("serve: --model-size-limit: value " + std::to_string(o.model_mib) + " is outside its range 1..1024 MiB",
                kExitUsage);
  if (o.threads < 1 || o.threads > 256)
    return fail("serve: --threads: value " + std::to_string(o.threads) + " is outside its range 1..256", kExitUsage);
  if (o.max_connections < o.threads || o.max_connections > 16384)
    return fail("serve: --max-connections: value " + std::to_string(o.max_connections) + " is outside its range " +
                    std::to_string(o.threads) + "..16384 (at least --threads)",
                kExitUsage);
  if (o.max_live < 0 || o.max_live > 4096)
    return fail("serve: --max-live: value " + std::to_string(o.max_live) + " is outside its range 0..4096", kExitUsage);
  if (o.database_pool < 1 || o.database_pool > 256)
    return fail("serve: --database-pool: value " + std::to_string(o.database_pool) + " is outside its range 1..256",
                kExitUsage);
  if (!(o.job_lease_seconds >= 1) || o.job_lease_seconds > 3600)
    return fail("serve: --job-lease: value " + format_number(o.job_lease_seconds) + " is outside its range 1..3600 s",
                kExitUsage);
  auto loaded = load_default_model();
  if (!loaded.ok()) return fail(loaded.error().message);
  const std::string database =
      o.database.empty() ? (std::filesystem::path(o.data) / "mien.sqlite3").string() : o.database;
  auto opened = storage::Store::open(database, o.database_pool);
  if (!opened.ok()) return fail("serve: " + opened.error().message);
  std::shared_ptr<storage::Store> store = std::move(opened).value();
  const std::string replica = !o.replica.empty() ? o.replica : host_name() + "-" + std::to_string(::getpid());
  sessions::SessionService service(loaded->model, store, replica);
  if (Status s = service.load(); !s.ok()) return fail("serve: " + s.error().message);
  service.hear_other_replicas();
  service.set_recording_limit(size_t(o.recording_mib) << 20);
  // Uploaded avatars: stored in the database, their textures in a cache folder rebuilt here.
  AvatarLimits model_limits;
  model_limits.max_bytes = size_t(o.model_mib) << 20;
  models::ModelLibrary models(loaded->model, store, std::filesystem::path(o.data) / "model-textures", model_limits);
  auto model_problems = models.load();
  if (!model_problems.ok()) return fail("serve: " + model_problems.error().message);
  for (const std::string& problem : *model_problems) std::fprintf(stderr, "mien serve: %s\n", problem.c_str());

  http::Router router;
  http::ApiContext context;
  context.model = loaded->model;
  context.expressions = &loaded->expressions;
  context.sessions = &service;
  context.models = &models;
  // Every frame, interactive or exported, is rendered by one of the pool's workers; the export
  // worker waits for room in the queue rather than being turned away.
  server::RenderPool renders(o.render_workers, o.render_workers * kQueuedRendersPerWorker);
  // Each worker draws the default head once before the server answers anything: /health says
  // ready only when the first frame a client asks for is as quick as any (bench/startup).
  if (Status warm = !o.warm_up ? Status::success()
                               : renders.warm_up(loaded->model, loaded->expressions.neutral().values,
                                                 default_scene(*loaded->model), kDefaultImageSize, kDefaultImageSize);
      !warm.ok())
    return fail("serve: the render workers cannot draw: " + warm.error().message);
  sessions::JobQueue jobs(store, {.replica = replica,
                                  .lease = std::chrono::milliseconds(int64_t(o.job_lease_seconds * 1000)),
                                  .poll = std::chrono::milliseconds(500)});
  context.jobs = &jobs;
  context.replica = replica;
  context.render_frame = [&renders](std::shared_ptr<const FaceModel> model, const ParameterValues& values,
                                    const Scene& scene, int width, int height) {
    return renders.render_when_free(std::move(model), values, scene, width, height);
  };
  context.api_key = o.api_key;
  context.render = [&renders](std::shared_ptr<const FaceModel> model, const ParameterValues& values, const Scene& scene,
                              int width, int height, ImageFormat format) {
    return renders.render_encoded(std::move(model), values, scene, width, height, format);
  };
  http::Metrics metrics;
  const http::HttpServer* listening = nullptr;  // set once the server exists
  const live::LiveService* live = nullptr;      // likewise
  context.metrics = [&] {
    const auto sessions_held = service.count();
    return metrics.text({{"mien_sessions", sessions_held.ok() ? double(*sessions_held) : 0.0},
                         {"mien_render_queue_depth", double(renders.depth())},
                         {"mien_renderers", double(renders.renderers())},
                         {"mien_http_threads", listening ? double(listening->connection_threads()) : 0.0},
                         {"mien_live_streams", live ? double(live->open_streams()) : 0.0},
                         {"mien_live_frames_dropped_total", live ? double(live->dropped_frames()) : 0.0}});
  };
  const http::RouteList routes = http::api_routes(context);
  http::install_routes(router, routes);
  context.openapi = http::openapi_document(routes, http::api_schemas(*loaded->model));
  jobs.start();  // (its runners are the routes')

  // Idle sessions expire after the TTL: once before serving, then every kExpiryInterval.
  auto expire = [&] {
    const auto now =
        std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch());
    if (auto expired = service.expire_before(now.count() - int64_t(o.session_ttl_days * 86400.0));
        expired.ok() && *expired > 0)
      std::fprintf(stderr, "mien serve: %zu idle sessions expired\n", *expired);
  };
  expire();
  std::mutex expiry_mutex;
  std::condition_variable expiry_wake;
  bool stopping = false;
  std::thread expiry([&] {
    std::unique_lock lock(expiry_mutex);
    while (!expiry_wake.wait_for(lock, kExpiryInterval, [&] { return stopping; })) expire();
  });

  // The editor: share/mien/web beside the asset when installed, web/ beside core/ in a checkout.
  const std::filesystem::path data_dir = default_data_dir();
  const std::filesystem::path web = !o.web.empty() ? std::filesystem::path(o.web)
                                    : std::filesystem::is_directory(data_dir / "web")
                                        ? data_dir / "web"
                                        : data_dir.parent_path().parent_path() / "web";
  {
    std::error_code ec;
    const auto executable = std::filesystem::read_symlink("/proc/self/exe", ec);
    const auto working = std::filesystem::current_path(ec);
    std::vector<std::filesystem::path> hidden = {o.data, web, data_dir, std::filesystem::temp_directory_path(ec)};
    if (!executable.empty())
      hidden.insert(hidden.end(), {executable.parent_path(), executable.parent_path().parent_path()});
    if (!working.empty()) hidden.push_back(working);
    http::hide_server_paths(hidden);
  }
  http::HttpServer server(
      router,
      http::ServerLimits{.threads = o.threads, .max_connections = o.max_connections, .cors_origin = o.cors_origin}, web,
      true, &metrics);
  listening = &server;
  // The live channel: a connection asking for /api/v1/sessions/{id}/live is a WebSocket.
  live::LiveService live_streams(context,
                                 live::LiveLimits{.max_streams = size_t(o.max_live), .cors_origin = o.cors_origin});
  live = &live_streams;
  server.add_connection_route({live::LiveService::matches, [&live_streams](int socket, std::string read) {
                                 live_streams.serve(socket, std::move(read));
                               }});
  auto stop_expiry = [&] {
    {
      std::lock_guard lock(expiry_mutex);
      stopping = true;
    }
    expiry_wake.notify_all();
    expiry.join();
  };
  std::string error;
  if (!server.bind(o.host, o.port, error)) {
    stop_expiry();
    return fail("serve: " + error);
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // The signal handler only sets a flag; this thread does the stopping: event and live streams close
  // first (they hold worker threads), then the server stops accepting and lets requests in
  // flight finish.
  std::thread stopper([&] {
    while (!stop_requested) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    service.close_listeners();
    live_streams.close_all();
    server.stop();
  });
  std::fprintf(stderr, "mien serve: listening on http://%s:%d (database %s, replica %s)\n", o.host.c_str(),
               server.port(), store->describe().c_str(), replica.c_str());
  std::fflush(stderr);
  server.run();
  stop_requested = true;
  stopper.join();
  stop_expiry();
  std::fprintf(stderr, "mien serve: stopped\n");
  return 0;
}

}  // namespace

Command add_serve_command(CLI::App& app) {
  auto o = std::make_shared<ServeOptions>();
  CLI::App* c = app.add_subcommand("serve", "Serve the HTTP API (/api/v1) and the editor (/)");
  c->add_option("--host", o->host, "Address to listen on")->envname("MIEN_HOST")->capture_default_str();
  c->add_option("--port", o->port, "Port (0: any free port)")->envname("MIEN_PORT")->capture_default_str();
  c->add_option("--data", o->data, "Directory for the SQLite database and caches")
      ->envname("MIEN_DATA")
      ->capture_default_str();
  c->add_option("--database", o->database,
                "A postgresql:// URL (several replicas share it), or an SQLite file (default DATA/mien.sqlite3)")
      ->envname("MIEN_DATABASE");
  c->add_option("--database-pool", o->database_pool, "PostgreSQL connections this server opens at most")
      ->envname("MIEN_DATABASE_POOL")
      ->capture_default_str();
  c->add_option("--replica", o->replica, "This server's name among replicas (default: host name and process id)")
      ->envname("MIEN_REPLICA");
  c->add_option("--job-lease", o->job_lease_seconds,
                "Seconds a job stays with a replica that stops renewing it, before another takes it up")
      ->envname("MIEN_JOB_LEASE")
      ->capture_default_str();
  c->add_option("--web", o->web, "Directory of the editor's static files")->envname("MIEN_WEB");
  c->add_option("--threads", o->threads, "HTTP threads kept ready")->envname("MIEN_THREADS")->capture_default_str();
  c->add_option("--max-connections", o->max_connections,
                "Connections served at once (more threads start while all are busy)")
      ->envname("MIEN_MAX_CONNECTIONS")
      ->capture_default_str();
  c->add_option("--max-live", o->max_live, "Live streams (WebSockets) open at once; more are refused with 503")
      ->envname("MIEN_MAX_LIVE")
      ->capture_default_str();
  c->add_option("--render-workers", o->render_workers, "Renders at once (more wait; a full queue answers 503)")
      ->envname("MIEN_RENDER_WORKERS")
      ->capture_default_str();
  c->add_flag("!--no-warm-up", o->warm_up,
              "Answer before each render worker has drawn a frame (a client's first frame then takes longer; for "
              "test servers started by the hundred; MIEN_NO_WARM_UP=1 too)");
  c->add_option("--api-key", o->api_key, "Require this key (X-API-Key) to create sessions")->envname("MIEN_API_KEY");
  c->add_option("--cors-origin", o->cors_origin, "Allow browser calls from this origin (CORS)")
      ->envname("MIEN_CORS_ORIGIN");
  c->add_option("--session-ttl", o->session_ttl_days, "Days an idle session is kept")
      ->envname("MIEN_SESSION_TTL")
      ->capture_default_str();
  c->add_option("--recording-storage", o->recording_mib,
                "MiB of recordings (the sound of recorded speech clips) one session may keep")
      ->envname("MIEN_RECORDING_STORAGE")
      ->capture_default_str();
  c->add_option("--model-size-limit", o->model_mib, "MiB an uploaded model (.glb) may have")
      ->envname("MIEN_MODEL_SIZE_LIMIT")
      ->capture_default_str();
  return [o]() { return run_serve(*o); };
}

}  // namespace mien::cli
