// One live stream: the WebSocket (Boost.Beast) on its connection's thread, its own io_context,
// the clock every message out is stamped on, and a worker thread that synthesises clauses
// (synthesis_worker.hpp). The registry of streams is live_service.cpp.
// Everything but the worker runs on the io_context's one thread, so the stream's state needs
// no locks; the worker hands its results back with asio::post.
#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>  // (before Boost 1.74's Asio, which uses std::exchange without it)
#include <vector>

#include <sys/socket.h>
#include <unistd.h>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "http/problem.hpp"
#include "live/audio_listener.hpp"
#include "live/clause_splitter.hpp"
#include "live/live_protocol.hpp"
#include "live/live_service.hpp"
#include "live/recorder.hpp"
#include "live/synthesis_worker.hpp"
#include "mien/animation/behaviour.hpp"
#include "mien/animation/feeling.hpp"
#include "mien/animation/idle.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/io/arkit.hpp"
#include "mien/media/audio.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/rig.hpp"
#include "mien/speech/recognizer.hpp"
#include "models/model_library.hpp"
#include "sessions/session_service.hpp"

namespace mien::live {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double rounded(double v, double scale = 1e4) {
  return std::round(v * scale) / scale;
}

std::string trim(std::string s) {
  const size_t from = s.find_first_not_of(" \t"), to = s.find_last_not_of(" \t");
  return from == std::string::npos ? "" : s.substr(from, to - from + 1);
}

}  // namespace

class LiveStream : public std::enable_shared_from_this<LiveStream> {
 public:
  LiveStream(LiveService& service, asio::io_context& io, tcp::socket socket)
      : service_(service), io_(io), ws_(std::move(socket)), timer_(io) {}

  // `read`: the bytes of the request the HTTP server has already read.
  void start(const std::string& read) {
    buffer_.commit(asio::buffer_copy(buffer_.prepare(read.size()), asio::buffer(read)));
    ws_.next_layer().expires_after(std::chrono::seconds(10));
    parser_.header_limit(16 << 10);
    parser_.body_limit(0);
    bhttp::async_read(ws_.next_layer(), buffer_, parser_,
                      [self = shared_from_this()](beast::error_code e, size_t) { self->on_request(e); });
  }

  // From any thread: ends the stream (the server stopping).
  void close_from_server() {
    asio::post(io_, [self = shared_from_this()] { self->close(websocket::close_code::going_away, "server stopping"); });
  }

  void finish() {
    worker_.reset();  // joins the workers: nothing posts to the io_context after this
    listener_.reset();
    recorder_.reset();  // (after the listener: what it heard last may still be recorded)
    service_.leave(this);
  }

 private:
  // ---- the upgrade --------------------------------------------------------------------------

