// The HTTP front: httplib with explicit limits and timeouts, one JSON log line per request,
// problem+json for every error it answers itself, static files from web/.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "http/http_types.hpp"
#include "http/metrics.hpp"

namespace mien::http {

struct ServerLimits {
  size_t max_body_bytes = 1 << 20;  // 1 MiB: larger bodies get 413 (a route may take more: RouteSpec)
  int read_timeout_seconds = 10;
  int write_timeout_seconds = 60;  // a long export download over a slow link
  int keep_alive_seconds = 5;
  // Header limits of our own (httplib's: one line ≤ 8 KiB): more gets 431 before any body is read.
  size_t max_headers = 64;
  size_t max_header_bytes = 16 << 10;
  int threads = 8;             // connection threads kept ready
  int max_connections = 1024;  // connections served at once, each on a thread of its own while open
  std::string cors_origin;     // empty: no CORS headers
};

// A route that takes its connection over instead of being answered as an HTTP request (the live
// channel's WebSocket, server/live/). `matches` is asked with the path of each GET request line
// (the first on a connection, or a later one on a connection a proxy keeps alive); a route that
// matches then owns the socket (and closes it), and serves it on the connection's thread for as
// long as it stays open. `read` holds the bytes already read from it: the request, from its
// request line.
struct ConnectionRoute {
  std::function<bool(const std::string& path)> matches;
  std::function<void(int socket, std::string read)> serve;
};

class HttpServer {
 public:
  HttpServer(const Router& router, ServerLimits limits, std::filesystem::path static_dir, bool log_requests,
             Metrics* metrics = nullptr);
  ~HttpServer();

  void add_connection_route(ConnectionRoute route);  // before run()

  // Binds host:port (port 0: any free port); false with a message when it cannot.
  bool bind(const std::string& host, int port, std::string& error);
  int port() const;
  void run();   // serves until stop()
  void stop();  // stops accepting; in-flight requests finish

  size_t connection_threads() const;  // threads serving or ready to serve connections now

 private:
  // The largest body the route takes: its own limit, or ServerLimits::max_body_bytes.
  size_t body_limit(const std::string& method, const std::string& path) const;
  static Response too_large(size_t allowed);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mien::http
