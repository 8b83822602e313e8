// A session's animation: key frames one by one, the whole animation file, and sampled curves.
#include <charconv>
#include <cmath>

#include "http/routes/routes.hpp"
#include "http/routes/support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/io/arkit.hpp"

namespace mien::http::routes {
namespace {

// Curve samples one response may hold.
constexpr size_t kMaxCurveSamples = 100000;
// A whole animation file or a Live Link Face take: 10 000 rows of 63 numbers run to about 5 MiB.
constexpr size_t kMaxAnimationBodyBytes = size_t(8) << 20;

json keyframes_reply(const Session& s) {
  return {{"keyframes", animation_to_json(s.animation)["keyframes"]}};
}

// A key frame from a POST/PUT body; parameters it leaves out are the session's current ones
// (`s.parameters`), and `default_frame` is the frame when the body has none.
std::optional<KeyFrame> keyframe_from(const FaceModel& model, const JsonReader& body, const Session& s,
                                      std::optional<double> default_frame) {
  if (!body.object("{frame, parameters?, tangents?, light?, name?}")) return std::nullopt;
  body.only({"frame", "parameters", "tangents", "light", "name"});
  KeyFrame key;
  const size_t before = body.issues().size();
  if (body.has("frame") || !default_frame) {
    if (const auto frame = body.required_number("frame", 0, kMaxFrame)) key.frame = *frame;
  } else {
    key.frame = *default_frame;
  }
  if (const auto name = body.optional_string("name", kMaxKeyNameLength)) key.name = *name;
  if (body.has("parameters")) {
    const ParameterValues values = sessions::patch_parameters(model, s.parameters, body["parameters"]);
    for (const auto& [name, value] : body["parameters"].members())
      if (const int i = model.find_parameter(name); i >= 0) key.parameters[name] = values[size_t(i)];
  } else {
    for (size_t i = 0; i < model.parameters.size(); ++i) key.parameters[model.parameters[i].name] = s.parameters[i];
  }
  if (body.has("tangents")) key.tangents = read_key_tangents(model, key, body["tangents"]);
  if (body.has("light")) {
    const JsonReader light = body["light"];
    if (light.value() == true) {
      key.light = LightKey{s.scene.light.position, s.scene.light.color};
    } else if (light.value().is_object()) {
      // Read as the scene's light is: a scene patch {light: …}, whose pointers are the body's.
      const json as_scene = {{"light", light.value()}};
      const Scene lit = sessions::patch_scene(s.scene, JsonReader(as_scene, light.issues(), body.pointer()));
      key.light = LightKey{lit.light.position, lit.light.color};
    } else if (light.value() != false) {
      light.issue("must be true (the current light), false, or {position, color}");
    }
  }
  if (body.issues().size() > before) return std::nullopt;
  return key;
}

// "" when the key went in, else why not.
std::string insert_key(Animation& animation, KeyFrame key) {
  for (const KeyFrame& k : animation.keyframes)
    if (k.frame == key.frame)
      return "a key frame exists at frame " + format_number(key.frame) + " (PUT it to change it)";
  if (animation.keyframes.size() >= kMaxKeyFrames)
    return "the animation already has the " + std::to_string(kMaxKeyFrames) + " key frames allowed";
  animation.keyframes.push_back(std::move(key));
  std::sort(animation.keyframes.begin(), animation.keyframes.end(),
            [](const KeyFrame& a, const KeyFrame& b) { return a.frame < b.frame; });
  return "";
}

std::optional<double> path_frame(const Request& request) {
  const std::string& text = request.path_parameters.at("frame");
  double frame = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), frame);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(frame)) return std::nullopt;
  return frame;
}

Response post_keyframe(const SessionAccess& access, const Request& request) {
  json body;
  if (auto bad = read_body(request, body, false)) return *bad;
  Creation creation{true, ""};
  return access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        auto key = keyframe_from(access.model(), JsonReader(body, issues), s, std::nullopt);
        if (!key) return;
        const double frame = key->frame;
        if (std::string p = insert_key(s.animation, std::move(*key)); !p.empty())
          return issues.push_back({"/frame", p});
        creation.location = kV1 + "/sessions/" + s.id + "/keyframes/" + format_number(frame);
      },
      keyframes_reply, &creation);
}

