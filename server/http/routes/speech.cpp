// Speech: voices and visemes, text → timed phonemes, visemes and mouth keys (stateless or as a
// session's speech clips), and the sound track (docs/speech.md). Clips from a recording or a
// timing file, the multipart form, are in speech_form.cpp.
#include <list>
#include <mutex>

#include "http/routes/routes.hpp"
#include "http/routes/speech_support.hpp"
#include "http/routes/support.hpp"
#include "mien/animation/animation.hpp"
#include "mien/animation/animation_sound.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/io/model_json.hpp"
#include "mien/media/audio.hpp"
#include "mien/speech/prosody.hpp"
#include "mien/speech/recorded_speech.hpp"

namespace mien::http::routes {
namespace {

// What a speech request asks for.
struct SpeechRequest {
  SpeechInput input;
  std::optional<double> start;
  double fps = kDefaultFps;
  BehaviourSettings behaviour;
};

// {text, voice?, rate?, pitch?, ssml?, start?, behaviour?} (and fps? for stateless requests).
SpeechRequest read_speech_request(const json& body, bool takes_fps, InputIssues& issues) {
  SpeechRequest request;
  const JsonReader r(body, issues);
  if (!r.object("{text, voice?, rate?, pitch?, ssml?, marks?, start?, behaviour?}")) return request;
  if (takes_fps)
    r.only({"text", "voice", "rate", "pitch", "ssml", "marks", "start", "behaviour", "fps"});
  else
    r.only({"text", "voice", "rate", "pitch", "ssml", "marks", "start", "behaviour"});
  if (r.has("marks"))
    if (const auto marks = r["marks"].boolean()) request.input.marks = *marks;
  if (r.has("behaviour"))
    if (auto settings = behaviour_settings_from_json(body["behaviour"], "/behaviour", issues); settings.ok())
      request.behaviour = *settings;
  if (!r.has("text"))
    issues.push_back({"/text", "is required"});
  else if (const auto text = r["text"].string(kMaxSpeechTextBytes))
    request.input.text = *text;
  if (const auto voice = r.optional_string("voice", kMaxVoiceNameLength)) request.input.voice = *voice;
  if (r.has("rate")) request.input.rate = r["rate"].number(-1e300, 1e300).value_or(kDefaultSpeechRate);
  if (r.has("pitch")) request.input.pitch = r["pitch"].number(-1e300, 1e300).value_or(kDefaultSpeechPitch);
  if (r.has("ssml"))
    if (const auto ssml = r["ssml"].boolean()) request.input.ssml = *ssml;
  request.start = r.optional_number("start", 0.0, kMaxFrame);
  if (takes_fps)
    if (const auto fps = r.optional_number("fps", kMinFps, kMaxFps)) request.fps = *fps;
  // The bounds and the voice, for each field not already found wrong.
  for (const InputIssue& more : speech_input_issues(request.input)) {
    const bool known =
        std::any_of(issues.begin(), issues.end(), [&](const InputIssue& i) { return i.pointer == more.pointer; });
    if (!known) issues.push_back(more);
  }
  return request;
}

// Synthesis answers for the same input are the same: a small cache spares espeak-ng the work
// of rebuilding audio the session routes already made.
class SynthesisCache {
 public:
  Result<std::shared_ptr<const Synthesis>> get(const SpeechInput& input) {
    const std::string key = json{{"t", input.text},  {"v", input.voice}, {"r", input.rate},
                                 {"p", input.pitch}, {"s", input.ssml},  {"m", input.marks}}
                                .dump();
    {
      std::lock_guard lock(lock_);
      for (auto it = entries_.begin(); it != entries_.end(); ++it)
        if (it->first == key) {
          entries_.splice(entries_.begin(), entries_, it);
          return it->second;
        }
    }
    auto made = SpeechEngine::instance().synthesize(input);
    if (!made.ok()) return made.error();
    auto shared = std::make_shared<const Synthesis>(std::move(made).value());
    std::lock_guard lock(lock_);
    entries_.emplace_front(key, shared);
    if (entries_.size() > kEntries) entries_.pop_back();
    return shared;
  }

