// Interchange: a session's head and animation as glTF 2.0 (GET …/export.glb), for engines and
// DCC tools (mien/gltf_export.hpp, docs/interchange.md).
#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"
#include "mien/animation.hpp"
#include "mien/gltf_export.hpp"

namespace mien::http::routes {
namespace {

Response session_glb(const SessionAccess& access, const Request& request) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  InputIssues issues;
  const double from = query_number(request, "from", 0, kMaxFrame, issues).value_or(0);
  const double to = query_number(request, "to", 0, kMaxFrame, issues).value_or(s->animation.last_frame());
  if (issues.empty() && to < from) issues.push_back({"/to", "must not be before from"});
  if (issues.empty() && to - from + 1 > double(kMaxGlbSamples))
    issues.push_back(
        {"/to", "the range holds more than the " + std::to_string(kMaxGlbSamples) + " frames an export may have"});
  if (!issues.empty()) return validation_problem(issues);
  auto file = export_glb(access.model(), s->animation, s->parameters, GlbOptions{from, to});
  if (!file.ok()) return problem(500, status_title(500), file.error().message);
  Response r;
  r.content_type = "model/gltf-binary";
  r.body.assign(file->bytes.begin(), file->bytes.end());
  r.headers["Content-Disposition"] = "attachment; filename=\"" + s->id + ".glb\"";
  return r;
}

}  // namespace

void add_interchange_routes(RouteList& routes, ApiContext& c) {
  auto access = std::make_shared<SessionAccess>(c);
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/export.glb",
      .summary = "The head, its rig and the animation as binary glTF 2.0: morph weights and joint rotations, exact "
                 "at the keys where the curve allows (docs/interchange.md)",
      .answers = {{200, "The glb; animations[0].extras.mien tells how each channel was written", "",
                   "model/gltf-binary"}},
      .errors = {401, 403, 404, 422},
      .query = {{"from", number_schema(0, kMaxFrame), "first frame (default 0): time 0 of the glTF animation"},
                {"to", number_schema(0, kMaxFrame), "last frame (default: the animation's last)"}},
      .access = Access::session_token,
      .handler = [access](const Request& r) { return session_glb(*access, r); },
  });
}

}  // namespace mien::http::routes