  void on_request(beast::error_code e) {
    if (e) return;  // the client went, or sent no request in time: nothing to answer
    const auto& request = parser_.get();
    const std::string target(request.target());
    const std::string path = target.substr(0, target.find('?'));
    session_id_ = path.substr(std::strlen("/api/v1/sessions/"));
    session_id_ = session_id_.substr(0, session_id_.find('/'));
    if (!websocket::is_upgrade(request))
      return refuse(
          http::transport_problem(426, "this is a WebSocket (docs/live.md): connect with 'Upgrade: websocket'"));
    // Browsers send their page's origin; others none. A page may connect from the server's own
    // origin, or from the one CORS allows.
    const std::string origin(request[bhttp::field::origin]);
    const std::string cors = service_.limits().cors_origin;
    const std::string host(request[bhttp::field::host]);
    if (!origin.empty() && cors != "*" && origin != cors && origin != "http://" + host && origin != "https://" + host)
      return refuse(Error{"pages from " + origin + " may not open this live channel", ErrorCode::forbidden});
    // The token: Authorization, or (browsers cannot set headers on a WebSocket) offered as the
    // subprotocol "bearer.<token>" beside "mien.live.v1".
    std::optional<std::string> token;
    const std::string authorization(request[bhttp::field::authorization]);
    if (authorization.rfind("Bearer ", 0) == 0) token = authorization.substr(7);
    bool offered_ours = false;
    std::string offered(request[bhttp::field::sec_websocket_protocol]);
    for (size_t at = 0; at <= offered.size() && !offered.empty();) {
      const size_t comma = std::min(offered.find(',', at), offered.size());
      const std::string protocol = trim(offered.substr(at, comma - at));
      if (protocol == kSubprotocol) offered_ours = true;
      if (protocol.rfind("bearer.", 0) == 0) token = protocol.substr(7);
      at = comma + 1;
    }
    if (!offered.empty() && !offered_ours)
      return refuse(
          Error{"Sec-WebSocket-Protocol must offer '" + std::string(kSubprotocol) + "'", ErrorCode::malformed_input});
    http::ApiContext& c = service_.context();
    switch (c.sessions->check(session_id_, token)) {
      case sessions::Access::granted:
        break;
      case sessions::Access::no_session:
        return refuse(Error{"no session " + session_id_, ErrorCode::not_found});
      case sessions::Access::missing_token:
        return refuse(
            Error{"this session needs its token: 'Authorization: Bearer <token>', or the subprotocol "
                  "'bearer.<token>' beside '" +
                      std::string(kSubprotocol) + "'",
                  ErrorCode::unauthenticated});
      case sessions::Access::wrong_token:
        return refuse(Error{"the token does not open this session", ErrorCode::forbidden});
      case sessions::Access::unavailable:
        return refuse(Error{"the database cannot be reached", ErrorCode::unavailable});
    }
    auto session = c.sessions->get(session_id_);
    if (!session) return refuse(Error{"no session " + session_id_, ErrorCode::not_found});
    if (!service_.enter(this))
      return refuse(Error{"this server has " + std::to_string(service_.limits().max_streams) +
                              " live streams open, as many as it takes (or it is stopping)",
                          ErrorCode::busy});
    prepare(*session);
    ws_.next_layer().expires_never();
    websocket::stream_base::timeout timeout{std::chrono::seconds(10), service_.limits().idle_timeout, true};
    ws_.set_option(timeout);
    ws_.read_message_max(kMaxMessageBytes);
    ws_.set_option(websocket::stream_base::decorator([offered_ours](websocket::response_type& response) {
      response.set(bhttp::field::server, "mien");
      if (offered_ours) response.set(bhttp::field::sec_websocket_protocol, kSubprotocol);
    }));
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code e) {
      if (!e) self->on_open();
    });
  }

  void refuse(const Error& error) { refuse(http::problem(error)); }
  void refuse(const http::Response& problem) {
    const int status = problem.status;
    auto response = std::make_shared<bhttp::response<bhttp::string_body>>(bhttp::status(status), 11);
    response->set(bhttp::field::server, "mien");
    response->set(bhttp::field::content_type, problem.content_type);
    for (const auto& [name, value] : problem.headers) response->set(name, value);
    if (status == 426) {
      response->set(bhttp::field::upgrade, "websocket");
      response->set(bhttp::field::connection, "Upgrade");
    }
    response->body() = problem.body;
    response->keep_alive(false);
    response->prepare_payload();
    bhttp::async_write(ws_.next_layer(), *response, [self = shared_from_this(), response](beast::error_code, size_t) {
      beast::error_code ignored;
      self->ws_.next_layer().socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  // ---- the stream ---------------------------------------------------------------------------

  // The face's rest is the session's own parameters: a change made meanwhile (a slider in the
  // editor, a PATCH) shows in the frames within kFollowSeconds. A session deleted ends the stream.
  static constexpr double kFollowSeconds = 0.25;
  void follow_session(double t) {
    if (t < followed_at_ + kFollowSeconds) return;
    followed_at_ = t;
    const auto session = service_.context().sessions->get(session_id_);
    if (!session) return close(websocket::close_code::policy_error, "the session was deleted");
    if (session->revision == revision_) return;
    revision_ = session->revision;
    if (session->model == model_id_) base_ = session->parameters;
    own_expressions_ = session->expressions;
  }

  void prepare(const sessions::Session& session) {
    revision_ = session.revision;
    model_id_ = session.model;
    http::ApiContext& c = service_.context();
    model_ = c.models->face(session.model);
    lipsync_ = LipSync::shared(*model_);
    arkit_ = ArkitMapping::shared(*model_);
    base_ = session.parameters;
    own_expressions_ = session.expressions;
    idle_settings_ = session.animation.idle.enabled ? session.animation.idle : IdleSettings{true, 1, 1.0};
    behaviour_settings_ = session.animation.behaviour;
    build_idle();
    last_values_ = base_;
    worker_ = std::make_unique<SynthesisWorker>(
        [weak = weak_from_this(), &io = io_](SynthesisJob job, Result<Synthesis> made) {
          asio::post(io, [weak, job = std::move(job), made = std::move(made)]() mutable {
            if (auto self = weak.lock()) self->on_synthesised(std::move(job), std::move(made));
          });
        });
  }

  // Idle life leaves blinks and the gaze to the speaker's behaviour while it leads; its events
  // reach an hour past now.
  void build_idle() {
    const double at = opened_ == Clock::time_point{} ? 0.0 : now();
    idle_ = IdleLayer::build(*model_, idle_settings_, fps_, at + 3600.0,
                             std::vector<bool>(model_->parameters.size(), false), {}, behaviour_.spans());
  }

  void on_open() {
    opened_ = Clock::now();
    json names = json::array();
    for (size_t p = 0; p < model_->parameters.size(); ++p) names.push_back(model_->parameters[p].name);
    send_json({{"type", "ready"},
               {"t", 0.0},
               {"protocol", kSubprotocol},
               {"session", session_id_},
               {"replica", service_.context().replica},
               {"fps", fps_},
               {"sample_rate", kSpeechSampleRate},
               {"parameters", names},
               {"limits",
                {{"message_bytes", kMaxMessageBytes},
                 {"queued_text_bytes", kMaxQueuedTextBytes},
                 {"queued_clauses", kMaxQueuedClauses},
                 {"queued_audio_seconds", kMaxQueuedAudioSeconds}}},
               {"audio",
                {{"formats", {"PCM1", "OPUS"}},
                 {"sample_rates", {{"min", kMinAudioRate}, {"max", kMaxAudioRate}}},
                 {"delay", kListenDelaySeconds}}}});
    read();
    next_tick_ = Clock::now();
    tick();
  }

  double now() const { return std::chrono::duration<double>(Clock::now() - opened_).count(); }

  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code e, size_t) { self->on_read(e); });
  }

  void on_read(beast::error_code e) {
    if (e) return stopped();  // closed by the client, a protocol error (Beast sent its close code), or gone
    const std::string message = beast::buffers_to_string(in_.data());
    in_.consume(in_.size());
    if (ws_.got_binary()) {
      hear(message);
    } else {
      handle(message);
    }
    if (!closing_) read();
  }

  void handle(const std::string& message) {
    Command command;
    InputIssues issues = parse_command(message, command);
    if (!issues.empty()) return send_error(issues);
    switch (command.kind) {
      case Command::Kind::configure:
        return configure(command);
      case Command::Kind::text:
        if (ending_) return send_error({{"/type", "the stream is ending: no more text after 'end'"}});
        if (splitter_.pending_bytes() + command.text.size() > kMaxQueuedTextBytes)
          return send_error({{"/text", "more than " + std::to_string(kMaxQueuedTextBytes) +
                                           " bytes of text would wait to be spoken; this piece was dropped"}});
        splitter_.add(command.text);
        while (auto clause = splitter_.next()) speak(std::move(*clause));
        if (command.flush) speak(splitter_.flush());
        return;
      case Command::Kind::flush:
        if (Utterance* a = current_audio()) finish_audio(*a);
        return speak(splitter_.flush());
      case Command::Kind::interrupt:
        return interrupt();
      case Command::Kind::end:
        if (Utterance* a = current_audio()) finish_audio(*a);
        speak(splitter_.flush());
        ending_ = true;
        return;
      case Command::Kind::timing:
        return take_timing(command);
    }
  }

  void configure(const Command& command) {
    if (command.outputs && !arkit_ && wants(*command.outputs, "arkit"))
      return send_error({{"/outputs", "this session's model has no ARKit mapping (docs/interchange.md)"}});
    if (command.fps && *command.fps != fps_) {
      if (!utterances_.empty() || worker_->busy())
        return send_error({{"/fps", "the frame rate can change only while nothing is spoken or waiting"}});
      fps_ = *command.fps;
      build_idle();
    }
    if (command.voice) voice_.voice = *command.voice;
    if (command.rate) voice_.rate = *command.rate;
    if (command.pitch) voice_.pitch = *command.pitch;
    if (command.outputs) outputs_ = *command.outputs;
    if (command.record) record_ = *command.record;
    if (command.marks) {
      voice_.marks = *command.marks;
      if (!voice_.marks) carried_mark_.clear();
    }
    if (command.behaviour) {
      behaviour_settings_ = *command.behaviour;
      rebuild_speech();
    }
    send_json({{"type", "configured"},
               {"t", rounded(now())},
               {"voice", voice_.voice},
               {"rate", voice_.rate},
               {"pitch", voice_.pitch},
               {"fps", fps_},
               {"outputs", outputs_},
               {"record", record_},
               {"marks", voice_.marks},
               {"behaviour", behaviour_settings_json(behaviour_settings_)},
               {"vertex_bytes_per_second",
                wants(outputs_, "vertices")
                    ? std::lround(double(kVertexHeaderBytes + kVertexBytes * model_->vertex_count()) * fps_)
                    : 0}});
  }

  void speak(std::string clause) {
    if (clause.empty()) return;
    if (worker_->queued() >= kMaxQueuedClauses)
      return send_error({{"/text", std::to_string(kMaxQueuedClauses) +
                                       " clauses already wait to be spoken; this one was dropped: '" + clause + "'"}});
    // A [mark] reaches into the clauses after its own, as it would in one text: the clause is
    // said with the mark still holding put before it (a mark of its own takes over where it stands).
    const MarkedText marked = voice_.marks ? read_text_marks(clause, false, TextMarkTable::shared()) : MarkedText{};
    SpeechInput input = voice_;
    input.text = carried_mark_.empty() ? clause : carried_mark_ + " " + clause;
    if (marked.trailing_point)
      carried_mark_ = marked.trailing_point->name == "neutral" ? std::string() : marked.trailing_point->mark;
    worker_->push({generation_, std::move(input), {}, std::move(clause)});
  }

  // What the face says: a clause synthesised, or audio heard.
  struct Utterance {
    std::string id;
    SpeechInput input;
    std::shared_ptr<const Synthesis> synthesis;  // (none for audio heard)
    std::vector<ProsodyEvent> prosody;           // text: the synthesis's
    double start = 0.0, end = 0.0;               // stream seconds
    ClipMouth mouth;
    size_t samples_sent = 0, visemes_sent = 0, words_sent = 0;
    bool cut = false, recorded = false;
    // Audio heard: its clock's 0 shows at `start`; the phones found so far reach `heard`.
    bool audio = false, finishing = false, final = false;
    size_t audio_index = 0;
    double received_end = 0.0, heard = 0.0, last_chunk_at = 0.0, visemes_until = -1.0;
    double origin = 0.0;  // the client's audio time of this utterance's 0 (received_end counts from it)
    std::string method;
    std::vector<TimedPhoneme> phonemes;
    PitchTrack pitch;                         // audio: its voice as measured so far (16 kHz hops)
    std::vector<ClipExpression> expressions;  // text: what its marks chose
    std::string said;                         // text: the clause as the client sent it
    double prosody_at = -1e9;                 // audio: when its prosody was last found (stream seconds)
  };

  void on_synthesised(SynthesisJob job, Result<Synthesis> made) {
    if (job.generation != generation_ || closing_) return;  // interrupted since
    if (!made.ok()) {
      InputIssues issues = made.error().issues;
      if (issues.empty()) issues.push_back({"/text", made.error().message});
      for (InputIssue& i : issues) i.message += " (in '" + job.input.text + "')";
      return send_error(issues);
    }
    const size_t carried = job.input_offset();  // the bytes of a mark carried in front of the clause
    Utterance u;
    u.id = "u" + std::to_string(++utterance_count_);
    u.input = std::move(job.input);
    u.synthesis = std::make_shared<const Synthesis>(std::move(made).value());
    u.prosody = std::move(job.prosody);
    std::vector<UnknownMark> unknown = u.synthesis->unknown_marks;
    http::ApiContext& c = service_.context();
    u.expressions =
        expression_clip_marks(*u.synthesis, expression_finder(*c.model, *c.expressions, &own_expressions_), unknown);
    u.said = std::move(job.said);
    u.start = std::max(now() + kStartLeadSeconds, speech_end_);
    u.end = u.start + u.synthesis->duration;
    speech_end_ = u.end;
    if (lipsync_) {
      SpeechClip clip;
      clip.id = u.id;
      clip.input = u.input;
      clip.duration = u.synthesis->duration;
      clip.phonemes = u.synthesis->phonemes;
      clip.start_frame = u.start * fps_;
      u.mouth = lipsync_->mouth(clip, fps_);
    }
    json words = json::array();
    for (const TimedWord& w : u.synthesis->words)
      words.push_back({{"text", w.text}, {"t", rounded(u.start + w.start)}});
    json expressions = json::array(), unknown_marks = json::array();
    for (const ClipExpression& e : u.expressions)
      expressions.push_back({{"name", e.name},
                             {"intensity", e.intensity},
                             {"start", rounded(u.start + e.start)},
                             {"end", rounded(u.start + e.end)}});
    for (const UnknownMark& m : unknown)
      if (m.at >= carried) unknown_marks.push_back({{"mark", m.mark}, {"at", m.at - carried}, {"reason", m.reason}});
    send_json({{"type", "utterance"},
               {"id", u.id},
               {"text", u.said},
               {"start", rounded(u.start)},
               {"end", rounded(u.end)},
               {"words", words},
               {"expressions", expressions},
               {"unknown_marks", unknown_marks}});
    utterances_.push_back(std::move(u));
    rebuild_speech();
    send_audio(now());  // the first chunks at once, not at the next tick
  }

  void rebuild_speech() {
    std::vector<ClipMouth> mouths;
    for (const Utterance& u : utterances_)
      if (!u.cut && lipsync_) mouths.push_back(u.mouth);
    speech_ = mouths.empty() ? SpeechLayer() : SpeechLayer(std::move(mouths), fps_, *model_);
    std::vector<SpeechClip> felt;  // the expressions the text chose
    for (const Utterance& u : utterances_)
      if (!u.cut && !u.expressions.empty()) {
        SpeechClip clip;
        clip.start_frame = u.start * fps_;
        clip.duration = u.end - u.start;
        clip.expressions = u.expressions;
        felt.push_back(std::move(clip));
      }
    feeling_ = FeelingLayer::build(*model_, felt, fps_);
    // The speaker's face over what is said (text: its synthesis's prosody; audio: what is heard
    // so far).
    std::vector<SpeechClip> clips;
    for (const Utterance& u : utterances_)
      if (!u.cut && (u.synthesis || (u.audio && !u.phonemes.empty()))) clips.push_back(behaviour_clip(u));
    const bool had = behaviour_.active();
    behaviour_ = BehaviourLayer::build(*model_, clips, behaviour_settings_, fps_,
                                       std::vector<bool>(model_->parameters.size(), false));
    if (had || behaviour_.active()) build_idle();
  }

  SpeechClip behaviour_clip(const Utterance& u) const {
    SpeechClip clip;
    clip.id = u.id;
    clip.input = u.input;
    clip.start_frame = u.start * fps_;
    // Audio still coming runs on past what is heard (recognition lags the clock), so the face
    // does not take its edge for the end of the utterance.
    clip.duration = !u.audio ? u.end - u.start : u.final ? u.heard : u.heard + kGrowingAudioSeconds;
    clip.phonemes = u.synthesis ? u.synthesis->phonemes : u.phonemes;
    clip.prosody = u.prosody;
    return clip;
  }

  void interrupt() {
    const double t = now();
    ++generation_;
    splitter_.clear();
    carried_mark_.clear();  // what was interrupted takes its feeling with it
    worker_->clear();
    ending_ = false;
    fade_from_ = last_values_;
    fade_start_ = t;
    fading_ = true;
    if (listener_) listener_->drop_audio();
    for (auto it = utterances_.begin(); it != utterances_.end();) {
      if (it->audio) {
        // Heard until now; its recording (when asked for) comes with its last phones.
        if (!it->final) {
          it->end = std::max(it->start, std::min(it->end, t));
          it->cut = true;
          if (!it->finishing) finish_audio(*it);
        }
        ++it;
        continue;
      }
      if (it->start >= t) {
        it = utterances_.erase(it);
        continue;
      }
      if (it->end > t) {
        it->end = t;
        it->cut = true;
        it->samples_sent = it->synthesis->samples.size();
        record(*it);
      }
      ++it;
    }
    speech_end_ = t;
    rebuild_speech();
    // Audio not yet on its way is dropped; the client drops what it has buffered.
    for (auto it = out_.begin() + (writing_ ? 1 : 0); it != out_.end();) {
      if (it->kind == Outgoing::Kind::audio) {
        out_bytes_ -= it->data.size();
        it = out_.erase(it);
      } else {
        ++it;
      }
    }
    send_json({{"type", "interrupted"}, {"t", rounded(t)}});
  }

  // ---- audio in ------------------------------------------------------------------------------

  Utterance* current_audio() {
    for (Utterance& u : utterances_)
      if (u.audio && !u.finishing && !u.cut) return &u;
    return nullptr;
  }

  AudioListener& listener() {
    if (!listener_)
      listener_ = std::make_unique<AudioListener>([weak = weak_from_this(), &io = io_](Heard heard) {
        asio::post(io, [weak, heard = std::move(heard)]() mutable {
          if (auto self = weak.lock()) self->on_heard(std::move(heard));
        });
      });
    return *listener_;
  }

  // A new utterance of audio whose own 0 is `origin` on the client's audio clock, that clock's
  // `t0` arriving now.
  Utterance& begin_audio(double origin, double t0) {
    Utterance u;
    u.audio = true;
    u.audio_index = ++audio_count_;
    u.id = "a" + std::to_string(u.audio_index);
    u.input.voice = voice_.voice;
    u.origin = origin;
    u.start = now() - (t0 - origin) + kListenDelaySeconds;
    u.end = u.start;
    u.last_chunk_at = now();
    send_json({{"type", "listening"}, {"t", rounded(now())}, {"utterance", u.id}, {"start", rounded(u.start)}});
    utterances_.push_back(std::move(u));
    return utterances_.back();
  }

  void finish_audio(Utterance& u) {
    u.finishing = true;
    ListenTask task;
    task.kind = ListenTask::Kind::finish;
    task.generation = generation_;
    task.utterance = u.audio_index;
    listener().push(std::move(task));
  }

  void hear(const std::string& message) {
    AudioChunk chunk;
    if (InputIssues issues = parse_audio_chunk(message, chunk); !issues.empty()) return send_error(issues);
    if (ending_) return send_error({{"", "the stream is ending: no more audio after 'end'"}});
    const double seconds = chunk_seconds(chunk);
    if (seconds <= 0) return send_error({{"/packet", "is not an Opus packet (its header gives no length)"}});
    if (listener().queued_seconds() + seconds > kMaxQueuedAudioSeconds)
      return send_error({{"/samples", "more than " + std::to_string(int(kMaxQueuedAudioSeconds)) +
                                          " s of audio would wait to be heard; this chunk was dropped"}});
    Utterance* u = current_audio();
    // The audio's clock began again, or paused long: new speech; and a microphone left on for
    // longer than a recording may last goes on as the next utterance.
    if (u && ((chunk.t < 1e-6 && u->received_end > 0) || chunk.t - u->origin > u->received_end + kMaxAudioGapSeconds ||
              u->received_end + seconds > kMaxRecordingSeconds)) {
      finish_audio(*u);
      u = nullptr;
    }
    if (u && chunk.t - u->origin < u->received_end - 0.05) {
      char why[160];
      std::snprintf(why, sizeof why, "is %.3f s, inside audio already heard (to %.3f s): chunks follow one another",
                    chunk.t, u->origin + u->received_end);
      return send_error({{"/t", why}});
    }
    // New speech starts at its first chunk, unless that is near the clock's 0 (a gap before it
    // is then silence of the speech's own).
    if (!u) u = &begin_audio(chunk.t > kMaxAudioGapSeconds ? chunk.t : 0.0, chunk.t);
    const double at = chunk.t - u->origin;
    u->received_end = std::max(u->received_end, at + seconds);
    u->last_chunk_at = now();
    ListenTask task;
    task.generation = generation_;
    task.utterance = u->audio_index;
    task.at = at;
    task.keep_samples = record_;
    task.chunk = std::move(chunk);
    listener().push(std::move(task));
  }

  void take_timing(const Command& command) {
    if (ending_) return send_error({{"/type", "the stream is ending: no more timings after 'end'"}});
    Utterance* u = current_audio();
    if (!u) u = &begin_audio(0.0, 0.0);  // the timings' audio will begin at the clock's 0
    ListenTask task;
    task.kind = ListenTask::Kind::timing;
    task.generation = generation_;
    task.utterance = u->audio_index;
    task.at = command.at ? std::max(0.0, *command.at - u->origin) : u->received_end;
    task.cues = command.cues;
    task.voice = voice_.voice;
    task.keep_samples = record_;
    listener().push(std::move(task));
  }

  void on_heard(Heard heard) {
    if (closing_) return;
    if (!heard.issues.empty()) send_error(heard.issues);
    const auto found = std::find_if(utterances_.begin(), utterances_.end(),
                                    [&](const Utterance& u) { return u.audio && u.audio_index == heard.utterance; });
    if (found == utterances_.end()) return;
    Utterance& u = *found;
    if (heard.pitch_from == u.pitch.f0.size()) {
      u.pitch.hop = double(std::lround(kRecognitionSampleRate * prosody::kHopSeconds)) / kRecognitionSampleRate;
      u.pitch.f0.insert(u.pitch.f0.end(), heard.f0.begin(), heard.f0.end());
      u.pitch.energy.insert(u.pitch.energy.end(), heard.energy.begin(), heard.energy.end());
      u.pitch.energy.resize(u.pitch.f0.size(), -100.0f);
    }
    if (!u.cut) {
      u.phonemes = std::move(heard.phonemes);
      u.heard = heard.heard;
      u.method = heard.method;
      // Its prosody so far, for the speaker's face: found again at most kProsodyEverySeconds
      // (the tail changes as more is heard).
      if (heard.final || now() - u.prosody_at >= kProsodyEverySeconds) {
        ProsodySource source;
        source.phonemes = u.phonemes;
        source.pitch = &u.pitch;
        source.duration = u.heard;
        source.open_end = !heard.final;
        u.prosody = find_prosody(source);
        u.prosody_at = now();
      }
      u.end = std::max(u.end, u.start + u.heard);
      if (lipsync_) {
        SpeechClip clip;
        clip.id = u.id;
        clip.input = u.input;
        clip.duration = u.heard;
        clip.phonemes = u.phonemes;
        clip.start_frame = u.start * fps_;
        u.mouth = lipsync_->mouth(clip, fps_);
      }
      speech_dirty_ = true;
    } else if (heard.final) {
      u.phonemes = std::move(heard.phonemes);
      u.method = heard.method;
    }
    if (!heard.final) return;
    u.final = true;
    if (!u.cut) u.end = u.start + u.heard;
    send_json({{"type", "heard"},
               {"t", rounded(now())},
               {"utterance", u.id},
               {"start", rounded(u.start)},
               {"end", rounded(u.end)},
               {"method", u.method},
               {"cut", u.cut}});
    record_audio(u, std::move(heard.samples));
  }

  // ---- the clock ----------------------------------------------------------------------------

  void tick() {
    timer_.expires_at(next_tick_);
    timer_.async_wait([self = shared_from_this()](beast::error_code e) {
      if (!e && !self->closing_) self->on_tick();
    });
  }

  void on_tick() {
    const double t = now();
    follow_session(t);
    if (closing_) return;
    send_audio(t);
    if (speech_dirty_) {
      speech_dirty_ = false;
      rebuild_speech();
    }
    announce_speaking(t);  // before the first word's event
    send_events(t);
    send_frame(t);
    update_state(t);
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps_));
    next_tick_ += period;
    if (next_tick_ < Clock::now()) next_tick_ = Clock::now() + period;  // late: skip, do not burst
    if (!closing_) tick();
  }

  void send_audio(double t) {
    const size_t chunk = size_t(kAudioChunkSeconds * kSpeechSampleRate);
    for (Utterance& u : utterances_) {
      if (!u.synthesis) continue;
      const std::vector<int16_t>& samples = u.synthesis->samples;
      while (u.samples_sent < samples.size() &&
             u.start + double(u.samples_sent) / kSpeechSampleRate < t + kAudioLeadSeconds) {
        const size_t n = std::min(chunk, samples.size() - u.samples_sent);
        send_binary(encode_audio_chunk(u.start + double(u.samples_sent) / kSpeechSampleRate, kSpeechSampleRate,
                                       std::span(samples).subspan(u.samples_sent, n)));
        u.samples_sent += n;
      }
    }
  }

  void send_events(double t) {
    for (Utterance& u : utterances_) {
      if (u.cut) continue;
      if (u.audio) {
        // The tail of what is heard may still change: each viseme is told once its start has shown.
        for (const VisemeSpan& v : u.mouth.visemes)
          if (v.start > u.visemes_until && u.start + v.start <= t) {
            send_json({{"type", "viseme"},
                       {"t", rounded(u.start + v.start)},
                       {"end", rounded(u.start + v.end)},
                       {"viseme", v.viseme},
                       {"utterance", u.id}});
            u.visemes_until = v.start;
          }
        continue;
      }
      const auto& visemes = u.mouth.visemes;
      for (; u.visemes_sent < visemes.size() && u.start + visemes[u.visemes_sent].start <= t; ++u.visemes_sent) {
        const VisemeSpan& v = visemes[u.visemes_sent];
        send_json({{"type", "viseme"},
                   {"t", rounded(u.start + v.start)},
                   {"end", rounded(u.start + v.end)},
                   {"viseme", v.viseme},
                   {"utterance", u.id}});
      }
      const auto& words = u.synthesis->words;
      for (; u.words_sent < words.size() && u.start + words[u.words_sent].start <= t; ++u.words_sent)
        send_json({{"type", "word"},
                   {"t", rounded(u.start + words[u.words_sent].start)},
                   {"text", words[u.words_sent].text},
                   {"utterance", u.id}});
    }
  }

  void send_frame(double t) {
    std::vector<double> values = base_;
    if (!feeling_.empty()) feeling_.apply(t * fps_, values);
    if (!speech_.empty()) speech_.apply(t * fps_, values);
    behaviour_.apply(t * fps_, values);
    if (fading_) {
      const double w = std::clamp((t - fade_start_) / kInterruptFadeSeconds, 0.0, 1.0);
      for (size_t p = 0; p < values.size(); ++p) values[p] = fade_from_[p] + (values[p] - fade_from_[p]) * w;
      if (w >= 1.0) fading_ = false;
    }
    last_values_ = values;
    if (idle_.active()) idle_.apply(t * fps_, values);
    json frame = {{"type", "frame"}, {"t", rounded(t)}};
    if (std::find(outputs_.begin(), outputs_.end(), "parameters") != outputs_.end()) {
      json parameters = json::object();
      for (size_t p = 0; p < values.size(); ++p) parameters[model_->parameters[p].name] = rounded(values[p]);
      frame["parameters"] = std::move(parameters);
    }
    if (arkit_ && std::find(outputs_.begin(), outputs_.end(), "arkit") != outputs_.end()) {
      double weights[kArkitShapeCount];
      arkit_->weights(values, weights);
      json shapes = json::object();
      for (size_t s = 0; s < kArkitShapeCount; ++s) shapes[std::string(kArkitShapes[s])] = rounded(weights[s], 1e3);
      frame["arkit"] = std::move(shapes);
    }
    if (wants(outputs_, "shapes")) {
      // The model's own morph targets, by name, as its rig drives them.
      shape_weights_.resize(model_->targets.size());
      target_weights_into(*model_, values, shape_weights_);
      json shapes = json::object();
      for (size_t k = 0; k < model_->targets.size(); ++k)
        shapes[model_->targets[k].name] = rounded(shape_weights_[k], 1e3);
      frame["shapes"] = std::move(shapes);
    }
    if (dropped_frames_) frame["dropped_frames"] = dropped_frames_;
    send_json(frame, Outgoing::Kind::frame);
    if (wants(outputs_, "vertices")) send_vertices(t, values);
  }

  static bool wants(const std::vector<std::string>& outputs, const char* name) {
    return std::find(outputs.begin(), outputs.end(), name) != outputs.end();
  }

  // The face deformed here, as the editor's view draws it (GET …/mesh), quantised (VTX1).
  void send_vertices(double t, const std::vector<double>& values) {
    const size_t n = model_->vertex_count();
    positions_.resize(n);
    normals_.resize(n);
    if (Status s = deform_into(*model_, values, positions_, normals_, deform_scratch_); !s.ok())
      return send_error({{"/outputs", "the face could not be deformed: " + s.error().message}});
    if (!vertex_box_) {
      const float low[3] = {model_->bounds_min.x, model_->bounds_min.y, model_->bounds_min.z};
      const float high[3] = {model_->bounds_max.x, model_->bounds_max.y, model_->bounds_max.z};
      vertex_box_ = vertex_box(low, high);
    }
    send({encode_vertices(t, *vertex_box_, {&positions_[0].x, n * 3}, {&normals_[0].x, n * 3}), true,
          Outgoing::Kind::frame});
  }

  const Utterance* current_utterance(double t) const {
    for (const Utterance& u : utterances_)
      if (!u.cut && u.start <= t && t < u.end) return &u;
    return nullptr;
  }

  void announce_speaking(double t) {
    const Utterance* current = current_utterance(t);
    if (current && !speaking_) send_json({{"type", "speaking"}, {"t", rounded(t)}, {"utterance", current->id}});
    if (current) speaking_ = true;
  }

  void update_state(double t) {
    const Utterance* current = current_utterance(t);
    // Audio that has stopped coming ends its utterance.
    for (Utterance& u : utterances_)
      if (u.audio && !u.finishing && t > u.last_chunk_at + kAudioEndSeconds && t > u.start + u.received_end)
        finish_audio(u);
    const bool waiting =
        worker_->busy() || std::any_of(utterances_.begin(), utterances_.end(), [&](const Utterance& u) {
          return (!u.cut && u.end > t) || (u.audio && !u.final);
        });
    if (!current && speaking_ && !waiting) send_json({{"type", "idle"}, {"t", rounded(t)}});
    if (!current && !waiting) speaking_ = false;
    // Utterances over (a second past, for the layer's fade) are recorded and let go.
    for (auto it = utterances_.begin(); it != utterances_.end();) {
      if (it->end + 1.0 < t && (!it->audio || it->final)) {
        record(*it);
        it = utterances_.erase(it);
        rebuild_speech();
      } else {
        ++it;
      }
    }
    if (ending_ && !waiting && splitter_.pending_bytes() == 0) {
      for (Utterance& u : utterances_) record(u);
      if (pending_records_ > 0) return;  // `ended` once all is in the session
      send_json({{"type", "ended"}, {"t", rounded(t)}});
      close(websocket::close_code::normal, "ended");
    }
  }

  // ---- recording into the session -------------------------------------------------------------

  void record(Utterance& u) {
    if (!record_ || u.recorded || u.audio) return;  // (audio: record_audio, with its samples)
    u.recorded = true;
    SpeechClip clip;
    clip.input = u.input;
    clip.duration = u.end - u.start;
    for (const TimedPhoneme& p : u.synthesis->phonemes)
      if (p.start < clip.duration)
        clip.phonemes.push_back({p.symbol, p.start, std::min(p.end, clip.duration), p.viseme});
    for (const ProsodyEvent& e : u.prosody)
      if (e.start < clip.duration)
        clip.prosody.push_back({e.kind, e.start, std::min(e.end, clip.duration), e.strength});
    clip.behaviour = behaviour_settings_;
    for (const ClipExpression& e : u.expressions)
      if (e.start < clip.duration)
        clip.expressions.push_back({e.name, e.intensity, e.start, std::min(e.end, clip.duration), e.parameters});
    place_recorded(u, std::move(clip));
  }

  // Audio heard, as a clip with its recording (16 kHz, as it was recognised).
  void record_audio(Utterance& u, std::vector<int16_t> samples) {
    if (!record_ || u.recorded) return;
    u.recorded = true;
    SpeechClip clip;
    clip.input.voice = voice_.voice;
    clip.duration = u.cut ? u.end - u.start : u.heard;
    samples.resize(std::min(samples.size(), size_t(std::max(0.0, clip.duration) * kRecognitionSampleRate)));
    if (samples.empty() || clip.duration <= 0) return;
    clip.source = u.method == "recognised" ? ClipSource::audio : ClipSource::timings;
    clip.behaviour = behaviour_settings_;
    clip.method = u.method;
    for (const TimedPhoneme& p : u.phonemes)
      if (p.start < clip.duration)
        clip.phonemes.push_back({p.symbol, p.start, std::min(p.end, clip.duration), p.viseme});
    for (const ProsodyEvent& e : u.prosody)
      if (e.start < clip.duration)
        clip.prosody.push_back({e.kind, e.start, std::min(e.end, clip.duration), e.strength});
    place_recorded(u, std::move(clip), std::move(samples));
  }

  // Puts the clip (and its sound, for audio heard) into the session on the recorder's thread;
  // `recorded` (or the error) comes back from there.
  void place_recorded(const Utterance& u, SpeechClip clip, std::vector<int16_t> samples = {}) {
    if (!recorder_) recorder_ = std::make_unique<Recorder>();
    ++pending_records_;
    recorder_->push([context = &service_.context(), session = session_id_, clip = std::move(clip),
                     samples = std::move(samples), start = u.start, utterance = u.id, origin = record_origin_,
                     weak = weak_from_this(), &io = io_]() mutable {
      InputIssues issues;
      if (!samples.empty() && clip.prosody.empty())  // audio heard: its voice's prosody, here off the stream
        clip.prosody = recording_prosody(clip.phonemes, samples, kRecognitionSampleRate, clip.duration);
      std::string id = record_clip(*context, session, std::move(clip), std::move(samples), start, *origin, issues);
      for (InputIssue& i : issues) i.message = "utterance " + utterance + " was not recorded: " + i.message;
      asio::post(io, [weak, issues = std::move(issues), id = std::move(id), utterance] {
        auto self = weak.lock();
        if (!self) return;
        --self->pending_records_;
        if (self->closing_) return;
        if (!issues.empty()) return self->send_error(issues);
        self->send_json({{"type", "recorded"}, {"t", rounded(self->now())}, {"utterance", utterance}, {"clip", id}});
      });
    });
  }

  // ---- messages out -------------------------------------------------------------------------

  struct Outgoing {
    enum class Kind { control, frame, audio };
    std::string data;
    bool binary = false;
    Kind kind = Kind::control;
  };

  void send_json(const json& message, Outgoing::Kind kind = Outgoing::Kind::control) {
    send({message.dump(-1, ' ', false, json::error_handler_t::replace), false, kind});
  }
  void send_binary(std::string bytes) { send({std::move(bytes), true, Outgoing::Kind::audio}); }
  void send_error(const InputIssues& issues) {
    json errors = json::array();
    for (const InputIssue& i : issues) errors.push_back({{"pointer", i.pointer}, {"message", i.message}});
    send_json(
        {{"type", "error"}, {"t", rounded(now())}, {"message", issues_error(issues).message}, {"errors", errors}});
  }

  void send(Outgoing message) {
    if (closing_) return;
    if (message.kind == Outgoing::Kind::frame && queued_frames_ >= kMaxQueuedFrames) {
      ++dropped_frames_;  // a slow reader gets fewer frames, never a growing queue
      service_.count_dropped_frame();
      return;
    }
    if (out_bytes_ + message.data.size() > kMaxQueuedBytes)
      return close(websocket::close_code::policy_error, "the client reads too slowly");
    out_bytes_ += message.data.size();
    if (message.kind == Outgoing::Kind::frame) ++queued_frames_;
    out_.push_back(std::move(message));
    if (!writing_) write_next();
  }

  void write_next() {
    if (out_.empty()) {
      writing_ = false;
      if (close_code_) do_close();
      return;
    }
    writing_ = true;
    ws_.binary(out_.front().binary);
    ws_.async_write(asio::buffer(out_.front().data), [self = shared_from_this()](beast::error_code e, size_t) {
      Outgoing& sent = self->out_.front();
      self->out_bytes_ -= sent.data.size();
      if (sent.kind == Outgoing::Kind::frame) --self->queued_frames_;
      self->out_.pop_front();
      if (e) return self->stopped();
      self->write_next();
    });
  }

  void close(websocket::close_code code, const std::string& reason) {
    if (close_code_ || stopped_) return;
    closing_ = true;
    close_code_ = code;
    close_reason_ = reason;
    timer_.cancel();
    if (!writing_) do_close();
  }

  void do_close() {
    if (closed_sent_ || stopped_) return;
    closed_sent_ = true;
    ws_.async_close(websocket::close_reason(*close_code_, close_reason_),
                    [self = shared_from_this()](beast::error_code) { self->stopped(); });
  }

  void stopped() {
    if (stopped_) return;
    stopped_ = closing_ = true;
    timer_.cancel();
    for (Utterance& u : utterances_)
      if (u.start < now()) {
        u.end = std::min(u.end, now());
        record(u);
      }
    beast::error_code ignored;
    ws_.next_layer().socket().close(ignored);
    // Beast's own timers (its idle pings) would keep the loop running for up to half the idle
    // timeout: the stream's io_context is its own, so it simply stops.
    io_.stop();
  }

  LiveService& service_;
  asio::io_context& io_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_, in_;
  bhttp::request_parser<bhttp::empty_body> parser_;
  asio::steady_timer timer_;

  std::string session_id_, model_id_;
  int64_t revision_ = 0;
  double followed_at_ = 0.0;
  std::shared_ptr<const FaceModel> model_;
  std::shared_ptr<const LipSync> lipsync_;
  std::shared_ptr<const ArkitMapping> arkit_;
  ParameterValues base_;
  IdleSettings idle_settings_;
  IdleLayer idle_;
  FeelingLayer feeling_;
  SpeechLayer speech_;
  BehaviourSettings behaviour_settings_;
  BehaviourLayer behaviour_;
  std::unique_ptr<SynthesisWorker> worker_;
  std::unique_ptr<AudioListener> listener_;  // (started by the first audio)

  // What the client chose (configure).
  SpeechInput voice_;
  double fps_ = kDefaultFps;
  std::vector<std::string> outputs_ = {"parameters"};
  std::vector<float> shape_weights_;
  std::vector<glm::vec3> positions_, normals_;
  DeformScratch deform_scratch_;
  std::optional<VertexBox> vertex_box_;
  bool record_ = false;
  // Session seconds of stream time 0, set by the first recording (on the recorder's thread).
  std::shared_ptr<std::optional<double>> record_origin_ = std::make_shared<std::optional<double>>();
  std::unique_ptr<Recorder> recorder_;  // (started by the first recording)
  size_t pending_records_ = 0;          // recordings not yet answered

  Clock::time_point opened_, next_tick_;
  ClauseSplitter splitter_;
  std::string carried_mark_;                                // the [mark] reaching past the last clause sent, as written
  std::map<std::string, ParameterValues> own_expressions_;  // the session's, for the marks
  uint64_t generation_ = 0;  // counts interrupts: clauses synthesised before one are dropped
  size_t utterance_count_ = 0, audio_count_ = 0;
  bool speech_dirty_ = false;  // an audio utterance's mouth changed: the layer is rebuilt next tick
  std::deque<Utterance> utterances_;
  double speech_end_ = 0.0;  // when the last utterance scheduled ends
  std::vector<double> last_values_, fade_from_;
  double fade_start_ = 0.0;
  bool fading_ = false, speaking_ = false, ending_ = false;

  std::deque<Outgoing> out_;
  size_t out_bytes_ = 0, queued_frames_ = 0;
  uint64_t dropped_frames_ = 0;
  bool writing_ = false, closing_ = false, closed_sent_ = false, stopped_ = false;
  std::optional<websocket::close_code> close_code_;
  std::string close_reason_;
};

void LiveService::serve(int socket, std::string read) {
  asio::io_context io(1);
  sockaddr_storage address{};
  socklen_t length = sizeof address;
  ::getsockname(socket, reinterpret_cast<sockaddr*>(&address), &length);
  // A small send buffer: frames a slow reader has not taken then wait here, where they can be
  // dropped (kMaxQueuedFrames), not in the kernel, where they would only grow old. 128 KiB is
  // about 1.8 s of audio and frames at 30 fps.
  const int send_buffer = 128 << 10;
  ::setsockopt(socket, SOL_SOCKET, SO_SNDBUF, &send_buffer, sizeof send_buffer);
  tcp::socket connection(io);
  beast::error_code e;
  connection.assign(address.ss_family == AF_INET6 ? tcp::v6() : tcp::v4(), socket, e);
  if (e) {
    ::close(socket);
    return;
  }
  auto stream = std::make_shared<LiveStream>(*this, io, std::move(connection));
  stream->start(read);
  io.run();
  stream->finish();
}

void close_from_server(LiveStream& stream) {
  stream.close_from_server();
}

}  // namespace mien::live
