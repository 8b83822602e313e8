// Rendered frames: a session's (GET …/frame.png and the other formats) and stateless ones from
// a body that says everything (POST /render).
#include <cmath>

#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"
#include "mien/animation/animation.hpp"
#include "security/secrets.hpp"
#include "sessions/session_service.hpp"

namespace mien::http::routes {
namespace {

const char* const kModes = "must be one of wireframe, flat, smooth, textured";

Response image_response(ApiContext& c, std::shared_ptr<const FaceModel> model, const ParameterValues& values,
                        const Scene& scene, int width, int height, ImageFormat format) {
  auto bytes = c.render(std::move(model), values, scene, width, height, format);
  if (!bytes.ok()) return problem(bytes.error());
  Response r;
  r.content_type = std::string(image_mime_type(format));
  r.body.assign(bytes->begin(), bytes->end());
  return r;
}

Response session_frame(const SessionAccess& access, const Request& request, ImageFormat format) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  InputIssues issues;
  const double width = query_number(request, "width", kMinImageSize, kMaxImageSize, issues).value_or(kDefaultImageSize);
  const double height =
      query_number(request, "height", kMinImageSize, kMaxImageSize, issues).value_or(kDefaultImageSize);
  const auto frame = query_number(request, "frame", 0, kMaxFrame, issues);
  if ((width != std::floor(width)) || (height != std::floor(height)))
    issues.push_back({width != std::floor(width) ? "/width" : "/height", "must be a whole number of pixels"});
  Scene scene = s->scene;
  if (const auto mode = request.query_value("mode")) {
    if (const auto m = parse_render_mode(*mode))
      scene.mode = *m;
    else
      issues.push_back({"/mode", kModes});
  }
  if (const auto framing = request.query_value("framing")) {
    if (const auto f = parse_framing(*framing))
      scene.camera.framing = *f;
    else
      issues.push_back({"/framing", kFramingChoices});
  }
  if (const auto background = request.query_value("background")) {
    if (*background == "transparent") {
      scene.transparent = true;
    } else {
      glm::vec3 c(0.0f);
      char rest = 0;
      const int parsed = std::sscanf(background->c_str(), "%f,%f,%f%c", &c.x, &c.y, &c.z, &rest);
      if (parsed != 3 || !(c.x >= 0 && c.x <= 1 && c.y >= 0 && c.y <= 1 && c.z >= 0 && c.z <= 1))
        issues.push_back({"/background", "must be r,g,b in 0..1 or 'transparent'"});
      scene.background = c;
      scene.transparent = false;
    }
  }
  if (scene.transparent && !image_format_keeps_alpha(format))
    issues.push_back(
        {"/background", std::string(image_format_name(format)) + " has no alpha channel; use png or webp"});
  if (!issues.empty()) return problem(issues_error(issues));

