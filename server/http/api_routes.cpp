#include "http/api_routes.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <type_traits>

#include "mien/deform.hpp"

#include "http/problem.hpp"
#include "http/response_cache.hpp"
#include "mien/model_json.hpp"

namespace mien::http {
namespace {

using nlohmann::json;
using sessions::FieldProblem;
using sessions::Session;

// Limits on what one response may hold: a clip of positions and normals (64 MiB) and curve samples.
constexpr size_t kMaxClipBytes = size_t(64) << 20;
constexpr size_t kMaxCurveSamples = 100000;
// A comment line on an idle event stream this often. It is also how a stream finds its client
// gone (the second write after a close fails), which frees the thread it holds: keep it short.
constexpr auto kHeartbeat = std::chrono::seconds(3);
// The longest a GET …/mesh?after= waits for a newer revision before answering with the current one.
constexpr auto kLongPoll = std::chrono::seconds(10);

std::string etag_of(int64_t revision) {
  return "\"r" + std::to_string(revision) + "\"";
}

// A revision no session has: what an If-Match that names no current ETag is compared as.
constexpr int64_t kNoRevision = -1;

std::string trim(const std::string& s) {
  const size_t first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  return s.substr(first, s.find_last_not_of(" \t") - first + 1);
}

// The revision of a strong ETag of this API ("r12"); a weak one (W/"r12") never matches.
std::optional<int64_t> revision_of_etag(const std::string& tag) {
  const std::string& t = tag;
  if (t.size() < 4 || t.front() != '"' || t.back() != '"' || t[1] != 'r') return std::nullopt;
  int64_t revision = 0;
  const auto r = std::from_chars(t.data() + 2, t.data() + t.size() - 1, revision);
  if (r.ec != std::errc() || r.ptr != t.data() + t.size() - 1) return std::nullopt;
  return revision;
}

std::vector<FieldError> field_errors(const std::vector<FieldProblem>& problems) {
  std::vector<FieldError> out;
  for (const auto& p : problems) out.push_back({p.pointer, p.message});
  return out;
}

// The body as JSON: empty bodies are {} when allowed; malformed JSON is a 400 with its position.
std::optional<Response> parse_body(const Request& request, json& body, bool empty_allowed) {
  if (request.body.empty()) {
    if (empty_allowed) {
      body = json::object();
      return std::nullopt;
    }
    return problem(400, "Bad Request", "the request needs a JSON body");
  }
  try {
    body = json::parse(request.body);
  } catch (const json::parse_error& e) {
    return problem(400, "Bad Request", "malformed JSON at byte " + std::to_string(e.byte));
  } catch (const json::exception& e) {
    return problem(400, "Bad Request", std::string("malformed JSON: ") + e.what());
  }
  return std::nullopt;
}

// A real number from the query string, within a range, or an error message.
std::optional<std::string> query_number(const Request& request, const std::string& name, double min, double max,
                                        double& out) {
  const auto text = request.query_value(name);
  if (!text) return std::nullopt;
  double value = 0;
  const auto r = std::from_chars(text->data(), text->data() + text->size(), value);
  if (r.ec != std::errc() || r.ptr != text->data() + text->size() || !std::isfinite(value))
    return name + ": '" + *text + "' is not a number";
  if (value < min || value > max)
    return name + ": value " + format_number(value) + " is outside its range " + format_number(min) + ".." +
           format_number(max);
  out = value;
  return std::nullopt;
}

class Api {
 public:
  explicit Api(ApiContext& context) : c_(context) {}

  // --- helpers ------------------------------------------------------------------------------
  // Authorises a request on /sessions/{id}; returns a problem response when it may not proceed.
  std::optional<Response> authorise(const Request& request) const {
    const std::string& id = request.path_parameters.at("id");
    std::optional<std::string> bearer;
    if (const auto header = request.header("authorization"); header && header->rfind("Bearer ", 0) == 0)
      bearer = header->substr(7);
    switch (c_.sessions->check(id, bearer)) {
      case sessions::Access::granted:
        return std::nullopt;
      case sessions::Access::no_session:
        return not_found("no session " + id);
      case sessions::Access::missing_token: {
        Response r = problem(401, "Unauthorized", "this session needs 'Authorization: Bearer <token>'");
        r.headers["WWW-Authenticate"] = "Bearer";
        return r;
      }
      case sessions::Access::wrong_token:
        return problem(403, "Forbidden", "the token does not open this session");
    }
    return problem(403, "Forbidden", "no access");
  }

  // Authorises a request on /sessions/{id} and reads the session, or gives the problem response.
  struct SessionOrProblem {
    std::optional<Session> session;
    Response problem;
    bool ok() const { return session.has_value(); }
    const Session& operator*() const { return *session; }
    const Session* operator->() const { return &*session; }
    const Response& error() const { return problem; }
  };
  SessionOrProblem read_session(const Request& request) const {
    if (auto denied = authorise(request)) return {std::nullopt, *denied};
    auto s = c_.sessions->get(request.path_parameters.at("id"));
    if (!s) return {std::nullopt, not_found("no session " + request.path_parameters.at("id"))};
    return {std::move(s), {}};
  }

  // If-Match (RFC 9110 §13.1.1): "*" or a list of entity tags, compared strongly. The change
  // goes ahead only from the session's current revision when its tag is listed; any other
  // value, in this API's form or not, makes the change fail as stale (412).
  std::optional<int64_t> if_match(const Request& request) const {
    const auto header = request.header("if-match");
    if (!header || trim(*header) == "*") return std::nullopt;
    const auto current = c_.sessions->get(request.path_parameters.at("id"));
    if (current) {
      size_t start = 0;
      while (start <= header->size()) {
        const size_t comma = std::min(header->find(',', start), header->size());
        if (revision_of_etag(trim(header->substr(start, comma - start))) == current->revision)
          return current->revision;
        start = comma + 1;
      }
    }
    return kNoRevision;
  }

  // Runs a validated change; maps stale revisions to 412 and problems to 422.
  // `created` (when set) says whether the change made a new resource at that Location: 201.
  struct Created {
    bool is_new = false;
    std::string location;
  };
  Response mutate(const Request& request, const std::function<void(Session&, std::vector<FieldProblem>&)>& change,
                  const std::function<json(const Session&)>& reply, const Created* created = nullptr) {
    if (auto denied = authorise(request)) return *denied;
    const std::optional<int64_t> revision = if_match(request);
    const std::string gesture = request.header("x-mien-gesture").value_or("");
    if (gesture.size() > 64) return validation_problem({{"/headers/X-Mien-Gesture", "must be at most 64 characters"}});
    std::vector<FieldProblem> problems;
    auto result = c_.sessions->mutate(
        request.path_parameters.at("id"), revision,
        [&](Session& s) {
          change(s, problems);
          return problems.empty() ? std::string() : std::string("invalid");
        },
        changed_part(request), gesture);
    if (!result.ok()) {
      if (result.error().message == sessions::SessionService::kStale) {
        const auto current = c_.sessions->get(request.path_parameters.at("id"));
        Response r = problem(412, "Precondition Failed",
                             "If-Match names no current ETag of this session: it is at " +
                                 (current ? etag_of(current->revision) : std::string("no revision")));
        if (current) r.headers["ETag"] = etag_of(current->revision);
        return r;
      }
      if (!problems.empty()) return validation_problem(field_errors(problems));
      return problem(500, "Internal Server Error", result.error().message);
    }
    json body = reply(*result);
    body["revision"] = result->revision;
    const bool is_new = created && created->is_new;
    Response r = Response::json(is_new ? 201 : 200, body);
    r.headers["ETag"] = etag_of(result->revision);
    if (is_new) r.headers["Location"] = created->location;
    return r;
  }

