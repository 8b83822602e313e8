// Export jobs: an animation rendered to a WebM video with sound, a GIF or a tar of PNG frames, or
// written as glTF, in the background, with progress to poll and a file to download.
#include <cmath>

#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/animation/animation_sound.hpp"
#include "mien/io/gltf_export.hpp"
#include "security/secrets.hpp"

namespace mien::http::routes {

json job_json(const sessions::JobStatus& j) {
  json out = {{"id", j.id},
              {"kind", j.kind},
              {"session", j.session_id},
              {"state", j.state},
              {"progress", j.total ? double(j.done) / double(j.total) : 0.0}};
  if (j.kind == "export") {
    out["frames_done"] = j.done;
    out["frames_total"] = j.total;
  }
  if (!j.error.empty()) out["error"] = j.error;
  if (!j.issues.empty()) {
    json problems = json::array();
    for (const auto& [pointer, message] : j.issues) problems.push_back({{"pointer", pointer}, {"message", message}});
    out["problems"] = problems;
  }
  if (j.state == "done") {
    out["result"] = kV1 + "/jobs/" + j.id + "/result";
    out["bytes"] = j.result_bytes;
  }
  return out;
}

Response job_accepted(ApiContext& c, const Result<std::string>& id) {
  if (!id.ok())
    return problem(Error{.message = "the job could not be queued: " + id.error().message,
                         .code = ErrorCode::unavailable,
                         .retry_after_seconds = 2});
  const auto status = c.jobs->status(*id);
  if (!status)
    return problem(Error{.message = "the job was queued but cannot be read back",
                         .code = ErrorCode::unavailable,
                         .retry_after_seconds = 2});
  Response response = Response::json(202, job_json(*status));
  response.headers["Location"] = kV1 + "/jobs/" + *id;
  return response;
}

namespace {

Response post_export(const SessionAccess& access, const Request& request) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  json body;
  if (auto bad = read_body(request, body, true)) return *bad;
  InputIssues issues;
  const JsonReader r(body, issues);
  if (!r.object("{format?, width?, height?, mode?, framing?, from?, to?, fps?, crf?, bitrate?, speed?, rest_pose?}"))
    return problem(issues_error(issues));
  r.only({"format", "width", "height", "mode", "framing", "from", "to", "fps", "crf", "bitrate", "speed", "rest_pose"});
  sessions::ExportSpec spec;
  spec.animation = s->animation;
  spec.base = fit_parameters(*access.face(*s), s->parameters);
  spec.scene = s->scene;
  spec.to = s->animation.last_frame();
  if (r.has("format")) {
    const auto format = r["format"].string(kMaxNameLength);
    if (format == "gif")
      spec.format = sessions::JobFormat::gif;
    else if (format == "png-frames")
      spec.format = sessions::JobFormat::png_frames;
    else if (format == "webm")
      spec.format = sessions::JobFormat::webm;
    else if (format == "glb")
      spec.format = sessions::JobFormat::glb;
    else if (format)
      r["format"].issue("must be webm, gif, png-frames or glb");
  }
  // A glb is not rendered: a request that sets how pictures look is told so, not ignored.
  if (spec.format == sessions::JobFormat::glb)
    for (const char* field : {"width", "height", "mode", "framing", "fps"})
      if (r.has(field)) r[field].issue("is for rendered exports; a glb keeps the animation's own times");
  if (const auto fps = r.optional_number("fps", kMinFps, kMaxFps)) spec.fps = *fps;
  // Video quality: for WebM only, so a GIF request that names them is told, not ignored.
  for (const char* field : {"crf", "bitrate", "speed"})
    if (r.has(field) && spec.format != sessions::JobFormat::webm) r[field].issue("is for webm exports only");
  if (r.has("crf"))
    if (const auto crf = r["crf"].whole_number(kMinCrf, kMaxCrf)) spec.video.crf = int(*crf);
  if (r.has("bitrate"))
    if (const auto kbps = r["bitrate"].whole_number(kMinVideoBitrate, kMaxVideoBitrate))
      spec.video.bitrate_kbps = int(*kbps);
  if (r.has("speed"))
    if (const auto speed = r["speed"].whole_number(kMinVideoSpeed, kMaxVideoSpeed)) spec.video.speed = int(*speed);
  // The rest pose a glb's mesh stands in: the one Mien shows (an avatar's raised arms lowered) or
  // the file's own.
  if (r.has("rest_pose")) {
    const auto pose = r["rest_pose"].string(kMaxNameLength);
    if (spec.format != sessions::JobFormat::glb)
      r["rest_pose"].issue("is for glb exports only");
    else if (pose == "file")
      spec.file_rest_pose = true;
    else if (pose && *pose != "relaxed")
      r["rest_pose"].issue("must be relaxed (the pose shown) or file (the file's own rest)");
  }
  if (r.has("width"))
    if (const auto w = r["width"].whole_number(kMinImageSize, kMaxImageSize)) spec.width = int(*w);
  if (r.has("height"))
    if (const auto h = r["height"].whole_number(kMinImageSize, kMaxImageSize)) spec.height = int(*h);
  if (const auto from = r.optional_number("from", 0, kMaxFrame)) spec.from = *from;
  if (const auto to = r.optional_number("to", 0, kMaxFrame)) spec.to = *to;
  if (r.has("mode")) {
    const auto name = r["mode"].string(kMaxNameLength);
    if (const auto mode = name ? parse_render_mode(*name) : std::nullopt)
      spec.scene.mode = *mode;
    else if (name)
      r["mode"].issue("must be one of wireframe, flat, smooth, textured");
  }
  if (r.has("framing")) {
    const auto name = r["framing"].string(kMaxNameLength);
    if (const auto framing = name ? parse_framing(*name) : std::nullopt)
      spec.scene.camera.framing = *framing;
    else if (name)
      r["framing"].issue(kFramingChoices);
  }
  if (spec.to < spec.from) issues.push_back({"/to", "must not be before from"});
  if (issues.empty() && spec.format == sessions::JobFormat::glb && spec.to - spec.from + 1 > double(kMaxGlbSamples))
    issues.push_back(
        {"/to", "the range holds more than the " + std::to_string(kMaxGlbSamples) + " frames a glb may have"});
  if (issues.empty())
    if (const long frames = sessions::export_frame_count(spec); frames > sessions::kMaxJobFrames)
      issues.push_back({"/to", std::to_string(frames) + " frames is more than the " +
                                   std::to_string(sessions::kMaxJobFrames) + " an export may have"});
  if (spec.format != sessions::JobFormat::png_frames) spec.scene.transparent = false;  // GIF and VP9 are opaque
  if (!issues.empty()) return problem(issues_error(issues));
  ApiContext& c = access.context();
  // The sound is made now too, so that a voice that cannot speak is this request's 4xx, not a
  // failed job; the runner makes it again (from the synthesis cache, or on another replica).
  if (spec.format == sessions::JobFormat::webm && !spec.animation.speech.empty())
    if (auto sound = cached_animation_sound(c, s->id, spec.animation); !sound.ok()) return problem(sound.error());
  spec.model = s->model;
  const long frames = sessions::export_frame_count(spec);
  return job_accepted(c, c.jobs->submit("export", sessions::JobLane::render, s->id, s->token_sha256, frames,
                                        sessions::export_spec_to_json(spec, *c.model)));
}

// Runs an export job from its stored spec, on whichever replica took it.
Result<sessions::JobOutput> run_export_job(ApiContext& c, const sessions::JobRequest& job,
                                           sessions::JobControl& control) {
  auto spec = sessions::export_spec_from_json(job.spec, *c.model);
  if (!spec.ok()) return spec.error();
  if (spec->format == sessions::JobFormat::webm && !spec->animation.speech.empty()) {
    auto sound = cached_animation_sound(c, job.session_id, spec->animation);
    if (!sound.ok()) return sound.error();
    spec.value().sound = sound_from(*sound, spec->from / spec->animation.fps);
  }
  const auto face = c.models->face(spec->model);
  spec.value().base = fit_parameters(*face, spec->base);  // (stored as the built-in head's)
  return sessions::run_export(face, c.render_frame, *spec, control);
}

// A job is read with the bearer token of the session that started it.
std::optional<Response> authorise_job(ApiContext& c, const Request& request, sessions::JobStatus& status) {
  const auto found = c.jobs->status(request.path_parameters.at("job"));
  if (!found) return problem(Error{"no job " + request.path_parameters.at("job"), ErrorCode::not_found});
  const auto token = bearer_token(request);
  if (!token)
    return problem(Error{"a job needs its session's 'Authorization: Bearer <token>'", ErrorCode::unauthenticated});
  if (secrets::sha256_hex(*token) != found->token_sha256)
    return problem(Error{"the token does not open this job", ErrorCode::forbidden});
  status = *found;
  return std::nullopt;
}

}  // namespace

