// Clips from a recording or another tool's timing file: POST /sessions/{id}/speech as
// multipart/form-data, checked at once, then recognised (or imported) by a speech job that
// stores the recording with the session and places the clip (docs/speech.md, "API").
#include <charconv>
#include <cmath>
#include <map>

#include "http/routes/routes.hpp"
#include "http/routes/speech_support.hpp"
#include "http/routes/support.hpp"
#include "mien/speech/recorded_speech.hpp"
#include "security/secrets.hpp"

namespace mien::http::routes {
namespace {

// Speech jobs waiting or running at once, across sessions; more are 503 with Retry-After.
constexpr size_t kMaxPendingSpeechJobs = 4;

// What a speech form holds, checked: the job needs only to recognise (or phonemise) and place.
struct SpeechForm {
  std::shared_ptr<const SoundTrack> sound;  // the decoded recording, if there is one
  std::shared_ptr<const std::string> audio_bytes;
  std::string sha256;
  std::string transcript, voice = kDefaultVoice, cues;
  std::optional<double> start;
};

const char* const kSpeechFormParts = "audio, transcript, voice, start, cues";

SpeechForm read_speech_form(const Request& request, InputIssues& issues) {
  SpeechForm form;
  std::map<std::string, const FormPart*> parts;
  for (const FormPart& part : request.parts) {
    const std::string pointer = "/" + part.name.substr(0, 64);
    if (part.name != "audio" && part.name != "transcript" && part.name != "voice" && part.name != "start" &&
        part.name != "cues")
      issues.push_back({pointer, std::string("is not a part this form takes (") + kSpeechFormParts + ")"});
    else if (!parts.emplace(part.name, &part).second)
      issues.push_back({pointer, "is given more than once"});
  }
  const auto text_part = [&](const char* name, size_t max_bytes) -> std::optional<std::string> {
    const auto found = parts.find(name);
    if (found == parts.end()) return std::nullopt;
    const std::string& content = found->second->content;
    if (content.size() > max_bytes) {
      issues.push_back({std::string("/") + name, "is " + std::to_string(content.size()) + " bytes, more than the " +
                                                     std::to_string(max_bytes) + " allowed"});
      return std::nullopt;
    }
    return content;
  };
  if (!parts.count("audio") && !parts.count("cues"))
    issues.push_back({"/audio", "is required: a recording (WAV, FLAC, Ogg, MP3), or a timing file in 'cues'"});
  if (parts.count("transcript") && parts.count("cues"))
    issues.push_back({"/transcript", "is for recognising 'audio'; a 'cues' file has its own timing"});
  if (parts.count("transcript") && !parts.count("audio"))
    issues.push_back({"/transcript", "goes with 'audio': the words the recording says"});
  if (const auto transcript = text_part("transcript", kMaxSpeechTextBytes)) form.transcript = *transcript;
  if (const auto voice = text_part("voice", kMaxVoiceNameLength)) form.voice = *voice;
  if (const auto start = text_part("start", 64)) {
    double value = 0;
    const auto r = std::from_chars(start->data(), start->data() + start->size(), value);
    if (r.ec != std::errc() || r.ptr != start->data() + start->size() || !std::isfinite(value))
      issues.push_back({"/start", "'" + *start + "' is not a number (a frame)"});
    else if (value < 0 || value > kMaxFrame)
      issues.push_back(
          {"/start", "value " + format_number(value) + " is outside its range 0.." + format_number(kMaxFrame)});
    else
      form.start = value;
  }
  // The voice (and the transcript's bounds), as a text clip's.
  for (const InputIssue& i :
       speech_input_issues(SpeechInput{form.transcript.empty() ? "-" : form.transcript, form.voice}))
    issues.push_back({i.pointer == "/text" ? "/transcript" : i.pointer, i.message});
  if (const auto audio = parts.find("audio"); audio != parts.end()) {
    const std::string& bytes = audio->second->content;
    auto sound = decode_recording({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
    if (!sound.ok()) {
      issues.insert(issues.end(), sound.error().issues.begin(), sound.error().issues.end());
    } else {
      form.sound = std::make_shared<const SoundTrack>(std::move(sound).value());
      form.audio_bytes = std::make_shared<const std::string>(bytes);
      form.sha256 = secrets::sha256_hex(bytes);
    }
  }
  if (const auto cues = text_part("cues", kMaxTimingFileBytes)) {
    form.cues = *cues;
    // Its shape now, for a 422 with pointers; espeak-ng's words in the job.
    InputIssues found;
    SpeechClip probe;
    (void)clip_from_timings(probe, form.cues, nullptr, shape_only_phonemiser(), found);
    for (const InputIssue& i : found) issues.push_back({"/cues" + i.pointer, i.message});
  }
  return form;
}

// What a speech job stores to run: the form's fields as JSON; the recording goes as its input.
std::string speech_spec(const SpeechForm& form) {
  json spec = {{"voice", form.voice}, {"transcript", form.transcript}, {"sha256", form.sha256}, {"cues", form.cues}};
  if (form.start) spec["start"] = *form.start;
  return spec.dump();
}

Result<SpeechForm> speech_form_of(const sessions::JobRequest& job) {
  const auto spec = json::parse(job.spec, nullptr, false);
  if (!spec.is_object()) return Error{"the job's spec is not a speech form's"};
  SpeechForm form;
  form.voice = spec.value("voice", std::string(kDefaultVoice));
  form.transcript = spec.value("transcript", "");
  form.sha256 = spec.value("sha256", "");
  form.cues = spec.value("cues", "");
  if (spec.contains("start") && spec["start"].is_number()) form.start = spec["start"].get<double>();
  if (!job.input.empty()) {
    auto sound = decode_recording({reinterpret_cast<const uint8_t*>(job.input.data()), job.input.size()});
    if (!sound.ok()) return sound.error();
    form.sound = std::make_shared<const SoundTrack>(std::move(sound).value());
    form.audio_bytes = std::make_shared<const std::string>(job.input);
  }
  return form;
}

std::string speech_job_clip_id(const std::string& job_id) {
  return "clip-" + job_id.substr(0, 8);
}

}  // namespace

// Recognises (or imports) the form's clip on the speech lane, then stores the recording and
// places the clip in the session.
Result<sessions::JobOutput> run_speech_job(ApiContext& c, const LipSync& lipsync, const sessions::JobRequest& job,
                                           sessions::JobControl& control) {
  auto read = speech_form_of(job);
  if (!read.ok()) return read.error();
  const SpeechForm* form = &read.value();
  const std::string& session_id = job.session_id;
  {
    SpeechClip clip;
    clip.input.voice = form->voice;
    clip.input.text = form->transcript;
    clip.audio = form->sha256;
    Result<SpeechClip> made = Error{""};
    if (!form->cues.empty()) {
      InputIssues issues;
      made = clip_from_timings(clip, form->cues, form->sound.get(), word_phonemiser(form->voice), issues);
      if (!made.ok()) {
        std::vector<std::pair<std::string, std::string>> problems;
        for (const InputIssue& i : issues) problems.emplace_back("/cues" + i.pointer, i.message);
        control.fail_with(std::move(problems));
        return Error{"cues: " + made.error().message};
      }
    } else {
      if (!form->sound) return Error{"the job has neither a recording nor cues to read"};
      std::string note;
      made = clip_from_recording(clip, *form->sound, note,
                                 [&control](double done) { control.progress(long(done * 900)); });
      if (!made.ok()) return made.error();
    }
    control.progress(950);
    if (form->audio_bytes)
      if (Status s = c.sessions->store_recording(session_id, form->sha256, *form->audio_bytes); !s.ok())
        return s.error();
    // The clip's id follows from the job, so a job run again after its replica died (having
    // placed the clip, before recording that it had) finds its clip there and places none.
    std::string id = speech_job_clip_id(job.id);
    InputIssues issues;
    bool placed_before = false;
    auto placed = c.sessions->mutate(
        session_id, std::nullopt,
        [&](Session& s) {
          if (s.animation.find_clip(id)) return !(placed_before = true);
          place_clip(s, *made, form->start, id, issues);
          return issues.empty();
        },
        "speech");
    if (placed_before) {
      if (auto now = c.sessions->get(session_id)) placed = std::move(*now);
    }
    if (!placed.ok()) {
      std::vector<std::pair<std::string, std::string>> problems;
      for (const InputIssue& i : issues) problems.emplace_back(i.pointer, i.message);
      control.fail_with(std::move(problems));
      return Error{issues.empty() ? placed.error().message : issues.front().message};
    }
    json out = clip_json(*placed->animation.find_clip(id), placed->animation.fps, lipsync);
    out["revision"] = placed->revision;
    out["location"] = kV1 + "/sessions/" + session_id + "/speech/" + id;
    return sessions::JobOutput{out.dump(), "application/json", id + ".json"};
  }
}

Response post_speech_form(const SessionAccess& access, const Request& request) {
  const auto s = access.read(request);
  if (!s.ok()) return s.problem;
  // If-Match is checked now: the job adds its clip to whatever the session is when it ends.
  if (const auto revision = access.if_match(request); revision && *revision != s->revision)
    return problem(sessions::stale_revision_error(s->revision));
  // Each waiting job holds its recording (up to 64 MiB, and its samples decoded): a few at a time.
  ApiContext& c = access.context();
  if (c.jobs->pending(sessions::JobLane::speech) >= kMaxPendingSpeechJobs)
    return problem(Error{
        .message = std::to_string(kMaxPendingSpeechJobs) + " speech jobs are waiting or running; try again shortly",
        .code = ErrorCode::busy,
        .retry_after_seconds = 5});
  InputIssues issues;
  auto form = std::make_shared<SpeechForm>(read_speech_form(request, issues));
  if (!issues.empty()) return problem(issues_error(issues));
  if (form->sound && form->cues.empty())
    if (Status ready = PhoneRecognizer::instance().available(); !ready.ok())
      return problem(
          Error{"speech recognition is not available here: " + ready.error().message, ErrorCode::unavailable});
  return job_accepted(c, c.jobs->submit("speech", sessions::JobLane::speech, s->id, s->token_sha256, 1000,
                                        speech_spec(*form), form->audio_bytes ? *form->audio_bytes : std::string()));
}

}  // namespace mien::http::routes
