#include "live/audio_listener.hpp"

#include <algorithm>
#include <optional>

#include <opus/opus.h>

#include "mien/media/audio_stream.hpp"
#include "mien/speech/phone_sets.hpp"
#include "mien/speech/prosody.hpp"
#include "mien/speech/recognizer.hpp"
#include "mien/speech/recorded_speech.hpp"

namespace mien::live {

double chunk_seconds(const AudioChunk& chunk) {
  if (chunk.format == AudioChunk::Format::pcm) return chunk.rate ? double(chunk.samples.size()) / chunk.rate : 0.0;
  const int samples = opus_packet_get_nb_samples(reinterpret_cast<const unsigned char*>(chunk.packet.data()),
                                                 opus_int32(chunk.packet.size()), 48000);
  return samples > 0 ? samples / 48000.0 : 0.0;
}

// One audio utterance, as the worker hears it.
struct AudioListener::Utterance {
  size_t index = SIZE_MAX;
  uint64_t generation = 0;
  std::unique_ptr<StreamingRecognizer> recognizer;
  std::unique_ptr<StreamResampler> resampler;
  std::unique_ptr<OpusPacketDecoder> opus;
  size_t fed = 0;  // samples at 16 kHz, silence in gaps included
  std::vector<int16_t> kept;
  bool keep = false;
  std::optional<std::string> timing_format;  // once timings came, they are the phones
  std::vector<TimedPhoneme> timed;
  double timed_end = 0.0;
  bool unavailable = false;           // the recogniser could not start: said once
  std::optional<PitchTracker> pitch;  // the voice's pitch and loudness, for the speaker's face
  bool no_pitch = false;              // libaubio could not be opened
  size_t pitch_told = 0;              // hops already sent in a Heard
};

AudioListener::AudioListener(Done done) : done_(std::move(done)), thread_([this] { run(); }) {}

AudioListener::~AudioListener() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void AudioListener::push(ListenTask task) {
  {
    std::lock_guard lock(mutex_);
    if (task.kind == ListenTask::Kind::audio) queued_seconds_ += chunk_seconds(task.chunk);
    queue_.push_back(std::move(task));
  }
  wake_.notify_one();
}

void AudioListener::drop_audio() {
  std::lock_guard lock(mutex_);
  std::erase_if(queue_, [](const ListenTask& t) { return t.kind == ListenTask::Kind::audio; });
  queued_seconds_ = 0.0;
}

double AudioListener::queued_seconds() const {
  std::lock_guard lock(mutex_);
  return queued_seconds_;
}

void AudioListener::run() {
  Utterance u;
  for (;;) {
    ListenTask task;
    bool more = false;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      task = std::move(queue_.front());
      queue_.pop_front();
      if (task.kind == ListenTask::Kind::audio)
        queued_seconds_ = std::max(0.0, queued_seconds_ - chunk_seconds(task.chunk));
      more = !queue_.empty() && queue_.front().utterance == task.utterance &&
             queue_.front().kind != ListenTask::Kind::finish;
    }
    if (task.utterance != u.index) {
      u = Utterance{};
      u.index = task.utterance;
      u.generation = task.generation;
      u.keep = task.keep_samples;
    }
    handle(task, u, more);
  }
}

namespace {

constexpr int kRate = kRecognitionSampleRate;

// `later` (from `at` on the utterance's clock) over what `timed` had from there on.
void merge_timings(std::vector<TimedPhoneme>& timed, std::vector<TimedPhoneme> later, double at) {
  std::erase_if(timed, [&](const TimedPhoneme& p) { return p.start >= at; });
  if (!timed.empty() && timed.back().end > at) timed.back().end = at;
  if (!timed.empty() && timed.back().end < at) timed.push_back({"", timed.back().end, at});
  if (timed.empty() && at > 0) timed.push_back({"", 0.0, at});
  for (TimedPhoneme& p : later) {
    p.start += at, p.end += at;
    timed.push_back(std::move(p));
  }
}

}  // namespace

