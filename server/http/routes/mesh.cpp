// Deformed meshes of a session: one frame (what the editor draws) or a clip of many frames.
#include <chrono>
#include <cmath>

#include "http/response_cache.hpp"
#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/model/deform.hpp"

namespace mien::http::routes {
namespace {

// The most one clip response may hold: positions and normals, 24 bytes a vertex a frame.
constexpr size_t kMaxClipBytes = size_t(64) << 20;
// The longest a GET …/mesh?after= waits for a newer revision before answering with the current one.
constexpr auto kLongPoll = std::chrono::seconds(10);
// Single-frame meshes kept, by session, revision, frame and format: about 6 MiB in f32.
constexpr size_t kCachedMeshes = 64;
// Revisions are counted in an int64; ?after= beyond 2^53 could not be compared exactly.
constexpr double kMaxRevision = 9e15;

class MeshRoutes {
 public:
  explicit MeshRoutes(ApiContext& c) : access_(c) {}

  // Positions and normals at frames `from`, `from + step`, … ≤ `to` (clip), or at one frame.
  Response mesh(const Request& request, bool clip) {
    InputIssues issues;
    // ?after=R waits (up to kLongPoll) for a revision newer than R: an editor sends a change and
    // asks for the mesh it makes at the same time, one round trip instead of two.
    const auto after = query_number(request, "after", 0, kMaxRevision, issues);
    if (after && *after != std::floor(*after)) issues.push_back({"/after", "must be a whole revision"});
    if (!issues.empty()) return problem(issues_error(issues));
    std::shared_ptr<sessions::Listener> listener;
    if (after && !clip) listener = access_.context().sessions->listen(request.path_parameters.at("id"));
    auto s = access_.read(request);
    const auto deadline = std::chrono::steady_clock::now() + kLongPoll;
    while (listener && s.ok() && double(s->revision) <= *after && std::chrono::steady_clock::now() < deadline &&
           !listener->closed()) {
      listener->next(
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
      s = access_.read(request);
    }
    if (!s.ok()) return s.problem;
    const auto face = access_.face(*s);
    const FaceModel& model = *face;
    const auto frame = query_number(request, "frame", 0, kMaxFrame, issues);
    const double from = query_number(request, "from", 0, kMaxFrame, issues).value_or(0);
    const double to = query_number(request, "to", 0, kMaxFrame, issues).value_or(s->animation.last_frame());
    const double step = query_number(request, "step", 0.01, kMaxFrame, issues).value_or(1);
    const std::string format = query_choice(request, "format", {"json", "f32"}, issues).value_or(clip ? "f32" : "json");
    if (clip && to < from) issues.push_back({"/to", "must not be before from"});
    const FrameRange range{from, to, step};
    const size_t frames = clip && issues.empty() ? range.count() : 1;
    if (clip && frames * model.vertex_count() * 24 > kMaxClipBytes)
      issues.push_back({"/step", "the clip would hold " + std::to_string(frames) + " frames, more than " +
                                     std::to_string(kMaxClipBytes / (model.vertex_count() * 24)) + " allowed"});
    if (!issues.empty()) return problem(issues_error(issues));
    const bool animated = clip || frame.has_value();
    // The editor and other clients fetch the same mesh after every edit, and deforming it
    // again is most of the work.
    std::string cache_key;
    if (!clip) {
      char frame_bits[32];
      std::snprintf(frame_bits, sizeof frame_bits, "%a", frame.value_or(0));
      cache_key = s->id + '|' + std::to_string(s->revision) + '|' + (animated ? frame_bits : "-") + '|' + format + '|' +
                  access_.context().models->rig_tag(s->model);
      if (auto cached = cache_.find(cache_key)) return respond(*cached, format, *s, model, 1);
    }
    const ParameterValues base = fit_parameters(model, s->parameters);
    auto compiled = AnimationClip::compile(s->animation, model, base, s->scene.light);
    if (!compiled.ok()) return problem(compiled.error());
    std::vector<float> out;
    out.reserve(frames * model.vertex_count() * 6);
    std::vector<glm::vec3> positions(model.vertex_count()), normals(model.vertex_count());
    DeformScratch scratch;
    SampledFrame sampled;
    sampled.parameters.resize(model.parameters.size());
    for (size_t f = 0; f < frames; ++f) {
      const ParameterValues* values = &base;
      if (animated) {
        compiled->sample_into(clip ? from + double(f) * step : *frame, sampled);
        values = &sampled.parameters;
      }
      if (Status st = deform_into(model, *values, positions, normals, scratch); !st.ok()) return problem(st.error());
      append_floats(out, positions);
      append_floats(out, normals);
    }
    std::string body;
    if (format == "f32") {
      body.assign(reinterpret_cast<const char*>(out.data()), out.size() * sizeof(float));
    } else {
      const size_t n = model.vertex_count() * 3;
      body = json{{"vertices", model.vertex_count()},
                  {"revision", s->revision},
                  {"positions", std::vector<float>(out.begin(), out.begin() + long(n))},
                  {"normals", std::vector<float>(out.begin() + long(n), out.begin() + long(2 * n))}}
                 .dump();
    }
    if (!clip) cache_.insert(cache_key, std::make_shared<const std::string>(body));
    return respond(std::move(body), format, *s, model, frames);
  }

 private:
  Response respond(std::string body, const std::string& format, const Session& s, const FaceModel& model,
                   size_t frames) const {
    Response r;
    r.body = std::move(body);
    r.headers["ETag"] = etag_of(s.revision);
    if (format == "f32") {
      r.content_type = "application/octet-stream";
      r.headers["X-Mien-Vertex-Count"] = std::to_string(model.vertex_count());
      r.headers["X-Mien-Frame-Count"] = std::to_string(frames);
    }
    return r;
  }

  SessionAccess access_;
  ResponseCache cache_{kCachedMeshes};
};

}  // namespace

void add_mesh_routes(RouteList& routes, ApiContext& c) {
  auto meshes = std::make_shared<MeshRoutes>(c);
  const json format = enum_schema({"json", "f32"});
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/mesh",
      .summary = "Deformed positions and normals of the current parameters, or of the animation at ?frame=",
      .answers = {{200, "The mesh as JSON (?format=json, the default)", "SessionMesh"},
                  {200, "Positions then normals as little-endian float32 (?format=f32)", "",
                   "application/octet-stream"}},
      .errors = {401, 403, 404, 422},
      .query = {{"frame", number_schema(0, kMaxFrame), "sample the animation at this frame"},
                {"format", format, "json (default) or f32"},
                {"after", integer_schema(0, kMaxRevision),
                 "wait (up to 10 s) for a revision newer than this one before answering"}},
      .access = Access::session_token,
      .handler = [meshes](const Request& r) { return meshes->mesh(r, false); },
  });
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/clip",
      .summary = "Many frames' positions and normals (f32), for playback",
      .answers = {{200, "Per frame, positions then normals, as little-endian float32 (?format=f32, the default)", "",
                   "application/octet-stream"},
                  {200, "The first frame's mesh as JSON (?format=json)", "SessionMesh"}},
      .errors = {401, 403, 404, 422},
      .query = {{"from", number_schema(0, kMaxFrame), "first frame (default 0)"},
                {"to", number_schema(0, kMaxFrame), "last frame (default: the last key's)"},
                {"step", number_schema(0.01, kMaxFrame), "frames between samples (default 1)"},
                {"format", format, "f32 (default) or json (the first frame only)"}},
      .access = Access::session_token,
      .handler = [meshes](const Request& r) { return meshes->mesh(r, true); },
  });
}

}  // namespace mien::http::routes