 private:
  static constexpr size_t kEntries = 64;
  std::mutex lock_;
  std::list<std::pair<std::string, std::shared_ptr<const Synthesis>>> entries_;
};

SynthesisCache& synthesis_cache() {
  static SynthesisCache cache;
  return cache;
}

// Recordings decoded from the store, newest used first, up to kSamples in all: a session's
// audio.wav and its exports decode each of its recordings once.
class RecordingCache {
 public:
  Result<std::shared_ptr<const SoundTrack>> get(ApiContext& c, const std::string& session, const SpeechClip& clip) {
    const std::string key = session + "/" + clip.audio;
    {
      std::lock_guard lock(lock_);
      for (auto it = entries_.begin(); it != entries_.end(); ++it)
        if (it->first == key) {
          entries_.splice(entries_.begin(), entries_, it);
          return it->second;
        }
    }
    auto bytes = c.sessions->recording(session, clip.audio);
    if (!bytes.ok()) return bytes.error();
    if (!*bytes)
      return issues_error(
          {{"/speech", "clip " + clip.id + "'s recording (" + clip.audio.substr(0, 12) +
                           "…) is not in this session: send its sound to POST /api/v1/sessions/{id}/speech"}});
    auto sound = decode_recording({reinterpret_cast<const uint8_t*>((*bytes)->data()), (*bytes)->size()});
    if (!sound.ok()) return sound.error();
    auto shared = std::make_shared<const SoundTrack>(std::move(sound).value());
    std::lock_guard lock(lock_);
    entries_.emplace_front(key, shared);
    size_t total = 0;
    for (auto it = entries_.begin(); it != entries_.end(); ++it) {
      total += it->second->samples.size();
      if (total > kSamples && it != entries_.begin()) {
        entries_.erase(it, entries_.end());
        break;
      }
    }
    return shared;
  }

