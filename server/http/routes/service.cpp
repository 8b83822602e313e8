// The service itself: liveness, this API's OpenAPI document, Prometheus metrics.
#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"

namespace mien::http::routes {

void add_service_routes(RouteList& routes, ApiContext& c) {
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/health",
      .summary = "Health: the server is up and reaches its database; a session count",
      .answers = {{200, "The server is up", "Health"}},
      .errors = {503},
      .handler =
          [&c](const Request&) {
            // A replica that cannot reach the database answers nothing else usefully: a load
            // balancer's or Kubernetes' readiness probe takes it out of rotation.
            const auto sessions = c.sessions->count();
            if (!sessions.ok())
              return problem(Error{.message = "the database cannot be reached: " + sessions.error().message,
                                   .code = ErrorCode::unavailable,
                                   .retry_after_seconds = 2});
            return Response::json(
                200, {{"status", "ok"}, {"sessions", *sessions}, {"replica", c.replica}, {"version", "0.1.0"}});
          },
  });
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/openapi.json",
      .summary = "This document",
      .answers = {{200, "The OpenAPI 3.1 document of this API", "", "application/json"}},
      .handler = [&c](const Request&) { return Response::json(200, c.openapi); },
  });
  routes.push_back({
      .method = "GET",
      .path = "/metrics",
      .summary = "Prometheus metrics: requests, latency, sessions, render queue and renderers",
      .answers = {{200, "The text exposition format, version 0.0.4", "", "text/plain"}},
      .handler =
          [&c](const Request&) {
            Response r;
            r.content_type = "text/plain; version=0.0.4";
            r.body = c.metrics ? c.metrics() : "";
            return r;
          },
  });
}

}  // namespace mien::http::routes