// A change to the key frame at the path's frame: 422 for a frame that is not a number, 404
// when there is no key there.
using KeyChange = std::function<void(Session&, std::vector<KeyFrame>::iterator, InputIssues&)>;
Response change_keyframe(const SessionAccess& access, const Request& request, const KeyChange& change) {
  const auto frame = path_frame(request);
  if (!frame) return problem(issues_error({{"/frame", "the path's frame is not a number"}}));
  bool missing = false;
  Response r = access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        auto& keys = s.animation.keyframes;
        const auto at = std::find_if(keys.begin(), keys.end(), [&](const KeyFrame& k) { return k.frame == *frame; });
        if (at == keys.end()) {
          missing = true;
          issues.push_back({"", "no key frame at frame " + format_number(*frame)});
          return;
        }
        change(s, at, issues);
      },
      keyframes_reply);
  if (missing) return problem(Error{"no key frame at frame " + format_number(*frame), ErrorCode::not_found});
  return r;
}

Response put_keyframe(const SessionAccess& access, const Request& request) {
  json body;
  if (path_frame(request))  // (a bad path frame is change_keyframe's 422, checked first)
    if (auto bad = read_body(request, body, false)) return *bad;
  const FaceModel& model = access.model();
  return change_keyframe(access, request, [&](Session& s, std::vector<KeyFrame>::iterator at, InputIssues& issues) {
    // Fields the body leaves out keep the key's own values.
    Session keyed = s;
    for (const auto& [name, value] : at->parameters)
      if (const int i = model.find_parameter(name); i >= 0) keyed.parameters[size_t(i)] = value;
    json merged = body;
    if (merged.is_object() && !merged.contains("parameters")) {
      merged["parameters"] = json::object();
      for (const auto& [name, value] : at->parameters) merged["parameters"][name] = value;
    }
    if (merged.is_object() && !merged.contains("name")) merged["name"] = at->name;
    auto key = keyframe_from(model, JsonReader(merged, issues), keyed, at->frame);
    if (!key) return;
    if (!body.contains("light")) key->light = at->light;
    // Tangents the body leaves out stay, for the parameters the key still holds.
    if (!(body.is_object() && body.contains("tangents")))
      for (const auto& [name, slope] : at->tangents)
        if (key->parameters.contains(name)) key->tangents[name] = slope;
    s.animation.keyframes.erase(at);
    if (std::string p = insert_key(s.animation, std::move(*key)); !p.empty()) issues.push_back({"/frame", p});
  });
}

// The animation file, whole (PUT) or merged field by field (PATCH), read as a file is.
// A Live Link Face take (PUT …/animation as text/csv): key frames fitted to its ARKit weights,
// replacing the animation (mien/io/arkit.hpp); the fit's error comes back with it.
Response import_take(const SessionAccess& access, const Request& request) {
  const FaceModel& model = access.model();
  const auto mapping = ArkitMapping::shared(model);
  if (!mapping) return problem(Error{"the model has no ARKit mapping"});
  InputIssues issues;
  const double fps = query_number(request, "fps", kMinFps, kMaxFps, issues).value_or(0);
  if (!issues.empty()) return problem(issues_error(issues));
  auto take = parse_live_link_csv(request.body, issues, fps);
  if (!take.ok()) return problem(issues_error(issues));
  TakeFit fit;
  return access.change(
      request,
      [&](Session& s, InputIssues& change_issues) {
        auto animation = animation_from_take(model, *mapping, *take, s.parameters, fit);
        if (!animation.ok()) {
          change_issues.push_back({"", animation.error().message});
          return;
        }
        s.animation = std::move(*animation);
      },
      [&](const Session& s) {
        json reply = animation_to_json(s.animation);
        json ignored = json::array();
        for (const std::string& c : take->ignored_columns) ignored.push_back(c);
        reply["fit"] = {{"frames", fit.frames},
                        {"fps", take->fps},
                        {"rms", fit.rms},
                        {"worst", fit.worst},
                        {"worst_shape", fit.worst_shape},
                        {"worst_time", fit.worst_time},
                        {"ignored_columns", ignored}};
        return reply;
      });
}

bool is_csv(const Request& request) {
  const std::string type = request.header("content-type").value_or("");
  return type.rfind("text/csv", 0) == 0;
}