  // What a change touched, for the events: the path segment after the session id.
  static std::string changed_part(const Request& request) {
    const std::string marker = "/sessions/" + request.path_parameters.at("id") + "/";
    const size_t at = request.path.find(marker);
    if (at == std::string::npos) return "state";
    const std::string rest = request.path.substr(at + marker.size());
    return rest.substr(0, rest.find('/'));
  }

  // GET /sessions/{id}/events: a server-sent event per change, a comment every few seconds
  // so proxies keep the connection open.
  Response events(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    auto listener = c_.sessions->listen(s->id);
    Response r;
    r.content_type = "text/event-stream";
    r.headers["Cache-Control"] = "no-cache";
    r.headers["X-Accel-Buffering"] = "no";  // nginx: pass events through at once
    const json hello = {{"revision", s->revision}, {"changed", "connected"}};
    r.stream = [listener, hello](const std::function<bool(const std::string&)>& write) {
      if (!write("retry: 2000\nevent: hello\ndata: " + hello.dump() + "\n\n")) return;
      auto last = std::chrono::steady_clock::now();
      while (!listener->closed()) {
        const std::string event = listener->next(std::chrono::milliseconds(250));
        if (!event.empty()) {
          if (!write(event)) return;
          last = std::chrono::steady_clock::now();
        } else if (std::chrono::steady_clock::now() - last > kHeartbeat) {
          if (!write(": keep-alive\n\n")) return;
          last = std::chrono::steady_clock::now();
        }
      }
      // Deliver what was queued before the close (the "deleted" notice).
      for (std::string event; !(event = listener->next(std::chrono::milliseconds(0))).empty();)
        if (!write(event)) return;
    };
    return r;
  }

  Response with_etag(json body, const Session& s) {
    body["revision"] = s.revision;
    Response r = Response::json(200, body);
    r.headers["ETag"] = etag_of(s.revision);
    return r;
  }

  const FaceModel& model() const { return *c_.model; }

  // --- routes -------------------------------------------------------------------------------
  Response health(const Request&) {
    return Response::json(200, {{"status", "ok"}, {"sessions", c_.sessions->count()}, {"version", "0.1.0"}});
  }

  Response openapi(const Request&) { return Response::json(200, c_.openapi); }

  Response model_info(const Request&) { return Response::json(200, describe_model(model())); }

  Response expressions(const Request&) {
    return Response::json(200, {{"expressions", describe_expressions(model(), *c_.expressions)}});
  }

  Response create_session(const Request& request) {
    if (!c_.api_key.empty()) {
      const auto key = request.header("x-api-key");
      const auto auth = request.header("authorization");
      if (!(key && *key == c_.api_key) && !(auth && *auth == "Bearer " + c_.api_key)) {
        Response r = problem(401, "Unauthorized", "creating sessions needs the server's API key (X-API-Key)");
        r.headers["WWW-Authenticate"] = "Bearer";
        return r;
      }
    }
    json body;
    if (auto bad = parse_body(request, body, true)) return *bad;
    if (!body.is_object()) return validation_problem({{"", "the body must be a JSON object"}});
    std::vector<FieldProblem> problems;
    sessions::reject_unknown_fields(body, "", {"parameters", "scene", "animation"}, problems);
    Session initial;
    initial.parameters = c_.expressions->neutral().values;
    initial.scene = default_scene(model());
    if (body.contains("parameters"))
      initial.parameters =
          sessions::patch_parameters(model(), initial.parameters, body["parameters"], "/parameters", problems);
    if (body.contains("scene")) initial.scene = sessions::patch_scene(initial.scene, body["scene"], "/scene", problems);
    if (body.contains("animation")) {
      InputIssues issues;
      auto animation = animation_from_json(body["animation"], model(), &issues);
      for (const auto& i : issues) problems.push_back({"/animation" + i.pointer, i.message});
      if (animation.ok()) initial.animation = *animation;
    }
    if (!problems.empty()) return validation_problem(field_errors(problems));
    auto created = c_.sessions->create(initial);
    if (!created.ok()) return problem(500, "Internal Server Error", created.error().message);
    const auto& [session, token] = *created;
    json reply = sessions::state_to_json(session, model());
    reply["id"] = session.id;
    reply["token"] = token;
    Response r = Response::json(201, reply);
    r.headers["Location"] = "/api/v1/sessions/" + session.id;
    r.headers["ETag"] = etag_of(session.revision);
    return r;
  }

  Response get_session(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    json body = sessions::state_to_json(*s, model());
    body["id"] = s->id;
    return with_etag(body, *s);
  }

  Response delete_session(const Request& request) {
    if (auto denied = authorise(request)) return *denied;
    if (Status st = c_.sessions->remove(request.path_parameters.at("id")); !st.ok())
      return problem(500, "Internal Server Error", st.error().message);
    Response r;
    r.status = 204;
    r.content_type = "";
    return r;
  }

  Response get_parameters(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    double frame = 0;
    if (auto bad = query_number(request, "frame", 0, 1e9, frame)) return validation_problem({{"/frame", *bad}});
    if (request.query_value("frame")) {
      auto clip = AnimationClip::compile(s->animation, model(), s->parameters, s->scene.light);
      if (!clip.ok()) return problem(500, "Internal Server Error", clip.error().message);
      const SampledFrame sampled = clip->sample(frame);
      const glm::vec3 p = sampled.light.position, c = sampled.light.color;
      return with_etag({{"frame", frame},
                        {"parameters", sessions::parameters_to_json(model(), sampled.parameters)},
                        {"light", {{"position", {p.x, p.y, p.z}}, {"color", {c.r, c.g, c.b}}}}},
                       *s);
    }
    return with_etag({{"parameters", sessions::parameters_to_json(model(), s->parameters)}}, *s);
  }

