// Interchange: a session's head and animation as glTF 2.0 (GET …/export.glb), for engines and
// DCC tools, and as ARKit blendshape weights (GET …/arkit: JSON or Live Link Face CSV)
// (mien/io/gltf_export.hpp, mien/io/arkit.hpp, docs/interchange.md).
#include <cmath>

#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/io/arkit.hpp"
#include "mien/io/gltf_export.hpp"

namespace mien::http::routes {
namespace {

Response session_glb(const SessionAccess& access, const Request& request) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  InputIssues issues;
  const double from = query_number(request, "from", 0, kMaxFrame, issues).value_or(0);
  const double to = query_number(request, "to", 0, kMaxFrame, issues).value_or(s->animation.last_frame());
  const bool file_rest_pose =
      query_choice(request, "rest_pose", {"relaxed", "file"}, issues).value_or("relaxed") == "file";
  if (issues.empty() && to < from) issues.push_back({"/to", "must not be before from"});
  if (issues.empty() && to - from + 1 > double(kMaxGlbSamples))
    issues.push_back(
        {"/to", "the range holds more than the " + std::to_string(kMaxGlbSamples) + " frames an export may have"});
  if (!issues.empty()) return problem(issues_error(issues));
  const auto face = access.face(*s);
  auto file =
      export_glb(*face, s->animation, fit_parameters(*face, s->parameters), GlbOptions{from, to, file_rest_pose});
  if (!file.ok()) return problem(file.error());
  Response r;
  r.content_type = "model/gltf-binary";
  r.body.assign(file->bytes.begin(), file->bytes.end());
  r.headers["Content-Disposition"] = "attachment; filename=\"" + s->id + ".glb\"";
  return r;
}

// The most frames one ARKit answer holds (an hour at 30 fps; about 40 MB of CSV).
constexpr size_t kMaxArkitFrames = 108000;

std::string csv_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", std::abs(v) < 5e-7 ? 0.0 : v);
  return text;
}

// ARKit's weights per frame through the mapping: JSON, or with Accept: text/csv (or
// ?format=csv) the Live Link Face CSV layout.
Response session_arkit(const SessionAccess& access, const Request& request) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  // The built-in head's: ARKit's weights follow the parameters, whichever face they move.
  const FaceModel& model = access.model();
  const auto mapping = ArkitMapping::shared(model);
  if (!mapping) return problem(Error{"the model has no ARKit mapping"});
  InputIssues issues;
  const double from = query_number(request, "from", 0, kMaxFrame, issues).value_or(0);
  const double to = query_number(request, "to", 0, kMaxFrame, issues).value_or(s->animation.last_frame());
  const double step = query_number(request, "step", 0.01, kMaxFrame, issues).value_or(1);
  const auto format = query_choice(request, "format", {"json", "csv"}, issues);
  if (issues.empty() && to < from) issues.push_back({"/to", "must not be before from"});
  const FrameRange range{from, to, step};
  const size_t frames = issues.empty() ? range.count() : 0;
  if (frames > kMaxArkitFrames)
    issues.push_back({"/step", std::to_string(frames) + " frames is more than the " + std::to_string(kMaxArkitFrames) +
                                   " one answer may hold"});
  if (!issues.empty()) return problem(issues_error(issues));
  const bool csv =
      format ? *format == "csv" : request.header("accept").value_or("").find("text/csv") != std::string::npos;

  auto clip = AnimationClip::compile(s->animation, model, s->parameters, s->scene.light);
  if (!clip.ok()) return problem(clip.error());
  const double fps = s->animation.fps;
  SampledFrame sampled;
  sampled.parameters.resize(model.parameters.size());
  std::array<double, kArkitShapeCount> weights;
  std::array<double, kLiveLinkPoseCount> pose;
  Response r;
  if (csv) {
    std::string out = "Timecode,BlendShapeCount";
    for (std::string_view n : kArkitShapes)
      (out += ',') += char(std::toupper(static_cast<unsigned char>(n[0]))), out += n.substr(1);
    for (std::string_view n : kLiveLinkPoseColumns) (out += ',') += n;
    out += "\r\n";
    for (size_t i = 0; i < frames; ++i) {
      const double frame = range.frame(i);
      clip->sample_into(frame, sampled);
      mapping->weights(sampled.parameters, weights);
      mapping->pose(sampled.parameters, pose);
      out += live_link_timecode((frame - from) / fps, fps);
      out += ',' + std::to_string(kArkitShapeCount + kLiveLinkPoseCount);
      for (double w : weights) (out += ',') += csv_number(w);
      for (double a : pose) (out += ',') += csv_number(a);
      out += "\r\n";
    }
    r.content_type = "text/csv; charset=utf-8";
    r.body = std::move(out);
    r.headers["Content-Disposition"] = "attachment; filename=\"" + s->id + "-arkit.csv\"";
    return r;
  }
  json names = json::array(), pose_names = json::array(), rows = json::array();
  for (std::string_view n : kArkitShapes) names.push_back(n);
  for (std::string_view n : kLiveLinkPoseColumns) pose_names.push_back(n);
  for (size_t i = 0; i < frames; ++i) {
    const double frame = range.frame(i);
    clip->sample_into(frame, sampled);
    mapping->weights(sampled.parameters, weights);
    mapping->pose(sampled.parameters, pose);
    rows.push_back({{"frame", frame}, {"time", (frame - from) / fps}, {"weights", weights}, {"pose", pose}});
  }
  return Response::json(200, {{"fps", fps}, {"names", names}, {"pose_names", pose_names}, {"frames", rows}});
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
                {"to", number_schema(0, kMaxFrame), "last frame (default: the animation's last)"},
                {"rest_pose", enum_schema({"relaxed", "file"}),
                 "relaxed (default): the rest pose shown (an avatar's raised arms lowered, the model's rest_pose); "
                 "file: the file's own"}},
      .access = Access::session_token,
      .handler = [access](const Request& r) { return session_glb(*access, r); },
  });
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/arkit",
      .summary = "ARKit's 52 blendshape weights and the head and eye angles per frame, through the ARKit mapping: "
                 "JSON, or the Live Link Face CSV with Accept: text/csv or ?format=csv",
      .answers = {{200, "The frames", "ArkitFrames"},
                  {200,
                   "Live Link Face's layout: Timecode, BlendShapeCount, the 52 shapes capitalised, then the head "
                   "and eye angles in radians",
                   "", "text/csv"}},
      .errors = {401, 403, 404, 422},
      .query = {{"from", number_schema(0, kMaxFrame), "first frame (default 0): time 0"},
                {"to", number_schema(0, kMaxFrame), "last frame (default: the animation's last)"},
                {"step", number_schema(0.01, kMaxFrame), "frames between rows (default 1)"},
                {"format", enum_schema({"json", "csv"}), "instead of the Accept header"}},
      .access = Access::session_token,
      .handler = [access](const Request& r) { return session_arkit(*access, r); },
  });
}

}  // namespace mien::http::routes