Response set_animation(const SessionAccess& access, const Request& request, bool merge) {
  if (!merge && is_csv(request)) return import_take(access, request);
  json body;
  if (auto bad = read_body(request, body, false)) return *bad;
  return access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        json document = body;
        if (merge) {
          const JsonReader patch(body, issues);
          if (!patch.object("{fps?, interpolation?, tension?, tracks?, idle?, behaviour?}")) return;
          patch.only({"fps", "interpolation", "tension", "tracks", "idle", "behaviour"});
          if (!issues.empty()) return;
          document = animation_to_json(s.animation);
          for (const auto& [key, value] : body.items()) {
            // Idle and behaviour settings merge member by member: {"idle": {"enabled": false}}
            // keeps the seed.
            if ((key == "idle" || key == "behaviour") && value.is_object())
              for (const auto& [member, setting] : value.items()) document[key][member] = setting;
            else
              document[key] = value;
          }
        }
        auto animation = animation_from_json(document, access.model(), &issues);
        if (!animation.ok()) return;
        // A recorded clip's sound must be in the session already (the form's job puts it there).
        for (size_t i = 0; i < animation->speech.size(); ++i) {
          const std::string& sha = animation->speech[i].audio;
          if (sha.empty() || std::any_of(s.animation.speech.begin(), s.animation.speech.end(),
                                         [&](const SpeechClip& c) { return c.audio == sha; }))
            continue;
          auto stored = access.context().sessions->recording(s.id, sha);
          if (stored.ok() && *stored) continue;
          issues.push_back({"/speech/" + std::to_string(i) + "/audio",
                            "no recording with this SHA-256 is in the session: send the sound with its timing to "
                            "POST /api/v1/sessions/{id}/speech (multipart/form-data)"});
        }
        if (issues.empty()) s.animation = *animation;
      },
      [](const Session& s) { return animation_to_json(s.animation); });
}

Response curves(const SessionAccess& access, const Request& request) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  const FaceModel& model = access.model();
  InputIssues issues;
  const double from = query_number(request, "from", 0, kMaxFrame, issues).value_or(0);
  const double to =
      query_number(request, "to", 0, kMaxFrame, issues).value_or(std::max(1.0, s->animation.last_frame()));
  const double step = query_number(request, "step", 0.01, kMaxFrame, issues).value_or(1);
  std::vector<int> wanted;
  const std::string list = request.query_value("parameters").value_or("");
  for (size_t start = 0; start < list.size();) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, comma - start);
    if (const int index = model.find_parameter(name); index >= 0)
      wanted.push_back(index);
    else
      issues.push_back({"/parameters", "unknown parameter '" + name.substr(0, 64) + "'"});
    start = comma + 1;
  }
  if (list.empty()) issues.push_back({"/parameters", "name the parameters, e.g. ?parameters=jawangle,smile"});
  if (to < from) issues.push_back({"/to", "must not be before from"});
  const FrameRange range{from, to, step};
  const size_t count = issues.empty() ? range.count() : 0;
  if (count > kMaxCurveSamples)
    issues.push_back({"/step", std::to_string(count) + " samples is more than the " + std::to_string(kMaxCurveSamples) +
                                   " allowed"});
  // ?light=true adds the sampled light per frame (for playback that is lit as the frames are).
  const bool with_light = query_choice(request, "light", {"true", "false"}, issues).value_or("false") == "true";
  if (!issues.empty()) return problem(issues_error(issues));
  auto clip = AnimationClip::compile(s->animation, model, s->parameters, s->scene.light);
  if (!clip.ok()) return problem(clip.error());
  json frames = json::array(), curves = json::object(), keys = json::object(), tangents = json::object();
  json light_positions = json::array(), light_colors = json::array();
  SampledFrame sampled;
  sampled.parameters.resize(model.parameters.size());
  std::vector<std::vector<double>> values(wanted.size());
  for (size_t i = 0; i < count; ++i) {
    const double f = range.frame(i);
    frames.push_back(f);
    clip->sample_into(f, sampled);
    for (size_t w = 0; w < wanted.size(); ++w) values[w].push_back(sampled.parameters[size_t(wanted[w])]);
    if (with_light) {
      const glm::vec3 p = sampled.light.position, c = sampled.light.color;
      light_positions.push_back({p.x, p.y, p.z});
      light_colors.push_back({c.r, c.g, c.b});
    }
  }
  for (size_t w = 0; w < wanted.size(); ++w) {
    const std::string& name = model.parameters[size_t(wanted[w])].name;
    curves[name] = values[w];
    json k = json::array();
    for (const Key& key : clip->keys_of(size_t(wanted[w]))) k.push_back({key.frame, key.value});
    keys[name] = k;
    // The slope the curve leaves each key at (set there or its interpolation's own); none for the
    // kinds without tangents.
    const TrackCurve curve = clip->curve_of(size_t(wanted[w]));
    tangents[name] = has_tangents(curve.interpolation) ? json(curve.tangents()) : json::array();
  }
  json body = {{"frames", frames}, {"curves", curves}, {"keys", keys}, {"tangents", tangents}};
  if (with_light) body["light"] = {{"position", light_positions}, {"color", light_colors}};
  return access.with_etag(body, *s);
}

}  // namespace