  Response put_parameters(const Request& request, bool merge) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          const ParameterValues base = merge ? s.parameters : c_.expressions->neutral().values;
          s.parameters = sessions::patch_parameters(model(), base, body, "", problems);
        },
        [&](const Session& s) {
          return json{{"parameters", sessions::parameters_to_json(model(), s.parameters)}};
        });
  }

  Response apply_expression(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          if (!body.is_object() || (body.contains("name") == body.contains("blend"))) {
            problems.push_back({"", "give either {\"name\": \"happy\"} or {\"blend\": {\"fear\": 0.5, \"sad\": 0.5}}"});
            return;
          }
          sessions::reject_unknown_fields(body, "", {"name", "blend"}, problems);
          auto lookup = [&](const std::string& name) -> const ParameterValues* {
            if (const auto custom = s.expressions.find(name); custom != s.expressions.end()) return &custom->second;
            const Expression* preset = c_.expressions->find(name);
            return preset ? &preset->values : nullptr;
          };
          if (body.contains("name")) {
            if (!body["name"].is_string()) return problems.push_back({"/name", "must be a string"});
            const ParameterValues* values = lookup(body["name"].get<std::string>());
            if (!values)
              return problems.push_back({"/name", "unknown expression '" + body["name"].get<std::string>() + "'"});
            s.parameters = *values;
            return;
          }
          if (!body["blend"].is_object() || body["blend"].empty())
            return problems.push_back({"/blend", "must be an object of expression weights, e.g. {\"fear\": 0.5}"});
          std::vector<BlendTerm> terms;
          for (const auto& [name, weight] : body["blend"].items()) {
            const std::string at = "/blend/" + name;
            const ParameterValues* values = lookup(name);
            if (!values) {
              problems.push_back({at, "unknown expression '" + name + "'"});
              continue;
            }
            if (!weight.is_number() || !(weight.get<double>() >= 0.0 && weight.get<double>() <= 1.0)) {
              problems.push_back({at, "weight must be a number in 0..1"});
              continue;
            }
            terms.push_back({values, weight.get<double>()});
          }
          if (!problems.empty()) return;
          auto blended = blend_parameters(model(), c_.expressions->neutral().values, terms);
          if (!blended.ok()) return problems.push_back({"/blend", blended.error().message});
          s.parameters = *blended;
        },
        [&](const Session& s) {
          return json{{"parameters", sessions::parameters_to_json(model(), s.parameters)}};
        });
  }

  Response get_scene(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    return with_etag({{"scene", sessions::scene_to_json(s->scene)}}, *s);
  }

  Response patch_scene(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          s.scene = sessions::patch_scene(s.scene, body, "", problems);
        },
        [&](const Session& s) {
          return json{{"scene", sessions::scene_to_json(s.scene)}};
        });
  }

  // --- key frames and animation --------------------------------------------------------------
  static std::string frame_key(double frame) { return format_number(frame); }

  // A key frame from a POST/PUT body; parameters default to the session's current ones.
  std::optional<KeyFrame> keyframe_from(const json& body, const Session& s, std::vector<FieldProblem>& problems,
                                        std::optional<double> default_frame) {
    if (!body.is_object()) {
      problems.push_back({"", "must be an object {frame, parameters?, light?, name?}"});
      return std::nullopt;
    }
    sessions::reject_unknown_fields(body, "", {"frame", "parameters", "light", "name"}, problems);
    KeyFrame key;
    if (body.contains("frame")) {
      if (!body["frame"].is_number() || !std::isfinite(body["frame"].get<double>()) || body["frame"].get<double>() < 0)
        problems.push_back({"/frame", "must be a finite number ≥ 0"});
      else
        key.frame = body["frame"].get<double>();
    } else if (default_frame) {
      key.frame = *default_frame;
    } else {
      problems.push_back({"/frame", "is required"});
    }
    if (body.contains("name")) {
      if (body["name"].is_string())
        key.name = body["name"].get<std::string>();
      else
        problems.push_back({"/name", "must be a string"});
    }
    const ParameterValues values =
        body.contains("parameters")
            ? sessions::patch_parameters(model(), s.parameters, body["parameters"], "/parameters", problems)
            : s.parameters;
    if (body.contains("parameters") && body["parameters"].is_object()) {
      for (const auto& [name, value] : body["parameters"].items()) {
        const int i = model().find_parameter(name);
        if (i >= 0) key.parameters[name] = values[size_t(i)];
      }
    } else if (!body.contains("parameters")) {
      for (size_t i = 0; i < model().parameters.size(); ++i) key.parameters[model().parameters[i].name] = values[i];
    }
    if (body.contains("light")) {
      const json& light = body["light"];
      if (light == true) {
        key.light = LightKey{s.scene.light.position, s.scene.light.color};
      } else if (light.is_object()) {
        std::vector<FieldProblem> light_problems;
        const Scene lit = sessions::patch_scene(s.scene, json{{"light", light}}, "", light_problems);
        for (auto& p : light_problems) problems.push_back(p);
        key.light = LightKey{lit.light.position, lit.light.color};
      } else if (light != false) {
        problems.push_back({"/light", "must be true (the current light) or {position, color}"});
      }
    }
    return key;
  }

  static std::string insert_key(Animation& animation, KeyFrame key) {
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

  json keyframes_json(const Session& s) { return {{"keyframes", animation_to_json(s.animation)["keyframes"]}}; }

  Response get_keyframes(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    return with_etag(keyframes_json(*s), *s);
  }

  Response post_keyframe(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    Created created{true, ""};
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          auto key = keyframe_from(body, s, problems, std::nullopt);
          if (!problems.empty() || !key) return;
          if (std::string p = insert_key(s.animation, *key); !p.empty()) return problems.push_back({"/frame", p});
          created.location = "/api/v1/sessions/" + s.id + "/keyframes/" + frame_key(key->frame);
        },
        [&](const Session& s) { return keyframes_json(s); }, &created);
  }

  std::optional<double> path_frame(const Request& request) {
    const std::string& text = request.path_parameters.at("frame");
    double frame = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), frame);
    if (r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(frame)) return std::nullopt;
    return frame;
  }

  // A change to the key frame at the path's frame: 422 for a frame that is not a number, 404 when
  // there is no key there; `change` gets the key (an iterator into the session's key frames).
  using KeyChange = std::function<void(Session&, std::vector<KeyFrame>::iterator, std::vector<FieldProblem>&)>;
  Response mutate_keyframe(const Request& request, const KeyChange& change) {
    const auto frame = path_frame(request);
    if (!frame) return validation_problem({{"/frame", "the path's frame is not a number"}});
    bool missing = false;
    Response r = mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          auto& keys = s.animation.keyframes;
          const auto at = std::find_if(keys.begin(), keys.end(), [&](const KeyFrame& k) { return k.frame == *frame; });
          if (at == keys.end()) {
            missing = true;
            problems.push_back({"", "no key frame at frame " + format_number(*frame)});
            return;
          }
          change(s, at, problems);
        },
        [&](const Session& s) { return keyframes_json(s); });
    if (missing) return not_found("no key frame at frame " + format_number(*frame));
    return r;
  }

  Response put_keyframe(const Request& request) {
    json body;
    if (path_frame(request))  // (a bad path frame is mutate_keyframe's 422, checked first)
      if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate_keyframe(request,
                           [&](Session& s, std::vector<KeyFrame>::iterator at, std::vector<FieldProblem>& problems) {
                             // Fields the body leaves out keep the key's own values.
                             Session keyed = s;
                             for (const auto& [name, value] : at->parameters) {
                               const int i = model().find_parameter(name);
                               if (i >= 0) keyed.parameters[size_t(i)] = value;
                             }
                             json merged = body;
                             if (merged.is_object() && !merged.contains("parameters")) {
                               merged["parameters"] = json::object();
                               for (const auto& [name, value] : at->parameters) merged["parameters"][name] = value;
                             }
                             if (merged.is_object() && !merged.contains("name")) merged["name"] = at->name;
                             auto key = keyframe_from(merged, keyed, problems, at->frame);
                             if (!problems.empty() || !key) return;
                             if (!body.contains("light")) key->light = at->light;
                             s.animation.keyframes.erase(at);
                             if (std::string p = insert_key(s.animation, *key); !p.empty())
                               problems.push_back({"/frame", p});
                           });
  }

  Response delete_keyframe(const Request& request) {
    return mutate_keyframe(request, [](Session& s, std::vector<KeyFrame>::iterator at, std::vector<FieldProblem>&) {
      s.animation.keyframes.erase(at);
    });
  }

  Response get_animation(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    // Exactly the animation file (PUT takes it back as it is): the revision is in the ETag only.
    Response r = Response::json(200, animation_to_json(s->animation));
    r.headers["ETag"] = etag_of(s->revision);
    return r;
  }

  Response put_animation(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          InputIssues issues;
          auto animation = animation_from_json(body, model(), &issues);
          for (const auto& i : issues) problems.push_back({i.pointer, i.message});
          if (animation.ok()) s.animation = *animation;
        },
        [&](const Session& s) { return animation_to_json(s.animation); });
  }

  Response patch_animation(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, false)) return *bad;
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          if (!body.is_object())
            return problems.push_back({"", "must be an object {fps?, interpolation?, tension?, tracks?}"});
          json merged = animation_to_json(s.animation);
          for (const auto& [key, value] : body.items()) {
            if (key != "fps" && key != "interpolation" && key != "tension" && key != "tracks") {
              problems.push_back({"/" + key, "unknown field '" + key + "'"});
              continue;
            }
            merged[key] = value;
          }
          if (!problems.empty()) return;
          InputIssues issues;
          auto animation = animation_from_json(merged, model(), &issues);
          for (const auto& i : issues) problems.push_back({i.pointer, i.message});
          if (animation.ok()) s.animation = *animation;
        },
        [&](const Session& s) { return animation_to_json(s.animation); });
  }

  // --- custom expressions ---------------------------------------------------------------------
  static bool valid_name(const std::string& name) {
    if (name.empty() || name.size() > 64) return false;
    for (char ch : name)
      if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '_') return false;
    return true;
  }

  Response get_custom_expression(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    const std::string& name = request.path_parameters.at("name");
    const auto found = s->expressions.find(name);
    if (found == s->expressions.end()) return not_found("no expression '" + name + "' in this session");
    return with_etag({{"name", name}, {"parameters", sessions::parameters_to_json(model(), found->second)}}, *s);
  }

  Response put_custom_expression(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, true)) return *bad;
    const std::string name = request.path_parameters.at("name");
    Created created{false, "/api/v1/sessions/" + request.path_parameters.at("id") + "/expressions/" + name};
    return mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          created.is_new = !s.expressions.contains(name);
          if (!valid_name(name)) return problems.push_back({"", "an expression name is 1..64 letters, digits, - or _"});
          if (c_.expressions->find(name))
            return problems.push_back({"", "'" + name + "' is a preset; choose another name"});
          if (!body.is_object()) return problems.push_back({"", "must be an object {parameters?}"});
          sessions::reject_unknown_fields(body, "", {"parameters"}, problems);
          const ParameterValues values = body.contains("parameters")
                                             ? sessions::patch_parameters(model(), c_.expressions->neutral().values,
                                                                          body["parameters"], "/parameters", problems)
                                             : s.parameters;
          if (problems.empty()) s.expressions[name] = values;
        },
        [&](const Session& s) {
          return json{{"name", name}, {"parameters", sessions::parameters_to_json(model(), s.expressions.at(name))}};
        },
        &created);
  }

  Response delete_custom_expression(const Request& request) {
    const std::string name = request.path_parameters.at("name");
    bool missing = false;
    Response r = mutate(
        request,
        [&](Session& s, std::vector<FieldProblem>& problems) {
          if (s.expressions.erase(name) == 0) {
            missing = true;
            problems.push_back({"", "no such expression"});
          }
        },
        [&](const Session& s) {
          json names = json::array();
          for (const auto& [n, v] : s.expressions) names.push_back(n);
          return json{{"expressions", names}};
        });
    if (missing) return not_found("no expression '" + name + "' in this session");
    return r;
  }

  // --- undo / redo ----------------------------------------------------------------------------
  Response history_step(const Request& request, bool back) {
    if (auto denied = authorise(request)) return *denied;
    const std::optional<int64_t> revision = if_match(request);
    auto result = back ? c_.sessions->undo(request.path_parameters.at("id"), revision)
                       : c_.sessions->redo(request.path_parameters.at("id"), revision);
    if (!result.ok()) {
      if (result.error().message == sessions::SessionService::kStale)
        return problem(412, "Precondition Failed", "If-Match names no current ETag of this session");
      if (result.error().message == "nothing")
        return problem(409, "Conflict", back ? "there is nothing to undo" : "there is nothing to redo");
      return problem(500, "Internal Server Error", result.error().message);
    }
    json body = sessions::state_to_json(*result, model());
    body["id"] = result->id;
    return with_etag(body, *result);
  }

  // --- meshes and curves ------------------------------------------------------------------------
  static Response floats(const std::vector<float>& values, size_t vertex_count, size_t frames) {
    Response r;
    r.content_type = "application/octet-stream";
    r.body.assign(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
    r.headers["X-Mien-Vertex-Count"] = std::to_string(vertex_count);
    r.headers["X-Mien-Frame-Count"] = std::to_string(frames);
    return r;
  }

  static void append(std::vector<float>& out, const std::vector<glm::vec3>& v) {
    static_assert(sizeof(glm::vec3) == 3 * sizeof(float));
    const float* first = v.empty() ? nullptr : &v.front().x;
    out.insert(out.end(), first, first + 3 * v.size());
  }

  Response model_mesh(const Request& request) {
    const std::string format = request.query_value("format").value_or("json");
    const FaceModel& m = model();
    if (format == "f32") {
      std::vector<float> out;
      append(out, m.rest_positions);
      append(out, m.rest_normals);
      return floats(out, m.vertex_count(), 1);
    }
    if (format != "json") return validation_problem({{"/format", "must be json or f32"}});
    json surfaces = json::array();
    for (const Surface& s : m.surfaces) {
      const glm::vec3 c = s.material.base_color;
      surfaces.push_back({{"name", s.name},
                          {"first_vertex", s.first_vertex},
                          {"vertex_count", s.vertex_count},
                          {"first_index", s.first_index},
                          {"index_count", s.index_count},
                          {"material",
                           {{"color", {c.r, c.g, c.b}},
                            {"skin_tinted", s.material.skin_tinted},
                            {"specular", s.material.specular_scale},
                            {"double_sided", s.material.double_sided},
                            {"texture", s.material.texture.empty() ? json(nullptr)
                                                                   : json("/api/v1/model/textures/" +
                                                                          s.material.texture.filename().string())}}}});
    }
    std::vector<float> positions, normals, uvs;
    append(positions, m.rest_positions);
    append(normals, m.rest_normals);
    for (const glm::vec2& uv : m.uvs) uvs.insert(uvs.end(), {uv.x, uv.y});
    return Response::json(200, {{"vertices", m.vertex_count()},
                                {"positions", positions},
                                {"normals", normals},
                                {"uvs", uvs},
                                {"indices", m.indices},
                                {"surfaces", surfaces},
                                {"skin_color", {m.skin_color.r, m.skin_color.g, m.skin_color.b}}});
  }

  Response model_texture(const Request& request) {
    const std::string& file = request.path_parameters.at("file");
    for (const Surface& s : model().surfaces) {
      if (s.material.texture.empty() || s.material.texture.filename().string() != file) continue;
      std::ifstream in(s.material.texture, std::ios::binary);
      Response r;
      r.content_type = "image/png";
      r.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      r.headers["Cache-Control"] = "public, max-age=3600";
      return r;
    }
    return not_found("no texture " + file);
  }

  // Positions and normals at frames `from`, `from + step`, … ≤ `to` (one frame without an animation).
  Response session_mesh(const Request& request, bool clip) {
    // ?after=R waits (up to kLongPoll) for a revision newer than R: an editor sends a change and
    // asks for the mesh it makes at the same time, one round trip instead of two.
    double after = -1;
    if (auto bad = query_number(request, "after", 0, 9e15, after)) return validation_problem({{"/after", *bad}});
    if (after >= 0 && after != std::floor(after)) return validation_problem({{"/after", "must be a whole revision"}});
    std::shared_ptr<sessions::Listener> listener;
    if (after >= 0 && !clip) listener = c_.sessions->listen(request.path_parameters.at("id"));
    auto s = read_session(request);
    const auto deadline = std::chrono::steady_clock::now() + kLongPoll;
    while (listener && s.ok() && double(s->revision) <= after && std::chrono::steady_clock::now() < deadline &&
           !listener->closed()) {
      listener->next(
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
      s = read_session(request);
    }
    if (!s.ok()) return s.error();
    std::vector<FieldError> errors;
    double frame = 0, from = 0, to = s->animation.last_frame(), step = 1;
    if (auto bad = query_number(request, "frame", 0, 1e9, frame)) errors.push_back({"/frame", *bad});
    if (auto bad = query_number(request, "from", 0, 1e9, from)) errors.push_back({"/from", *bad});
    if (auto bad = query_number(request, "to", 0, 1e9, to)) errors.push_back({"/to", *bad});
    if (auto bad = query_number(request, "step", 0.01, 1e6, step)) errors.push_back({"/step", *bad});
    const std::string format = request.query_value("format").value_or(clip ? "f32" : "json");
    if (format != "json" && format != "f32") errors.push_back({"/format", "must be json or f32"});
    if (clip && to < from) errors.push_back({"/to", "must not be before from"});
    const size_t frames = clip ? size_t(std::floor((to - from) / step + 1e-9)) + 1 : 1;
    if (clip && frames * model().vertex_count() * 24 > kMaxClipBytes)
      errors.push_back({"/step", "the clip would hold " + std::to_string(frames) + " frames, more than " +
                                     std::to_string(kMaxClipBytes / (model().vertex_count() * 24)) + " allowed"});
    if (!errors.empty()) return validation_problem(errors);
    const bool animated = clip || request.query_value("frame").has_value();
    // One frame is cached per session revision, frame and format: the editor and other clients
    // fetch the same mesh after every edit, and deforming it again is most of the work.
    std::string cache_key;
    if (!clip) {
      char frame_bits[32];
      std::snprintf(frame_bits, sizeof frame_bits, "%a", frame);
      cache_key = s->id + '|' + std::to_string(s->revision) + '|' + (animated ? frame_bits : "-") + '|' + format;
      if (auto cached = mesh_cache_.find(cache_key)) return mesh_response(*cached, format, *s, 1);
    }
    auto compiled = AnimationClip::compile(s->animation, model(), s->parameters, s->scene.light);
    if (!compiled.ok()) return problem(500, "Internal Server Error", compiled.error().message);
    std::vector<float> out;
    out.reserve(frames * model().vertex_count() * 6);
    std::vector<glm::vec3> positions(model().vertex_count()), normals(model().vertex_count());
    SampledFrame sampled;
    sampled.parameters.resize(model().parameters.size());
    for (size_t f = 0; f < frames; ++f) {
      const ParameterValues* values = &s->parameters;
      if (animated) {
        compiled->sample_into(clip ? from + double(f) * step : frame, sampled);
        values = &sampled.parameters;
      }
      if (Status st = deform_into(model(), *values, positions, normals); !st.ok())
        return problem(500, "Internal Server Error", st.error().message);
      append(out, positions);
      append(out, normals);
    }
    std::string body;
    if (format == "f32") {
      body.assign(reinterpret_cast<const char*>(out.data()), out.size() * sizeof(float));
    } else {
      const size_t n = model().vertex_count() * 3;
      body = json{{"vertices", model().vertex_count()},
                  {"revision", s->revision},
                  {"positions", std::vector<float>(out.begin(), out.begin() + long(n))},
                  {"normals", std::vector<float>(out.begin() + long(n), out.begin() + long(2 * n))}}
                 .dump();
    }
    if (!clip) mesh_cache_.insert(cache_key, std::make_shared<const std::string>(body));
    return mesh_response(std::move(body), format, *s, frames);
  }

  Response mesh_response(std::string body, const std::string& format, const Session& s, size_t frames) const {
    Response r;
    r.body = std::move(body);
    r.headers["ETag"] = etag_of(s.revision);
    if (format == "f32") {
      r.content_type = "application/octet-stream";
      r.headers["X-Mien-Vertex-Count"] = std::to_string(model().vertex_count());
      r.headers["X-Mien-Frame-Count"] = std::to_string(frames);
    }
    return r;
  }

  Response curves(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    std::vector<FieldError> errors;
    double from = 0, to = std::max(1.0, s->animation.last_frame()), step = 1;
    if (auto bad = query_number(request, "from", 0, 1e9, from)) errors.push_back({"/from", *bad});
    if (auto bad = query_number(request, "to", 0, 1e9, to)) errors.push_back({"/to", *bad});
    if (auto bad = query_number(request, "step", 0.01, 1e6, step)) errors.push_back({"/step", *bad});
    std::vector<int> wanted;
    const std::string list = request.query_value("parameters").value_or("");
    size_t start = 0;
    while (start < list.size()) {
      const size_t comma = std::min(list.find(',', start), list.size());
      const std::string name = list.substr(start, comma - start);
      const int index = model().find_parameter(name);
      if (index < 0)
        errors.push_back({"/parameters", "unknown parameter '" + name + "'"});
      else
        wanted.push_back(index);
      start = comma + 1;
    }
    if (list.empty()) errors.push_back({"/parameters", "name the parameters, e.g. ?parameters=jawangle,smile"});
    if (to < from) errors.push_back({"/to", "must not be before from"});
    const size_t count = errors.empty() ? size_t(std::floor((to - from) / step + 1e-9)) + 1 : 0;
    if (count > kMaxCurveSamples)
      errors.push_back({"/step", std::to_string(count) + " samples is more than the " +
                                     std::to_string(kMaxCurveSamples) + " allowed"});
    // ?light=true adds the sampled light per frame (for playback that is lit as the frames are).
    const std::string light_query = request.query_value("light").value_or("false");
    if (light_query != "true" && light_query != "false") errors.push_back({"/light", "must be true or false"});
    if (!errors.empty()) return validation_problem(errors);
    auto clip = AnimationClip::compile(s->animation, model(), s->parameters, s->scene.light);
    if (!clip.ok()) return problem(500, "Internal Server Error", clip.error().message);
    json frames = json::array(), curves = json::object(), keys = json::object();
    json light_positions = json::array(), light_colors = json::array();
    SampledFrame sampled;
    sampled.parameters.resize(model().parameters.size());
    std::vector<std::vector<double>> values(wanted.size());
    for (size_t i = 0; i < count; ++i) {
      const double f = from + double(i) * step;
      frames.push_back(f);
      clip->sample_into(f, sampled);
      for (size_t w = 0; w < wanted.size(); ++w) values[w].push_back(sampled.parameters[size_t(wanted[w])]);
      if (light_query == "true") {
        const glm::vec3 p = sampled.light.position, c = sampled.light.color;
        light_positions.push_back({p.x, p.y, p.z});
        light_colors.push_back({c.r, c.g, c.b});
      }
    }
    for (size_t w = 0; w < wanted.size(); ++w) {
      const std::string& name = model().parameters[size_t(wanted[w])].name;
      curves[name] = values[w];
      json k = json::array();
      for (const Key& key : clip->keys_of(size_t(wanted[w]))) k.push_back({key.frame, key.value});
      keys[name] = k;
    }
    json body = {{"frames", frames}, {"curves", curves}, {"keys", keys}};
    if (light_query == "true") body["light"] = {{"position", light_positions}, {"color", light_colors}};
    return with_etag(body, *s);
  }

  // --- export jobs ----------------------------------------------------------------------------
  Response post_export(const Request& request) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    json body;
    if (auto bad = parse_body(request, body, true)) return *bad;
    std::vector<FieldError> errors;
    if (!body.is_object())
      return validation_problem({{"", "must be an object {format, width, height, mode, from, to}"}});
    for (const auto& [key, value] : body.items())
      if (key != "format" && key != "width" && key != "height" && key != "mode" && key != "from" && key != "to")
        errors.push_back({"/" + key, "unknown field '" + key + "'"});
    sessions::ExportSpec spec;
    spec.animation = s->animation;
    spec.base = s->parameters;
    spec.scene = s->scene;
    spec.to = s->animation.last_frame();
    const std::string format = body.value("format", std::string("gif"));
    if (format == "gif")
      spec.format = sessions::JobFormat::gif;
    else if (format == "png-frames")
      spec.format = sessions::JobFormat::png_frames;
    else
      errors.push_back({"/format", "must be gif or png-frames"});
    auto whole = [&](const char* name, int& out) {
      if (!body.contains(name)) return;
      const json& v = body[name];
      if (!v.is_number_integer() || v.get<int64_t>() < kMinImageSize || v.get<int64_t>() > kMaxImageSize)
        errors.push_back({std::string("/") + name, "must be a whole number in " + std::to_string(kMinImageSize) + ".." +
                                                       std::to_string(kMaxImageSize)});
      else
        out = int(v.get<int64_t>());
    };
    whole("width", spec.width);
    whole("height", spec.height);
    auto frame = [&](const char* name, double& out) {
      if (!body.contains(name)) return;
      const json& v = body[name];
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0)
        errors.push_back({std::string("/") + name, "must be a frame number ≥ 0"});
      else
        out = v.get<double>();
    };
    frame("from", spec.from);
    frame("to", spec.to);
    if (body.contains("mode")) {
      const auto mode = body["mode"].is_string() ? parse_render_mode(body["mode"].get<std::string>()) : std::nullopt;
      if (!mode)
        errors.push_back({"/mode", "must be one of wireframe, flat, smooth, textured"});
      else
        spec.scene.mode = *mode;
    }
    if (spec.to < spec.from) errors.push_back({"/to", "must not be before from"});
    const long frames = long(std::floor(spec.to - spec.from + 1e-9)) + 1;
    if (errors.empty() && frames > sessions::kMaxJobFrames)
      errors.push_back({"/to", std::to_string(frames) + " frames is more than the " +
                                   std::to_string(sessions::kMaxJobFrames) + " an export may have"});
    if (spec.format == sessions::JobFormat::gif) spec.scene.transparent = false;
    if (!errors.empty()) return validation_problem(errors);
    const std::string id = c_.jobs->submit(s->id, s->token_sha256, std::move(spec));
    Response r = Response::json(202, job_json(*c_.jobs->status(id)));
    r.headers["Location"] = "/api/v1/jobs/" + id;
    return r;
  }

  static json job_json(const sessions::JobStatus& j) {
    json out = {{"id", j.id},
                {"session", j.session_id},
                {"state", j.state},
                {"frames_done", j.frames_done},
                {"frames_total", j.frames_total},
                {"progress", j.frames_total ? double(j.frames_done) / double(j.frames_total) : 0.0}};
    if (!j.error.empty()) out["error"] = j.error;
    if (j.state == "done") {
      out["result"] = "/api/v1/jobs/" + j.id + "/result";
      out["bytes"] = j.result_bytes;
    }
    return out;
  }

  // Jobs are read with the bearer token of the session that started them.
  std::optional<Response> authorise_job(const Request& request, sessions::JobStatus& status) {
    const auto found = c_.jobs->status(request.path_parameters.at("job"));
    if (!found) return not_found("no job " + request.path_parameters.at("job"));
    const auto header = request.header("authorization");
    if (!header || header->rfind("Bearer ", 0) != 0) {
      Response r = problem(401, "Unauthorized", "a job needs its session's 'Authorization: Bearer <token>'");
      r.headers["WWW-Authenticate"] = "Bearer";
      return r;
    }
    if (sessions::sha256_hex(header->substr(7)) != found->token_sha256)
      return problem(403, "Forbidden", "the token does not open this job");
    status = *found;
    return std::nullopt;
  }

  Response get_job(const Request& request) {
    sessions::JobStatus status;
    if (auto denied = authorise_job(request, status)) return *denied;
    return Response::json(200, job_json(status));
  }

  Response get_job_result(const Request& request) {
    sessions::JobStatus status;
    if (auto denied = authorise_job(request, status)) return *denied;
    const auto bytes = c_.jobs->result(status.id);
    if (!bytes)
      return problem(409, "Conflict", "the job is " + status.state + (status.error.empty() ? "" : ": " + status.error));
    Response r;
    r.content_type = status.content_type;
    r.body = **bytes;
    r.headers["Content-Disposition"] = "attachment; filename=\"" + status.filename + "\"";
    return r;
  }

  Response frame(const Request& request, ImageFormat format) {
    const auto s = read_session(request);
    if (!s.ok()) return s.error();
    std::vector<FieldError> errors;
    double width = kDefaultImageSize, height = kDefaultImageSize, frame_number = 0;
    if (auto bad = query_number(request, "width", kMinImageSize, kMaxImageSize, width))
      errors.push_back({"/width", *bad});
    if (auto bad = query_number(request, "height", kMinImageSize, kMaxImageSize, height))
      errors.push_back({"/height", *bad});
    if (auto bad = query_number(request, "frame", 0, 1e9, frame_number)) errors.push_back({"/frame", *bad});
    Scene scene = s->scene;
    if (const auto mode = request.query_value("mode")) {
      if (const auto m = parse_render_mode(*mode))
        scene.mode = *m;
      else
        errors.push_back({"/mode", "must be one of wireframe, flat, smooth, textured"});
    }
    if (const auto background = request.query_value("background")) {
      if (*background == "transparent") {
        scene.transparent = true;
      } else {
        glm::vec3 c(0.0f);
        int parsed = std::sscanf(background->c_str(), "%f,%f,%f", &c.x, &c.y, &c.z);
        if (parsed != 3 || c.x < 0 || c.x > 1 || c.y < 0 || c.y > 1 || c.z < 0 || c.z > 1)
          errors.push_back({"/background", "must be r,g,b in 0..1 or 'transparent'"});
        scene.background = c;
        scene.transparent = false;
      }
    }
    if (scene.transparent && !image_format_keeps_alpha(format))
      errors.push_back(
          {"/background", std::string(image_format_name(format)) + " has no alpha channel; use png or webp"});
    if (!errors.empty()) return validation_problem(errors);

    const std::string etag = "\"r" + std::to_string(s->revision) + "-" +
                             sessions::sha256_hex(request.path + "?" +
                                                  [&] {
                                                    std::string q;
                                                    for (const auto& [k, v] : request.query) q += k + "=" + v + "&";
                                                    return q;
                                                  }())
                                 .substr(0, 16) +
                             "\"";
    if (const auto none_match = request.header("if-none-match"); none_match && *none_match == etag) {
      Response r;
      r.status = 304;
      r.content_type = "";
      r.headers["ETag"] = etag;
      return r;
    }
    ParameterValues values = s->parameters;
    if (request.query_value("frame")) {
      auto clip = AnimationClip::compile(s->animation, model(), s->parameters, s->scene.light);
      if (!clip.ok()) return problem(500, "Internal Server Error", clip.error().message);
      const SampledFrame sampled = clip->sample(frame_number);
      values = sampled.parameters;
      scene.light = sampled.light;
    }
    Response r = image_response(values, scene, int(width), int(height), format);
    if (r.status == 200) {
      r.headers["ETag"] = etag;
      r.headers["Cache-Control"] = "no-cache";
    }
    return r;
  }

  Response image_response(const ParameterValues& values, const Scene& scene, int width, int height,
                          ImageFormat format) {
    auto image = c_.render(values, scene, width, height);
    if (!image.ok()) {
      if (image.error().code == ErrorCode::busy) {
        Response busy = problem(503, "Service Unavailable", "every renderer is busy and the render queue is full");
        busy.headers["Retry-After"] = "1";
        return busy;
      }
      return problem(500, "Internal Server Error", image.error().message);
    }
    auto bytes = encode_image(*image, format);
    if (!bytes.ok()) return problem(500, "Internal Server Error", bytes.error().message);
    Response r;
    r.content_type = std::string(image_mime_type(format));
    r.body.assign(bytes->begin(), bytes->end());
    return r;
  }

  // POST /api/v1/render: everything a frame needs in the body, no session.
  Response stateless_render(const Request& request) {
    json body;
    if (auto bad = parse_body(request, body, true)) return *bad;
    if (!body.is_object()) return validation_problem({{"", "the body must be a JSON object"}});
    std::vector<FieldProblem> problems;
    sessions::reject_unknown_fields(
        body, "", {"parameters", "expression", "blend", "animation", "frame", "scene", "width", "height", "format"},
        problems);
    if (body.contains("expression") && body.contains("blend"))
      problems.push_back({"/blend", "give expression or blend, not both"});
    ParameterValues values = c_.expressions->neutral().values;
    if (body.contains("expression")) {
      const Expression* e =
          body["expression"].is_string() ? c_.expressions->find(body["expression"].get<std::string>()) : nullptr;
      if (!e)
        problems.push_back({"/expression", "unknown expression"});
      else
        values = e->values;
    }
    if (body.contains("blend")) {
      NamedValues weights;
      if (!body["blend"].is_object())
        problems.push_back({"/blend", "must be an object of weights"});
      else
        for (const auto& [name, w] : body["blend"].items()) {
          if (!w.is_number())
            problems.push_back({"/blend/" + name, "must be a number in 0..1"});
          else
            weights.emplace_back(name, w.get<double>());
        }
      if (problems.empty()) {
        auto blended = blend_expressions(model(), *c_.expressions, weights);
        if (!blended.ok())
          problems.push_back({"/blend", blended.error().message});
        else
          values = *blended;
      }
    }
    if (body.contains("parameters"))
      values = sessions::patch_parameters(model(), values, body["parameters"], "/parameters", problems);
    Scene scene = default_scene(model());
    if (body.contains("scene")) scene = sessions::patch_scene(scene, body["scene"], "/scene", problems);
    auto dimension = [&](const char* name, int& out) {
      if (!body.contains(name)) return;
      const json& v = body[name];
      if (!v.is_number_integer() || v.get<int64_t>() < kMinImageSize || v.get<int64_t>() > kMaxImageSize)
        problems.push_back({std::string("/") + name, "must be a whole number in " + std::to_string(kMinImageSize) +
                                                         ".." + std::to_string(kMaxImageSize)});
      else
        out = int(v.get<int64_t>());
    };
    int width = kDefaultImageSize, height = kDefaultImageSize;
    dimension("width", width);
    dimension("height", height);
    ImageFormat format = ImageFormat::png;
    if (body.contains("format")) {
      const auto f =
          body["format"].is_string() ? image_format_from_name(body["format"].get<std::string>()) : std::nullopt;
      if (!f || *f == ImageFormat::gif || *f == ImageFormat::tiff)
        problems.push_back({"/format", "must be png, bmp, jpeg or webp"});
      else
        format = *f;
    }
    if (scene.transparent && !image_format_keeps_alpha(format))
      problems.push_back({"/scene/background", "this format has no alpha channel; use png or webp"});
    double frame = 0;
    if (body.contains("frame")) {
      if (!body["frame"].is_number() || !std::isfinite(body["frame"].get<double>()) || body["frame"].get<double>() < 0)
        problems.push_back({"/frame", "must be a finite number ≥ 0"});
      else
        frame = body["frame"].get<double>();
    }
    std::optional<Animation> animation;
    if (body.contains("animation")) {
      InputIssues issues;
      auto parsed = animation_from_json(body["animation"], model(), &issues);
      for (const auto& i : issues) problems.push_back({"/animation" + i.pointer, i.message});
      if (parsed.ok()) animation = *parsed;
    }
    if (!problems.empty()) return validation_problem(field_errors(problems));
    if (animation) {
      auto clip = AnimationClip::compile(*animation, model(), values, scene.light);
      if (!clip.ok()) return problem(500, "Internal Server Error", clip.error().message);
      const SampledFrame sampled = clip->sample(frame);
      values = sampled.parameters;
      scene.light = sampled.light;
    }
    return image_response(values, scene, width, height, format);
  }

  Response metrics(const Request&) {
    Response r;
    r.content_type = "text/plain; version=0.0.4";
    r.body = c_.metrics ? c_.metrics() : "";
    return r;
  }

 private:
  ApiContext& c_;
  ResponseCache mesh_cache_{64};  // 64 single-frame meshes: about 6 MiB in f32
};

}  // namespace

