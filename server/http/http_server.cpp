#include "http/http_server.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include <httplib.h>
#include <sys/socket.h>
#include <unistd.h>

#include "http/connection_stream.hpp"
#include "http/connection_threads.hpp"
#include "http/problem.hpp"

namespace mien::http {

// httplib's server, with each connection's first request line looked at before httplib reads
// it: connection routes (a WebSocket upgrade) take their connections from here. The rest are
// served by the keep-alive loop httplib's own process_and_close_socket runs, which is private.
class ServerWithConnectionRoutes final : public httplib::Server {
 public:
  std::vector<ConnectionRoute> routes;  // filled before listening

 private:
  bool process_and_close_socket(int socket) override {
    ConnectionStream stream(socket,
                            std::chrono::seconds(read_timeout_sec_) + std::chrono::microseconds(read_timeout_usec_),
                            std::chrono::seconds(write_timeout_sec_) + std::chrono::microseconds(write_timeout_usec_));
    bool served = false;
    for (size_t left = keep_alive_max_count_;
         left > 0 && stream.wait_for_request(std::chrono::seconds(keep_alive_timeout_sec_), svr_sock_); --left) {
      if (!routes.empty()) {
        std::string line;
        switch (stream.peek_request_line(std::chrono::seconds(read_timeout_sec_), svr_sock_, line)) {
          case ConnectionStream::Peeked::line:
            if (const std::string path = get_path_of(line); !path.empty())
              for (const ConnectionRoute& route : routes)
                if (route.matches(path)) {
                  route.serve(socket, stream.take_buffered());
                  return true;
                }
            break;
          case ConnectionStream::Peeked::nothing:
            return close(socket, served);
          case ConnectionStream::Peeked::other:
            break;
        }
      }
      bool closed = false;
      served = process_request(stream, left == 1, closed, nullptr);
      if (!served || closed) break;
    }
    return close(socket, served);
  }

  static bool close(int socket, bool served) {
    ::shutdown(socket, SHUT_RDWR);
    ::close(socket);
    return served;
  }
};

struct HttpServer::Impl {
  const Router& router;
  ServerLimits limits;
  ServerWithConnectionRoutes server;
  int port = 0;
  bool log_requests;