void add_animation_routes(RouteList& routes, ApiContext& c) {
  auto access = std::make_shared<SessionAccess>(c);
  const std::string keyframes = kSessionPath + "/keyframes";
  routes.push_back({
      .method = "GET",
      .path = keyframes,
      .summary = "The key frames",
      .answers = {{200, "The key frames, by frame", "KeyFrames"}},
      .errors = kSessionReadErrors,
      .access = Access::session_token,
      .handler = [access](const Request& r) { return access->reply(r, keyframes_reply); },
  });
  routes.push_back({
      .method = "POST",
      .path = keyframes,
      .summary = "Add a key frame {frame, parameters?, light?, name?}",
      .request_schema = "KeyFrameInput",
      .answers = {{201, "Added; Location names the new key frame", "KeyFrames"}},
      .errors = kSessionChangeErrors,
      .access = Access::session_token,
      .conditional = true,
      .handler = [access](const Request& r) { return post_keyframe(*access, r); },
  });
  routes.push_back({
      .method = "PUT",
      .path = keyframes + "/{frame}",
      .summary = "Change (or move) a key frame",
      .request_schema = "KeyFrameChange",
      .answers = {{200, "The key frames after the change", "KeyFrames"}},
      .errors = kSessionChangeErrors,
      .access = Access::session_token,
      .conditional = true,
      .handler = [access](const Request& r) { return put_keyframe(*access, r); },
  });
  routes.push_back({
      .method = "DELETE",
      .path = keyframes + "/{frame}",
      .summary = "Delete a key frame",
      .answers = {{200, "The key frames that are left", "KeyFrames"}},
      .errors = {401, 403, 404, 412, 422},
      .access = Access::session_token,
      .conditional = true,
      .handler =
          [access](const Request& r) {
            return change_keyframe(*access, r, [](Session& s, std::vector<KeyFrame>::iterator at, InputIssues&) {
              s.animation.keyframes.erase(at);
            });
          },
  });
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/animation",
      .summary = "The animation file",
      .answers = {{200, "Exactly the animation file (PUT takes it back as it is); the revision is in the ETag",
                   "Animation"}},
      .errors = kSessionReadErrors,
      .access = Access::session_token,
      .handler =
          [access](const Request& r) {
            const auto s = access->read(r);
            if (!s.ok()) return s.problem;
            Response response = Response::json(200, animation_to_json(s->animation));
            response.headers["ETag"] = etag_of(s->revision);
            return response;
          },
  });
  for (const bool merge : {false, true})
    routes.push_back({
        .method = merge ? "PATCH" : "PUT",
        .path = kSessionPath + "/animation",
        .summary = merge ? "Change fps, interpolation, tension, tracks or idle life"
                         : "Load an animation file; or, as text/csv, a Live Link Face take: key frames fitted to its "
                           "ARKit weights (?fps= overrides the take's rate)",
        .request_schema = merge ? "AnimationPatch" : "Animation",
        .other_bodies = merge ? std::vector<std::string>{} : std::vector<std::string>{"text/csv"},
        .max_body_bytes = merge ? 0 : kMaxAnimationBodyBytes,
        .answers = {{200,
                     merge ? "The animation after the change"
                           : "The animation after the change (with `fit` for a take)",
                     "AnimationRevised"}},
        .errors = kSessionChangeErrors,
        .query = merge ? std::vector<QueryParameter>{}
                       : std::vector<QueryParameter>{{"fps", number_schema(kMinFps, kMaxFps),
                                                      "a take's frame rate (default: read from its timecodes)"}},
        .access = Access::session_token,
        .conditional = true,
        .handler = [access, merge](const Request& r) { return set_animation(*access, r, merge); },
    });
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/curves",
      .summary = "Sampled curves and keys of some parameters",
      .answers = {{200, "One value per sampled frame and parameter, and each parameter's keys", "Curves"}},
      .errors = {401, 403, 404, 422},
      .query = {{"parameters", {{"type", "string"}}, "comma-separated parameter names (required)"},
                {"from", number_schema(0, kMaxFrame), "first frame (default 0)"},
                {"to", number_schema(0, kMaxFrame), "last frame (default: the last key's)"},
                {"step", number_schema(0.01, kMaxFrame), "frames between samples (default 1)"},
                {"light", enum_schema({"true", "false"}), "also sample the light"}},
      .access = Access::session_token,
      .handler = [access](const Request& r) { return curves(*access, r); },
  });
}

}  // namespace mien::http::routes