std::vector<RouteInfo> add_api_routes(Router& router, ApiContext& context) {
  auto api = std::make_shared<Api>(context);
  std::vector<RouteInfo> info;
  // A handler is a member of Api, or a callable taking (Api&, const Request&) for the few
  // routes that pass an argument.
  auto add = [&](const char* method, const std::string& path, const char* summary, auto handler) {
    if constexpr (std::is_member_function_pointer_v<decltype(handler)>)
      router.add(method, path, [api, handler](const Request& r) { return ((*api).*handler)(r); });
    else
      router.add(method, path, [api, handler](const Request& r) { return handler(*api, r); });
    info.push_back({method, path, summary});
  };
  const std::string v1 = "/api/v1", session = "/api/v1/sessions/{id}";
  add("GET", v1 + "/health", "Liveness and a session count", &Api::health);
  add("GET", v1 + "/openapi.json", "This document", &Api::openapi);
  add("GET", v1 + "/model", "The face model: parameters, surfaces, counts", &Api::model_info);
  add("GET", v1 + "/expressions", "The expression presets", &Api::expressions);
  add("POST", v1 + "/sessions", "Create a session (optional parameters, scene, animation)", &Api::create_session);
  add("GET", session, "The whole session state", &Api::get_session);
  add("DELETE", session, "Delete the session", &Api::delete_session);
  add("GET", session + "/parameters", "Current parameters, or the animation sampled at ?frame=", &Api::get_parameters);
  add("PUT", session + "/parameters", "Replace the parameters (unnamed ones return to neutral)",
      [](Api& a, const Request& r) { return a.put_parameters(r, false); });
  add("PATCH", session + "/parameters", "Merge parameter values",
      [](Api& a, const Request& r) { return a.put_parameters(r, true); });
  add("POST", session + "/expression", "Apply an expression by name, or a blend of expressions",
      &Api::apply_expression);
  add("GET", session + "/scene", "Mode, light, material, background", &Api::get_scene);
  add("PATCH", session + "/scene", "Change the scene", &Api::patch_scene);
  for (ImageFormat format : {ImageFormat::png, ImageFormat::bmp, ImageFormat::jpeg, ImageFormat::webp})
    add("GET", session + "/frame." + std::string(image_format_extension(format)), "A rendered frame",
        [format](Api& a, const Request& r) { return a.frame(r, format); });
  add("POST", v1 + "/render",
      "Render a frame from the body alone (parameters, expression or blend, animation and frame, scene, size, format)",
      &Api::stateless_render);
  add("GET", "/metrics", "Prometheus metrics: requests, latency, sessions, render queue", &Api::metrics);
  add("GET", v1 + "/model/mesh", "Rest positions, normals, UVs, per-surface indices and materials (?format=json|f32)",
      &Api::model_mesh);
  add("GET", v1 + "/model/textures/{file}", "A texture of the model", &Api::model_texture);
  add("GET", session + "/keyframes", "The key frames", &Api::get_keyframes);
  add("POST", session + "/keyframes", "Add a key frame {frame, parameters?, light?, name?}", &Api::post_keyframe);
  add("PUT", session + "/keyframes/{frame}", "Change (or move) a key frame", &Api::put_keyframe);
  add("DELETE", session + "/keyframes/{frame}", "Delete a key frame", &Api::delete_keyframe);
  add("GET", session + "/animation", "The animation file", &Api::get_animation);
  add("PUT", session + "/animation", "Load an animation file", &Api::put_animation);
  add("PATCH", session + "/animation", "Change fps, interpolation, tension or tracks", &Api::patch_animation);
  add("GET", session + "/expressions/{name}", "One of the session's own expressions", &Api::get_custom_expression);
  add("PUT", session + "/expressions/{name}", "Save an expression (default: the current parameters)",
      &Api::put_custom_expression);
  add("DELETE", session + "/expressions/{name}", "Delete one of the session's expressions",
      &Api::delete_custom_expression);
  add("POST", session + "/undo", "Undo the last change",
      [](Api& a, const Request& r) { return a.history_step(r, true); });
  add("POST", session + "/redo", "Redo what was undone",
      [](Api& a, const Request& r) { return a.history_step(r, false); });
  add("GET", session + "/mesh", "Deformed positions and normals (?frame=&format=json|f32&after=revision)",
      [](Api& a, const Request& r) { return a.session_mesh(r, false); });
  add("GET", session + "/clip", "Many frames' positions and normals (?from=&to=&step=, f32)",
      [](Api& a, const Request& r) { return a.session_mesh(r, true); });
  add("POST", session + "/exports", "Start an export job {format: gif|png-frames, width, height, mode, from, to}",
      &Api::post_export);
  add("GET", v1 + "/jobs/{job}", "A job's state and progress", &Api::get_job);
  add("GET", v1 + "/jobs/{job}/result", "A finished job's file (GIF, or a tar of PNG frames)", &Api::get_job_result);
  add("GET", session + "/events", "Server-sent events, one per change (revision, what changed)", &Api::events);
  add("GET", session + "/curves", "Sampled curves and keys (?parameters=a,b&from=&to=&step=&light=true)", &Api::curves);
  return info;
}