  // The same revision, query and rig make the same image (a model's mapping may change).
  const auto face = access.face(*s);
  std::string query;
  for (const auto& [k, v] : request.query) query += k + "=" + v + "&";
  const std::string etag =
      "\"r" + std::to_string(s->revision) + "-" +
      secrets::sha256_hex(request.path + "?" + query + access.context().models->rig_tag(s->model)).substr(0, 16) + "\"";
  if (auto unchanged = not_modified(request, etag)) return *unchanged;
  ParameterValues values = fit_parameters(*face, s->parameters);
  if (frame) {
    auto clip = AnimationClip::compile(s->animation, *face, values, s->scene.light);
    if (!clip.ok()) return problem(clip.error());
    const SampledFrame sampled = clip->sample(*frame);
    values = sampled.parameters;
    scene.light = sampled.light;
  }
  Response r = image_response(access.context(), face, values, scene, int(width), int(height), format);
  if (r.status == 200) {
    r.headers["ETag"] = etag;
    r.headers["Cache-Control"] = "no-cache";
  }
  return r;
}

// Everything a frame needs in the body, no session.
Response stateless_render(ApiContext& c, const Request& request) {
  json body;
  if (auto bad = read_body(request, body, true)) return *bad;
  const FaceModel& model = *c.model;
  InputIssues issues;
  const JsonReader r(body, issues);
  if (!r.object("{model?, parameters?, expression? | blend?, animation?, frame?, scene?, width?, height?, format?}"))
    return problem(issues_error(issues));
  r.only({"model", "parameters", "expression", "blend", "animation", "frame", "scene", "width", "height", "format"});
  std::shared_ptr<const FaceModel> face = c.model;
  if (const auto id = r.optional_string("model", kMaxNameLength)) {
    if (const auto entry = c.models->get(*id))
      face = entry->model;
    else
      r["model"].issue("no model '" + *id + "' (GET /api/v1/models lists them)");
  }
  if (r.has("expression") && r.has("blend")) r["blend"].issue("give expression or blend, not both");
  ParameterValues values = c.expressions->neutral().values;
  if (r.has("expression")) {
    if (const auto name = r["expression"].string(sessions::kMaxExpressionNameLength)) {
      if (const Expression* e = c.expressions->find(*name))
        values = e->values;
      else
        r["expression"].issue("unknown expression '" + *name + "'");
    }
  }
  if (r.has("blend") && r["blend"].object("of expression weights, e.g. {\"fear\": 0.5}")) {
    NamedValues weights;
    for (const auto& [name, w] : r["blend"].members())
      if (const auto weight = w.number(0, 1)) weights.emplace_back(name, *weight);
    if (issues.empty()) {
      auto blended = blend_expressions(model, *c.expressions, weights);
      if (!blended.ok())
        r["blend"].issue(blended.error().message);
      else
        values = *blended;
    }
  }
  if (r.has("parameters")) values = sessions::patch_parameters(model, values, r["parameters"]);
  Scene scene = default_scene(model);
  if (r.has("scene")) scene = sessions::patch_scene(scene, r["scene"]);
  int width = kDefaultImageSize, height = kDefaultImageSize;
  if (r.has("width"))
    if (const auto w = r["width"].whole_number(kMinImageSize, kMaxImageSize)) width = int(*w);
  if (r.has("height"))
    if (const auto h = r["height"].whole_number(kMinImageSize, kMaxImageSize)) height = int(*h);
  ImageFormat format = ImageFormat::png;
  if (r.has("format")) {
    const auto name = r["format"].string(kMaxNameLength);
    const auto f = name ? image_format_from_name(*name) : std::nullopt;
    if (!f || *f == ImageFormat::gif || *f == ImageFormat::tiff) {
      if (name) r["format"].issue("must be png, bmp, jpeg or webp");
    } else {
      format = *f;
    }
  }
  if (scene.transparent && !image_format_keeps_alpha(format))
    issues.push_back({"/scene/background", "this format has no alpha channel; use png or webp"});
  const double frame = r.optional_number("frame", 0, kMaxFrame).value_or(0);
  std::optional<Animation> animation;
  if (r.has("animation")) {
    InputIssues found;
    auto parsed = animation_from_json(body["animation"], model, &found);
    for (const InputIssue& i : found) issues.push_back({"/animation" + i.pointer, i.message});
    if (parsed.ok()) animation = *parsed;
  }
  if (!issues.empty()) return problem(issues_error(issues));
  values = fit_parameters(*face, std::move(values));
  if (animation) {
    auto clip = AnimationClip::compile(*animation, *face, values, scene.light);
    if (!clip.ok()) return problem(clip.error());
    const SampledFrame sampled = clip->sample(frame);
    values = sampled.parameters;
    scene.light = sampled.light;
  }
  return image_response(c, face, values, scene, width, height, format);
}

}  // namespace

void add_render_routes(RouteList& routes, ApiContext& c) {
  auto access = std::make_shared<SessionAccess>(c);
  for (ImageFormat format : {ImageFormat::png, ImageFormat::bmp, ImageFormat::jpeg, ImageFormat::webp})
    routes.push_back({
        .method = "GET",
        .path = kSessionPath + "/frame." + std::string(image_format_extension(format)),
        .summary = "A rendered frame of the session (" + std::string(image_format_name(format)) + ")",
        .answers = {{200, "The image; its ETag names the revision and the query", "",
                     std::string(image_mime_type(format))},
                    {304, "Not modified: If-None-Match named this image's ETag", "", ""}},
        .errors = {401, 403, 404, 422, 503},
        .query = {{"width", integer_schema(kMinImageSize, kMaxImageSize), "pixels (default 512)"},
                  {"height", integer_schema(kMinImageSize, kMaxImageSize), "pixels (default 512)"},
                  {"frame", number_schema(0, kMaxFrame), "render the animation at this frame"},
                  {"mode", enum_schema({"wireframe", "flat", "smooth", "textured"}), "override the scene's mode"},
                  {"framing", enum_schema({"face", "head", "bust"}),
                   "override the scene's framing: face (brows to chin), head, or bust"},
                  {"background", {{"type", "string"}}, "r,g,b in 0..1, or 'transparent' (png and webp)"}},
        .access = Access::session_token,
        .handler = [access, format](const Request& r) { return session_frame(*access, r, format); },
    });
  routes.push_back({
      .method = "POST",
      .path = kV1 + "/render",
      .summary = "Render a frame from the body alone (parameters, expression or blend, animation and frame, scene, "
                 "size, format)",
      .request_schema = "RenderRequest",
      .body_required = false,
      .answers = {{200, "The image, PNG unless the body's format says otherwise", "", "image/png"},
                  {200, "format: bmp", "", "image/bmp"},
                  {200, "format: jpeg", "", "image/jpeg"},
                  {200, "format: webp", "", "image/webp"}},
      .errors = {400, 413, 422, 503},
      .handler = [&c](const Request& r) { return stateless_render(c, r); },
  });
}

}  // namespace mien::http::routes