  Metrics* metrics = nullptr;
  std::atomic<ConnectionThreads*> threads = nullptr;  // httplib owns it while listening
  int listening_socket = -1;
  Impl(const Router& r, ServerLimits l, bool log) : router(r), limits(l), log_requests(log) {}
};

namespace {

// Connections the kernel completes and queues before the server accepts them (the kernel caps
// it at net.core.somaxconn, 4096 on Debian 12).
constexpr int kListenBacklog = 1024;

// The request this thread is serving, from pre-routing to the logger: httplib runs all three
// for one request on one thread, and gives no per-request slot to carry these in.
struct InFlight {
  std::chrono::steady_clock::time_point start;
  std::string route;
};
thread_local InFlight in_flight;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

// Answers are compressed by httplib, which takes Brotli whenever a client accepts it, at
// Brotli's slowest quality (11): 1.7 s of CPU for three.js (1.3 MB) and 1.3 s for the head's
// mesh as JSON (1 MB), against 36 and 50 ms with gzip for a body a quarter larger
// (docs/performance.md). So "br" is taken out of what the client accepts, before httplib reads
// it; the request is httplib's own object, handed to the routing handler as const.
void prefer_gzip(httplib::Request& in) {
  auto found = in.headers.find("Accept-Encoding");
  if (found == in.headers.end() || found->second.find("br") == std::string::npos) return;
  std::string kept;
  std::stringstream offered(found->second);
  for (std::string coding; std::getline(offered, coding, ',');) {
    const size_t first = coding.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    coding = coding.substr(first);
    if (coding == "br" || coding.rfind("br;", 0) == 0) continue;
    kept += (kept.empty() ? "" : ", ") + coding;
  }
  found->second = kept;
}

// Takes the response by value so that its body moves into httplib's instead of being copied.
void write_back(Response response, httplib::Response& out) {
  out.status = response.status;
  for (const auto& [name, value] : response.headers) out.set_header(name, value);
  if (response.stream) {
    auto stream = response.stream;
    out.set_chunked_content_provider(response.content_type, [stream](size_t, httplib::DataSink& sink) {
      stream(
          [&sink](const std::string& chunk) { return sink.is_writable() && sink.write(chunk.data(), chunk.size()); });
      sink.done();
      return true;
    });
    return;
  }
  out.body = std::move(response.body);
  // A bodiless answer (204) names no type: an empty Content-Type header is malformed.
  if (!response.content_type.empty()) out.set_header("Content-Type", response.content_type);
}

}  // namespace

HttpServer::HttpServer(const Router& router, ServerLimits limits, std::filesystem::path static_dir, bool log_requests,
                       Metrics* metrics)
    : impl_(std::make_unique<Impl>(router, limits, log_requests)) {
  impl_->metrics = metrics;
  httplib::Server& s = impl_->server;
  s.new_task_queue = [this, limits] {
    auto* threads = new ConnectionThreads(size_t(limits.threads), size_t(limits.max_connections));
    impl_->threads = threads;
    return threads;
  };
  s.set_read_timeout(limits.read_timeout_seconds, 0);
  s.set_write_timeout(limits.write_timeout_seconds, 0);
  s.set_keep_alive_timeout(limits.keep_alive_seconds);
  // httplib's one limit is the largest any route takes; each route's own is checked below, from
  // Content-Length before the body is read, and again on the body read (a chunked one).
  s.set_payload_max_length(std::max(limits.max_body_bytes, router.largest_body_limit()));
  // Small JSON answers would otherwise wait out Nagle's algorithm against the client's delayed
  // ACK (≈ 40 ms each on Linux): measured with bench/http/run.
  s.set_tcp_nodelay(true);
  // httplib listens with a backlog of 5: a burst of connections (a script's parallel requests,
  // clients that connect and stall) overflows it and each connection past it waits out a SYN
  // retransmission (1 s). Keep the socket to listen on it again with a deeper queue in bind().
  s.set_socket_options([this](int socket) {
    httplib::default_socket_options(socket);
    impl_->listening_socket = socket;
  });
  if (!static_dir.empty() && std::filesystem::is_directory(static_dir)) s.set_mount_point("/", static_dir.string());

  const std::string cors = limits.cors_origin;
  s.set_pre_routing_handler([cors, limits](const httplib::Request& in, httplib::Response& out) {
    in_flight = {std::chrono::steady_clock::now(), {}};
    prefer_gzip(const_cast<httplib::Request&>(in));
    size_t header_bytes = 0;
    for (const auto& [name, value] : in.headers) header_bytes += name.size() + value.size() + 4;
    if (in.headers.size() > limits.max_headers || header_bytes > limits.max_header_bytes) {
      write_back(
          problem(Error{"the request has " + std::to_string(in.headers.size()) + " headers of " +
                            std::to_string(header_bytes) + " bytes; at most " + std::to_string(limits.max_headers) +
                            " and " + std::to_string(limits.max_header_bytes) + " bytes are allowed",
                        ErrorCode::headers_too_large}),
          out);
      out.set_header("Connection", "close");  // the body, if any, is not read
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!cors.empty()) {
      out.set_header("Access-Control-Allow-Origin", cors);
      out.set_header("Access-Control-Expose-Headers",
                     "ETag, Location, Retry-After, X-Mien-Vertex-Count, X-Mien-Frame-Count");
      if (in.method == "OPTIONS") {  // a CORS preflight
        out.set_header("Access-Control-Allow-Methods", "GET, POST, PUT, PATCH, DELETE");
        out.set_header("Access-Control-Allow-Headers",
                       "Authorization, Content-Type, If-Match, If-None-Match, X-API-Key, X-Mien-Gesture");
        out.set_header("Access-Control-Max-Age", "600");
        out.status = 204;
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // A client that asks before sending its body (Expect: 100-continue, as curl does for large
  // ones) learns of a body too large before sending it.
  s.set_expect_100_continue_handler([this](const httplib::Request& in, httplib::Response& out) {
    const size_t allowed = body_limit(in.method, in.path);
    if (std::strtoull(in.get_header_value("Content-Length").c_str(), nullptr, 10) <= allowed) return 100;
    write_back(too_large(allowed), out);
    return 413;
  });
  auto request_of = [](const httplib::Request& in) {
    Request request;
    request.method = in.method;
    request.path = in.path;
    for (const auto& [name, value] : in.headers) request.headers[lower(name)] = value;
    for (const auto& [name, value] : in.params) request.query.emplace(name, value);
    return request;
  };
  auto dispatch = [this](Request& request, httplib::Response& out) {
    Response response = impl_->router.dispatch(request);
    in_flight.route = request.route;
    write_back(std::move(response), out);
  };
  auto handle = [request_of, dispatch](const httplib::Request& in, httplib::Response& out) {
    Request request = request_of(in);
    dispatch(request, out);
  };
  // Bodies are read here, each to its route's limit: past it the rest is read and dropped (a
  // client still sending would otherwise see its connection reset, not the 413).
  auto handle_body = [this, request_of, dispatch](const httplib::Request& in, httplib::Response& out,
                                                  const httplib::ContentReader& reader) {
    Request request = request_of(in);
    const size_t allowed = body_limit(in.method, in.path);
    size_t bytes = 0;
    bool too_much = false;
    auto take = [&](std::string& into, const char* data, size_t length) {
      bytes += length;
      if (bytes > allowed) too_much = true;
      if (!too_much) into.append(data, length);
      return true;
    };
    const bool read = in.is_multipart_form_data()
                          ? reader(
                                [&](const httplib::MultipartFormData& part) {
                                  if (!too_much)
                                    request.parts.push_back({part.name, part.filename, part.content_type, {}});
                                  return true;
                                },
                                [&](const char* data, size_t length) {
                                  return request.parts.empty() || take(request.parts.back().content, data, length);
                                })
                          : reader([&](const char* data, size_t length) { return take(request.body, data, length); });
    // (httplib stops at its own limit, the largest of any route's, with 413 set.)
    if (too_much || (!read && out.status == 413)) return write_back(too_large(allowed), out);
    if (!read)
      return write_back(problem(Error{in.is_multipart_form_data()
                                          ? "the multipart/form-data body could not be read: its boundary, or a "
                                            "part's headers, are not as RFC 7578 has them (or it has no parts)"
                                          : "the request body could not be read",
                                      ErrorCode::malformed_input}),
                        out);
    dispatch(request, out);
  };
  for (const char* pattern : {"/api/.*", "/metrics"}) {
    s.Get(pattern, handle);
    s.Post(pattern, handle);
    s.Put(pattern, handle);
    s.Patch(pattern, handle);
    s.Delete(pattern, handle);
    s.Post(pattern, handle_body);
    s.Put(pattern, handle_body);
    s.Patch(pattern, handle_body);
    s.Delete(pattern, handle_body);
  }
  // Errors httplib answers itself (413, 404 of static files, 400 of bad requests) get a
  // problem body like every other error.
  s.set_error_handler([this](const httplib::Request& in, httplib::Response& out) {
    if (!out.body.empty()) return;
    if (out.status == 413) return write_back(too_large(body_limit(in.method, in.path)), out);
    const std::string detail =
        out.status == 404 ? "no such file or route: " + in.path : std::string(status_title(out.status));
    write_back(transport_problem(out.status, detail), out);
  });
  s.set_exception_handler([](const httplib::Request&, httplib::Response& out, std::exception_ptr e) {
    std::string what = "unexpected error";
    try {
      if (e) std::rethrow_exception(e);
    } catch (const std::exception& x) {
      what = x.what();
    } catch (...) {
    }
    std::fprintf(stderr, "mien serve: internal error: %s\n", what.c_str());
    write_back(problem(Error{"the server failed to handle this request"}), out);
  });
  s.set_logger([this](const httplib::Request& in, const httplib::Response& out) {
    // A connection that closed or timed out before a whole request line arrived: nothing to
    // log (httplib reports it as a 400 of an empty request).
    if (in.method.empty()) return;
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - in_flight.start).count();
    const std::string route = std::move(in_flight.route);
    in_flight = {};
    if (impl_->metrics) impl_->metrics->record(in.method, route, out.status, ms / 1000.0);
    if (!impl_->log_requests) return;
    const nlohmann::json line = {{"method", in.method},
                                 {"path", in.path},
                                 {"status", out.status},
                                 {"duration_ms", std::round(ms * 1000.0) / 1000.0}};
    // (The path is the client's bytes, not always UTF-8.)
    std::printf("%s\n", line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
    std::fflush(stdout);
  });
}

HttpServer::~HttpServer() = default;

size_t HttpServer::body_limit(const std::string& method, const std::string& path) const {
  const size_t route = impl_->router.body_limit(method, path);
  return route ? route : impl_->limits.max_body_bytes;
}

Response HttpServer::too_large(size_t allowed) {
  const std::string limit =
      allowed % (1 << 20) == 0 ? std::to_string(allowed >> 20) + " MiB" : std::to_string(allowed) + " bytes";
  return problem(Error{"the request body is larger than the " + limit + " this route takes", ErrorCode::too_large});
}

bool HttpServer::bind(const std::string& host, int port, std::string& error) {
  if (port == 0) {
    impl_->port = impl_->server.bind_to_any_port(host);
  } else {
    impl_->port = impl_->server.bind_to_port(host, port) ? port : -1;
  }
  if (impl_->port <= 0) {
    error = "cannot listen on " + host + ":" + std::to_string(port);
    return false;
  }
  if (impl_->listening_socket >= 0 && ::listen(impl_->listening_socket, kListenBacklog) != 0) {
    error = "cannot listen on " + host + ":" + std::to_string(port) + " with a backlog of " +
            std::to_string(kListenBacklog);
    return false;
  }
  return true;
}

void HttpServer::add_connection_route(ConnectionRoute route) {
  impl_->server.routes.push_back(std::move(route));
}

int HttpServer::port() const {
  return impl_->port;
}
void HttpServer::run() {
  impl_->server.listen_after_bind();
}
void HttpServer::stop() {
  impl_->server.stop();
}

size_t HttpServer::connection_threads() const {
  ConnectionThreads* threads = impl_->threads;
  return threads ? threads->threads() : 0;
}

}  // namespace mien::http