void AudioListener::handle(ListenTask& task, Utterance& u, bool more) {
  Heard out;
  out.generation = task.generation;
  out.utterance = task.utterance;
  if (task.kind == ListenTask::Kind::timing) {
    const auto sets = PhoneSets::shared();
    InputIssues issues;
    auto timings = sets ? import_timings(task.cues, *sets, word_phonemiser(task.voice), issues)
                        : Result<ImportedTimings>(Error{"the phone tables did not load"});
    if (!timings.ok()) {
      for (InputIssue& i : issues) i.pointer = "/cues" + i.pointer;
      if (issues.empty()) issues.push_back({"/cues", timings.error().message});
      out.issues = std::move(issues);
      out.heard = u.fed / double(kRate);
      out.method = u.timing_format.value_or("recognised");
      return done_(std::move(out));
    }
    u.timing_format = timings->format;
    merge_timings(u.timed, std::move(timings->phonemes), task.at);
    u.timed_end = std::max(task.at + timings->duration, u.timed.empty() ? 0.0 : u.timed.back().end);
  } else if (task.kind == ListenTask::Kind::audio) {
    Result<std::vector<int16_t>> samples = Error{""};
    if (task.chunk.format == AudioChunk::Format::opus) {
      if (!u.opus) u.opus = std::make_unique<OpusPacketDecoder>(kRate);
      samples = u.opus->decode(task.chunk.packet);
    } else {
      if (!u.resampler || u.resampler->from() != int(task.chunk.rate))
        u.resampler = std::make_unique<StreamResampler>(int(task.chunk.rate), kRate);
      samples = u.resampler->process(task.chunk.samples);
    }
    if (!samples.ok()) {
      out.issues.push_back({task.chunk.format == AudioChunk::Format::opus ? "/packet" : "/samples",
                            samples.error().message + "; the chunk was dropped"});
      out.heard = u.fed / double(kRate);
      return done_(std::move(out));
    }
    // A gap before the chunk is silence.
    const size_t at = size_t(std::max(0.0, task.at) * kRate);
    std::vector<int16_t> piece;
    if (at > u.fed + kRate / 100) piece.assign(at - u.fed, 0);
    piece.insert(piece.end(), samples->begin(), samples->end());
    // At most a recording's length: what follows is not heard.
    const size_t room = size_t(kMaxRecordingSeconds * kRate) - std::min(u.fed, size_t(kMaxRecordingSeconds * kRate));
    if (piece.size() > room) piece.resize(room);
    u.fed += piece.size();
    if (u.keep) u.kept.insert(u.kept.end(), piece.begin(), piece.end());
    if (!u.pitch && !u.no_pitch) {
      auto opened = PitchTracker::open(kRate);
      if (opened.ok())
        u.pitch = std::move(opened).value();
      else
        u.no_pitch = true;  // the face's behaviour then follows the phones alone
    }
    if (u.pitch) u.pitch->feed(piece);
    if (!u.timing_format && !u.unavailable) {
      if (!u.recognizer) {
        auto opened = StreamingRecognizer::open();
        if (opened.ok()) {
          u.recognizer = std::move(opened).value();
        } else {
          u.unavailable = true;
          out.issues.push_back({"", "this server cannot recognise speech: " + opened.error().message});
        }
      }
      if (u.recognizer)
        if (Status s = u.recognizer->feed(piece); !s.ok()) out.issues.push_back({"", s.error().message});
    }
  } else if (u.recognizer && !u.timing_format) {
    if (Status s = u.recognizer->finish(); !s.ok()) out.issues.push_back({"", s.error().message});
  }
  out.final = task.kind == ListenTask::Kind::finish;
  // A run of chunks is told once, after its last (a client that sends faster than real time).
  if (task.kind == ListenTask::Kind::audio && more && out.issues.empty()) return;
  if (u.timing_format) {
    out.method = *u.timing_format;
    out.phonemes = u.timed;
    out.heard = std::max(u.timed_end, u.fed / double(kRate));
  } else {
    out.method = "recognised";
    if (u.recognizer) {
      auto found = u.recognizer->phonemes();
      if (found.ok()) out.phonemes = std::move(found).value();
      out.heard = u.recognizer->heard();
    }
    if (out.final) out.heard = u.fed / double(kRate);
  }
  // The pitch measured since the last Heard.
  if (u.pitch) {
    if (out.final) u.pitch->finish();
    const PitchTrack& track = u.pitch->track();
    out.pitch_from = u.pitch_told;
    out.f0.assign(track.f0.begin() + long(std::min(u.pitch_told, track.f0.size())), track.f0.end());
    out.energy.assign(track.energy.begin() + long(std::min(u.pitch_told, track.energy.size())),
                      track.energy.begin() + long(std::min(track.energy.size(), track.f0.size())));
    u.pitch_told = track.f0.size();
  }
  if (out.final) {
    out.samples = std::move(u.kept);
    u = Utterance{};  // the decoder back to its pool
  }
  done_(std::move(out));
}

}  // namespace mien::live