 private:
  static constexpr size_t kSamples = 32u << 20;  // 64 MiB of 16-bit samples
  std::mutex lock_;
  std::list<std::pair<std::string, std::shared_ptr<const SoundTrack>>> entries_;
};

RecordingCache& recording_cache() {
  static RecordingCache cache;
  return cache;
}

}  // namespace

namespace {

json phonemes_json(const std::vector<TimedPhoneme>& phonemes, const PhonemeVisemeTable& table) {
  json out = json::array();
  for (const TimedPhoneme& p : phonemes) {
    json visemes = json::array();
    const bool language_switch = p.symbol.size() > 2 && p.symbol.front() == '(' && p.symbol.back() == ')';
    if (p.symbol.empty())
      visemes.push_back("sil");
    else if (!language_switch)  // "(en)": not a sound
      for (const std::string& v : table.map(p.symbol).visemes) visemes.push_back(v);
    out.push_back({{"symbol", p.symbol}, {"start", p.start}, {"end", p.end}, {"visemes", visemes}});
  }
  return out;
}

json visemes_json(const ClipMouth& mouth, double fps) {
  json out = json::array();
  for (const VisemeSpan& v : mouth.visemes)
    out.push_back({{"viseme", v.viseme},
                   {"phoneme", v.phoneme},
                   {"start", v.start},
                   {"end", v.end},
                   {"frame", mouth.start_frame + v.start * fps}});
  return out;
}

// The mouth's keys as key frames: one per key time, holding every speech parameter.
json mouth_keyframes(const ClipMouth& mouth, const FaceModel& model) {
  std::map<double, json> by_frame;
  for (const MouthTrack& t : mouth.tracks)
    for (const Key& k : t.keys) by_frame[k.frame][model.parameters[t.parameter].name] = k.value;
  json out = json::array();
  for (const auto& [frame, parameters] : by_frame) out.push_back({{"frame", frame}, {"parameters", parameters}});
  return out;
}

// What the speaker's behaviour adds to the face at each frame of `clip` (and a second after it),
// from frame 0 of the clip: {frame, parameters} with the offsets of what it moves (the eyelid's
// is the share it closes by, negative).
json behaviour_keyframes(const SpeechClip& clip, double fps, const FaceModel& model) {
  json out = json::array();
  const std::vector<bool> keyed(model.parameters.size(), false);
  const BehaviourLayer layer = BehaviourLayer::build(model, std::span(&clip, 1), {}, fps, keyed);
  if (!layer.active()) return out;
  std::vector<double> rest(model.parameters.size()), values;
  for (size_t p = 0; p < rest.size(); ++p) rest[p] = model.parameters[p].default_value;
  const double last = clip.end_frame(fps) + fps;
  for (double frame = clip.start_frame; frame <= last + 1e-9; frame += 1.0) {
    values = rest;
    layer.apply(frame, values);
    json parameters = json::object();
    for (size_t p = 0; p < values.size(); ++p)
      if (layer.drives(p)) parameters[model.parameters[p].name] = std::round((values[p] - rest[p]) * 1e4) / 1e4;
    out.push_back({{"frame", frame}, {"parameters", std::move(parameters)}});
  }
  return out;
}

// clip_json (speech_support.hpp) with the mouth already made.
json clip_with_mouth_json(const SpeechClip& clip, double fps, const LipSync& lipsync, const ClipMouth& mouth) {
  json out = speech_clip_to_json(clip);
  out["end"] = clip.end_frame(fps);
  out["phonemes"] = phonemes_json(clip.phonemes, lipsync.table());
  out["visemes"] = visemes_json(mouth, fps);
  out["unknown_symbols"] = mouth.unknown_symbols;
  return out;
}

}  // namespace

json clip_json(const SpeechClip& clip, double fps, const LipSync& lipsync) {
  return clip_with_mouth_json(clip, fps, lipsync, lipsync.mouth(clip, fps));
}

namespace {}  // namespace

json unknown_marks_json(const std::vector<UnknownMark>& marks) {
  json out = json::array();
  for (const UnknownMark& m : marks) out.push_back({{"mark", m.mark}, {"at", m.at}, {"reason", m.reason}});
  return out;
}

namespace {

std::string next_clip_id(const Animation& animation) {
  for (size_t n = 1;; ++n) {
    const std::string id = "clip-" + std::to_string(n);
    if (!animation.find_clip(id)) return id;
  }
}

Response wav_response(const SoundTrack& track) {
  auto wav = encode_wav(track);
  if (!wav.ok()) return problem(wav.error());
  Response r;
  r.content_type = "audio/wav";
  r.body.assign(reinterpret_cast<const char*>(wav->data()), wav->size());
  return r;
}

// ---- stateless ---------------------------------------------------------------------------------

Response stateless_speech(ApiContext& c, const LipSync& lipsync, const Request& request, bool as_wav) {
  json body;
  if (auto bad = read_body(request, body, false)) return *bad;
  InputIssues issues;
  const SpeechRequest asked = read_speech_request(body, true, issues);
  if (!issues.empty()) return problem(issues_error(issues));
  auto synthesis = synthesis_cache().get(asked.input);
  if (!synthesis.ok()) return problem(synthesis.error());
  if (as_wav) {
    SoundTrack track;
    track.samples = (*synthesis)->samples;
    return wav_response(track);
  }
  Animation animation;
  animation.fps = asked.fps;
  SpeechClip clip;
  clip.id = "clip-1";
  clip.input = asked.input;
  clip.start_frame = asked.start.value_or(0.0);
  clip.duration = (*synthesis)->duration;
  clip.phonemes = (*synthesis)->phonemes;
  clip.prosody = synthesis_prosody(asked.input, **synthesis);
  clip.behaviour = asked.behaviour;
  std::vector<UnknownMark> unknown = (*synthesis)->unknown_marks;
  clip.expressions = expression_clip_marks(**synthesis, expression_finder(*c.model, *c.expressions), unknown);
  animation.speech.push_back(clip);
  const ClipMouth mouth = lipsync.mouth(clip, asked.fps);
  json out = clip_with_mouth_json(clip, asked.fps, lipsync, mouth);
  out["fps"] = asked.fps;
  out["keyframes"] = mouth_keyframes(mouth, *c.model);
  out["behaviour_keyframes"] = behaviour_keyframes(clip, asked.fps, *c.model);
  out["unknown_marks"] = unknown_marks_json(unknown);
  out["animation"] = animation_to_json(animation);
  return Response::json(200, out);
}

// ---- the session's clips ------------------------------------------------------------------------

}  // namespace

void place_clip(Session& s, SpeechClip clip, std::optional<double> start, std::string& id, InputIssues& found) {
  if (s.animation.speech.size() >= kMaxSpeechClips)
    return found.push_back(
        {"", "the animation already has the " + std::to_string(kMaxSpeechClips) + " speech clips allowed"});
  if (id.empty()) id = next_clip_id(s.animation);
  clip.id = id;
  clip.start_frame = start.value_or(s.animation.end_of_speech());
  if (clip.end_frame(s.animation.fps) > kMaxFrame)
    return found.push_back({"/start", "the clip would end past frame " + format_number(kMaxFrame)});
  std::vector<SpeechClip> clips = s.animation.speech;
  clips.push_back(std::move(clip));
  InputIssues overlap;
  check_speech_clips(clips, s.animation.fps, overlap);
  for (const InputIssue& i : overlap) found.push_back({"/start", i.message});
  if (!found.empty()) return;
  s.animation.speech = std::move(clips);
  std::sort(s.animation.speech.begin(), s.animation.speech.end(),
            [](const SpeechClip& a, const SpeechClip& b) { return a.start_frame < b.start_frame; });
}

namespace {

Response post_clip(const SessionAccess& access, const LipSync& lipsync, const Request& request) {
  json body;
  if (auto bad = read_body(request, body, false)) return *bad;
  InputIssues issues;
  const SpeechRequest asked = read_speech_request(body, false, issues);
  if (!issues.empty()) return problem(issues_error(issues));
  auto synthesis = synthesis_cache().get(asked.input);
  if (!synthesis.ok()) return problem(synthesis.error());
  const std::vector<ProsodyEvent> prosody = synthesis_prosody(asked.input, **synthesis);  // outside the session's lock
  std::string id;
  Creation creation{true, ""};
  const std::string base = kV1 + "/sessions/" + request.path_parameters.at("id") + "/speech/";
  std::vector<UnknownMark> unknown = (*synthesis)->unknown_marks;
  return access.change(
      request,
      [&](Session& s, InputIssues& found) {
        SpeechClip clip;
        clip.input = asked.input;
        clip.duration = (*synthesis)->duration;
        clip.phonemes = (*synthesis)->phonemes;
        clip.prosody = prosody;
        clip.behaviour = asked.behaviour;
        clip.expressions = expression_clip_marks(
            **synthesis, expression_finder(access.model(), *access.context().expressions, &s.expressions), unknown);
        place_clip(s, std::move(clip), asked.start, id, found);
        if (found.empty()) creation.location = base + id;
      },
      [&](const Session& s) {
        json out = clip_json(*s.animation.find_clip(id), s.animation.fps, lipsync);
        out["unknown_marks"] = unknown_marks_json(unknown);
        return out;
      },
      &creation);
}

// {behaviour}: a clip's speaker's face, merged member by member ({"enabled": false} keeps the
// amount and the seed).
Response patch_clip(const SessionAccess& access, const LipSync& lipsync, const Request& request) {
  json body;
  if (auto bad = read_body(request, body, false)) return *bad;
  const std::string& id = request.path_parameters.at("clip");
  bool missing = false;
  Response r = access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        const JsonReader patch(body, issues);
        if (!patch.object("{behaviour}")) return;
        patch.only({"behaviour"});
        if (!issues.empty()) return;
        auto it = std::find_if(s.animation.speech.begin(), s.animation.speech.end(),
                               [&](const SpeechClip& c) { return c.id == id; });
        if (it == s.animation.speech.end()) {
          missing = true;
          return issues.push_back({"", "no such clip"});
        }
        if (!body.contains("behaviour")) return;
        json merged = behaviour_settings_json(it->behaviour);
        if (body["behaviour"].is_object())
          for (const auto& [member, setting] : body["behaviour"].items()) merged[member] = setting;
        else
          merged = body["behaviour"];
        auto settings = behaviour_settings_from_json(merged, "/behaviour", issues);
        if (settings.ok()) it->behaviour = *settings;
      },
      [&](const Session& s) { return clip_json(*s.animation.find_clip(id), s.animation.fps, lipsync); });
  if (missing) return problem(Error{"no speech clip '" + id + "' in this session", ErrorCode::not_found});
  return r;
}