void add_job_routes(RouteList& routes, ApiContext& c) {
  auto access = std::make_shared<SessionAccess>(c);
  c.jobs->handle("export", [&c](const sessions::JobRequest& job, sessions::JobControl& control) {
    return run_export_job(c, job, control);
  });
  routes.push_back({
      .method = "POST",
      .path = kSessionPath + "/exports",
      .summary = "Start an export job {format: webm|gif|png-frames|glb, width, height, mode, from, to, fps; webm: crf, "
                 "bitrate, speed}",
      .request_schema = "ExportRequest",
      .body_required = false,
      .answers = {{202, "Accepted; Location names the job to poll", "Job"}},
      .errors = {400, 401, 403, 404, 413, 422},
      .access = Access::session_token,
      .handler = [access](const Request& r) { return post_export(*access, r); },
  });
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/jobs/{job}",
      .summary = "A job's state and progress (an export's, or a speech form's)",
      .answers = {{200, "The job", "Job"}},
      .errors = {401, 403, 404},
      .access = Access::session_token,
      .handler =
          [&c](const Request& r) {
            sessions::JobStatus status;
            if (auto denied = authorise_job(c, r, status)) return *denied;
            return Response::json(200, job_json(status));
          },
  });
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/jobs/{job}/result",
      .summary =
          "A finished job's result: an export's file (WebM, GIF, glb, or a tar of PNG frames), a speech job's clip",
      .answers = {{200, "A speech job's clip, as the session now holds it", "SpeechClip"},
                  {200, "The video: VP9, with Opus sound when the animation speaks", "", "video/webm"},
                  {200, "The animated GIF", "", "image/gif"},
                  {200, "The PNG frames in a tar", "", "application/x-tar"},
                  {200, "The binary glTF (format glb)", "", "model/gltf-binary"}},
      .errors = {401, 403, 404, 409},
      .access = Access::session_token,
      .handler =
          [&c](const Request& r) {
            sessions::JobStatus status;
            if (auto denied = authorise_job(c, r, status)) return *denied;
            const auto bytes = c.jobs->result(status.id);
            if (!bytes)
              return problem(Error{"the job is " + status.state + (status.error.empty() ? "" : ": " + status.error),
                                   ErrorCode::conflict});
            Response response;
            response.content_type = status.content_type;
            response.body = **bytes;
            if (status.kind == "export")
              response.headers["Content-Disposition"] = "attachment; filename=\"" + status.filename + "\"";
            return response;
          },
  });
}

}  // namespace mien::http::routes