nlohmann::json openapi_document(const std::vector<RouteInfo>& routes) {
  const json problem_content = {{"application/problem+json", {{"schema", {{"$ref", "#/components/schemas/Problem"}}}}}};
  json paths = json::object();
  for (const RouteInfo& route : routes) {
    // operationId: the method and path as an identifier, e.g. patch_api_v1_sessions_id_parameters.
    std::string id = route.method + route.path;
    for (char& ch : id) ch = std::isalnum(static_cast<unsigned char>(ch)) ? char(std::tolower(ch)) : '_';
    std::string compact;
    for (char ch : id)
      if (!(ch == '_' && !compact.empty() && compact.back() == '_')) compact += ch;
    while (!compact.empty() && compact.back() == '_') compact.pop_back();
    const std::string success = route.method == "POST" && route.path == "/api/v1/sessions" ? "201"
                                : route.path.find("/exports") != std::string::npos         ? "202"
                                : route.method == "DELETE" && route.path.find("keyframes") == std::string::npos &&
                                        route.path.find("expressions") == std::string::npos
                                    ? "204"
                                    : "200";
    json operation = {
        {"summary", route.summary},
        {"operationId", compact},
        {"responses",
         {{success, {{"description", "Success"}}},
          {"4XX", {{"description", "A client error (RFC 9457 problem details)"}, {"content", problem_content}}},
          {"5XX", {{"description", "A server error (RFC 9457 problem details)"}, {"content", problem_content}}}}}};
    // Every {name} segment is a path parameter; session and job routes need a bearer token.
    json parameters = json::array();
    for (size_t open = route.path.find('{'); open != std::string::npos; open = route.path.find('{', open + 1)) {
      const std::string name = route.path.substr(open + 1, route.path.find('}', open) - open - 1);
      parameters.push_back({{"name", name}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}});
    }
    if (route.method != "GET" && route.path.find("/sessions/{id}") != std::string::npos) {
      parameters.push_back({{"name", "If-Match"},
                            {"in", "header"},
                            {"description", "The ETag (\"r<revision>\") the change is based on; 412 when stale"},
                            {"schema", {{"type", "string"}}}});
      parameters.push_back({{"name", "X-Mien-Gesture"},
                            {"in", "header"},
                            {"description", "Changes in a row with the same value (a slider drag) are one undo step"},
                            {"schema", {{"type", "string"}, {"maxLength", 64}}}});
    }
    if (!parameters.empty()) operation["parameters"] = parameters;
    const bool guarded = route.path.find("{id}") != std::string::npos || route.path.find("{job}") != std::string::npos;
    operation["security"] = guarded ? json::array({{{"bearer", json::array()}}}) : json::array();
    std::string method = route.method;
    for (char& ch : method) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    paths[route.path][method] = operation;
  }
  return json{
      {"openapi", "3.1.0"},
      {"info", {{"title", "Mien"}, {"version", "0.1.0"}, {"description", "Parametric facial animation service"}}},
      {"servers", json::array({{{"url", "/"}, {"description", "This server"}}})},
      {"paths", paths},
      {"components",
       {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}},
        {"schemas",
         {{"Problem",
           {{"type", "object"},
            {"properties",
             {{"type", {{"type", "string"}}},
              {"title", {{"type", "string"}}},
              {"status", {{"type", "integer"}}},
              {"detail", {{"type", "string"}}},
              {"errors",
               {{"type", "array"},
                {"items",
                 {{"type", "object"},
                  {"properties", {{"pointer", {{"type", "string"}}}, {"message", {{"type", "string"}}}}}}}}}}}}}}}}}};
}

}  // namespace mien::http