Response delete_clip(const SessionAccess& access, const Request& request) {
  const std::string& id = request.path_parameters.at("clip");
  bool missing = false;
  Response r = access.change(
      request,
      [&](Session& s, InputIssues& issues) {
        auto& clips = s.animation.speech;
        const auto it = std::find_if(clips.begin(), clips.end(), [&](const SpeechClip& c) { return c.id == id; });
        if (it == clips.end()) {
          missing = true;
          return issues.push_back({"", "no such clip"});
        }
        clips.erase(it);
      },
      [](const Session& s) {
        json ids = json::array();
        for (const SpeechClip& c : s.animation.speech) ids.push_back(c.id);
        return json{{"clips", ids}};
      });
  if (missing) return problem(Error{"no speech clip '" + id + "' in this session", ErrorCode::not_found});
  return r;
}

// The whole animation's sound: each clip's audio at its start frame, silence elsewhere, as long
// as the animation (its last key or the end of its last clip).
Response session_audio(const SessionAccess& access, const Request& request) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  const std::string etag = "\"a" + std::to_string(s->revision) + "\"";
  if (auto unchanged = not_modified(request, etag)) return *unchanged;
  auto track = cached_animation_sound(access.context(), s->id, s->animation);
  if (!track.ok()) return problem(track.error());
  Response r = wav_response(*track);
  if (r.status == 200) {
    r.headers["ETag"] = etag;
    r.headers["Cache-Control"] = "no-cache";
  }
  return r;
}

}  // namespace

