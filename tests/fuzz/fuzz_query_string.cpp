// Query strings: arbitrary bytes parsed as httplib parses a request's query, then given to
// the GET routes that read one (mesh, curves, parameters, frames, the model's mesh),
// through the router as the server dispatches them. Every answer must be a success or a 4xx.
#include <cstdlib>
#include <iterator>

#include <httplib.h>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mien::fuzz::Service& service = mien::fuzz::service();
  httplib::Params params;
  httplib::detail::parse_query_text(std::string(mien::fuzz::text(data, size)), params);
  // ?after= is a deliberate wait (up to 10 s for a newer revision): its value is still read
  // and checked, but only when it cannot wait (a revision below the session's).
  for (auto it = params.begin(); it != params.end();)
    it = it->first == "after" && it->second != "0" ? params.erase(it) : std::next(it);
  const std::string session = "/api/v1/sessions/" + service.session_id;
  // (Not /clip: its query is /mesh's, and a valid one makes up to 64 MiB of frames.)
  for (const std::string& path : {session + "/mesh", session + "/curves", session + "/parameters",
                                  session + "/frame.png", std::string("/api/v1/model/mesh")}) {
    mien::http::Request request;
    request.method = "GET";
    request.path = path;
    request.headers["authorization"] = "Bearer " + service.token;
    for (const auto& [name, value] : params) request.query.emplace(name, value);
    const mien::http::Response response = service.router.dispatch(request);
    if (response.status >= 500) std::abort();
  }
  return 0;
}
