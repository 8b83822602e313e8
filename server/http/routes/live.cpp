// The live channel's place in the API document. Its WebSocket never reaches the router: the
// HTTP server hands each connection that asks for it to server/live/ first. A GET that does
// arrive here (a connection kept alive from an earlier request, or no live channel installed)
// is told what the route is.
#include "http/problem.hpp"
#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"

namespace mien::http::routes {

void add_live_routes(RouteList& routes, ApiContext&) {
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/live",
      .summary = "The session's live channel, a WebSocket: text and audio in pieces, the face and its speech "
                 "back on one clock (docs/live.md; its messages: docs/live.asyncapi.yaml)",
      .answers = {{101,
                   "Switching Protocols: the WebSocket, subprotocol mien.live.v1 when offered (with the token as "
                   "'bearer.<token>' for browsers, or Authorization: Bearer)",
                   "", ""}},
      .errors = {400, 401, 403, 404, 426, 503},
      .access = Access::session_token,
      .handler =
          [](const Request&) {
            Response r = transport_problem(
                426, "this is a WebSocket (docs/live.md): open a new connection with 'Upgrade: websocket'");
            r.headers["Upgrade"] = "websocket";
            return r;
          },
  });
}

}  // namespace mien::http::routes