Result<SoundTrack> cached_animation_sound(ApiContext& c, const std::string& session_id, const Animation& animation) {
  return animation_sound(
      animation, [](const SpeechInput& input) { return synthesis_cache().get(input); },
      [&](const SpeechClip& clip) { return recording_cache().get(c, session_id, clip); });
}

void add_speech_routes(RouteList& routes, ApiContext& c) {
  auto access = std::make_shared<SessionAccess>(c);
  const std::shared_ptr<const LipSync> lipsync = LipSync::shared(*c.model);
  if (!lipsync) return;  // a face without the speech rig has no speech routes
  c.jobs->handle("speech", [&c, lipsync](const sessions::JobRequest& job, sessions::JobControl& control) {
    return run_speech_job(c, *lipsync, job, control);
  });
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/voices",
      .summary = "Every espeak-ng voice: what `voice` takes",
      .answers = {{200, "The voices, by language", "Voices"}},
      .handler =
          [](const Request&) {
            json voices = json::array();
            for (const Voice& v : SpeechEngine::instance().voices())
              voices.push_back(
                  {{"name", v.name}, {"language", v.language}, {"identifier", v.identifier}, {"gender", v.gender}});
            return Response::json(200, {{"voices", voices}});
          },
  });
  routes.push_back({
      .method = "GET",
      .path = kV1 + "/visemes",
      .summary = "The visemes: the mouth shapes speech uses (the Oculus set), as parameter sets",
      .answers = {{200, "Every viseme with its parameter values", "Visemes"}},
      .handler =
          [&c, lipsync](const Request&) {
            return Response::json(200, {{"visemes", describe_expressions(*c.model, lipsync->visemes())}});
          },
  });
  routes.push_back({
      .method = "POST",
      .path = kV1 + "/speech",
      .summary = "Text to timed phonemes, visemes and mouth key frames (no session)",
      .request_schema = "StatelessSpeechRequest",
      .answers = {{200, "The clip, its mouth key frames and an animation file holding it", "SpeechResult"}},
      .errors = {400, 413, 422, 500},
      .access = Access::api_key,
      .handler = [&c, lipsync](const Request& r) { return stateless_speech(c, *lipsync, r, false); },
  });
  routes.push_back({
      .method = "POST",
      .path = kV1 + "/speech.wav",
      .summary = "Text to speech audio (no session)",
      .request_schema = "StatelessSpeechRequest",
      .answers = {{200, "16-bit mono PCM WAV at 22 050 Hz", "", "audio/wav"}},
      .errors = {400, 413, 422, 500},
      .access = Access::api_key,
      .handler = [&c, lipsync](const Request& r) { return stateless_speech(c, *lipsync, r, true); },
  });
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/speech",
      .summary = "The session's speech clips",
      .answers = {{200, "Every clip, in time order", "SpeechClips"}},
      .errors = kSessionReadErrors,
      .access = Access::session_token,
      .handler =
          [access, lipsync](const Request& r) {
            return access->reply(r, [&](const Session& s) {
              json clips = json::array();
              for (const SpeechClip& clip : s.animation.speech)
                clips.push_back(clip_json(clip, s.animation.fps, *lipsync));
              return json{{"clips", clips}};
            });
          },
  });
  routes.push_back({
      .method = "POST",
      .path = kSessionPath + "/speech",
      .summary = "Say something (JSON: text to speech, a clip now), or lip-sync a recording or a timing file "
                 "(multipart/form-data: a job whose result is the clip)",
      .request_schema = "SpeechRequest",
      .form_schema = "SpeechForm",
      .max_body_bytes = kMaxSpeechFormBytes,
      .answers = {{201, "The clip; Location names it", "SpeechClipCreated"},
                  {202, "The form's job: poll it; its result is the clip", "Job"}},
      .errors = {400, 401, 403, 404, 412, 413, 422, 500, 503},
      .access = Access::session_token,
      .conditional = true,
      .handler =
          [access, lipsync](const Request& r) {
            const std::string type = r.header("content-type").value_or("");
            if (type.rfind("multipart/form-data", 0) == 0) return post_speech_form(*access, r);
            return post_clip(*access, *lipsync, r);
          },
  });
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/speech/{clip}",
      .summary = "One speech clip: its phonemes, visemes and frames",
      .answers = {{200, "The clip", "SpeechClip"}},
      .errors = kSessionReadErrors,
      .access = Access::session_token,
      .handler =
          [access, lipsync](const Request& r) {
            const auto s = access->read(r);
            if (!s.ok()) return s.problem;
            const SpeechClip* clip = s->animation.find_clip(r.path_parameters.at("clip"));
            if (!clip)
              return problem(
                  Error{"no speech clip '" + r.path_parameters.at("clip") + "' in this session", ErrorCode::not_found});
            return access->with_etag(clip_json(*clip, s->animation.fps, *lipsync), *s);
          },
  });
  routes.push_back({
      .method = "PATCH",
      .path = kSessionPath + "/speech/{clip}",
      .summary = "Change a clip's speaker's face: its behaviour {enabled, amount, seed}",
      .request_schema = "SpeechClipPatch",
      .answers = {{200, "The clip", "SpeechClip"}},
      .errors = {400, 401, 403, 404, 412, 422},
      .access = Access::session_token,
      .conditional = true,
      .handler = [access, lipsync](const Request& r) { return patch_clip(*access, *lipsync, r); },
  });
  routes.push_back({
      .method = "DELETE",
      .path = kSessionPath + "/speech/{clip}",
      .summary = "Remove a speech clip",
      .answers = {{200, "The ids of the clips that are left", "SpeechClipIds"}},
      .errors = {401, 403, 404, 412},
      .access = Access::session_token,
      .conditional = true,
      .handler = [access](const Request& r) { return delete_clip(*access, r); },
  });
  routes.push_back({
      .method = "GET",
      .path = kSessionPath + "/audio.wav",
      .summary = "The animation's sound track: every clip's speech at its frame, silence elsewhere",
      .answers = {{200, "16-bit mono PCM WAV at 22 050 Hz from frame 0; its ETag names the revision", "", "audio/wav"},
                  {304, "Not modified: If-None-Match named this track's ETag", "", ""}},
      .errors = {401, 403, 404, 500},
      .access = Access::session_token,
      .handler = [access](const Request& r) { return session_audio(*access, r); },
  });
}

}  // namespace mien::http::routes
