#include "sessions/session_service.hpp"

#include "security/secrets.hpp"

#include <algorithm>
#include <chrono>

namespace mien::sessions {
namespace {
int64_t now_seconds() {
  return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

Error stale_revision_error(int64_t current) {
  return Error{
      .message = "If-Match names no current ETag of this session: it is at revision " + std::to_string(current),
      .code = ErrorCode::stale_revision,
      .current_revision = current};
}

SessionService::SessionService(std::shared_ptr<const FaceModel> model, std::shared_ptr<storage::Store> store,
                               std::string replica)
    : model_(std::move(model)), store_(std::move(store)), replica_(std::move(replica)) {
  if (replica_.empty()) replica_ = secrets::random_hex(8);
}

namespace {

// A stored state (the sessions' rows and their undo steps alike), with `what` naming it in errors.
Result<Session> parse_stored_state(const std::string& text, const FaceModel& model, const std::string& what) {
  nlohmann::json state;
  try {
    state = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return Error{what + " is not JSON: " + e.what()};
  }
  auto session = state_from_json(state, model);
  if (!session.ok()) return Error{what + ": " + session.error().message};
  return session;
}

Result<Session> session_of_row(const storage::SessionRow& row, const FaceModel& model) {
  auto session = parse_stored_state(row.state, model, "session " + row.id + ": the stored state");
  if (!session.ok()) return session.error();
  session.value().id = row.id;
  session.value().token_sha256 = row.token_sha256;
  session.value().revision = row.revision;
  session.value().updated_at = row.updated_at;
  return session;
}

std::string change_event(int64_t revision, const std::string& what) {
  const nlohmann::json data = {{"revision", revision}, {"changed", what}};
  return "event: change\nid: " + std::to_string(revision) + "\ndata: " + data.dump() + "\n\n";
}
const std::string kDeletedEvent = "event: deleted\ndata: {}\n\n";
// The channel replicas tell each other of their changes on.
const std::string kChannel = "mien_sessions";

}  // namespace

Status SessionService::load() {
  auto rows = store_->sessions();
  if (!rows.ok()) return rows.error();
  std::map<std::string, Cached> loaded;
  for (const storage::SessionRow& row : *rows) {
    auto session = session_of_row(row, *model_);
    if (!session.ok()) return session.error();
    loaded[row.id] = {std::move(session).value(), row.gesture};
  }
  // (Undo steps are read when they are used.)
  std::lock_guard lock(mutex_);
  cache_ = std::move(loaded);
  return Status::success();
}

storage::SessionRow SessionService::stored(const Session& s, const std::string& gesture) const {
  return {s.id, s.token_sha256, s.revision, state_to_json(s, *model_).dump(), s.updated_at, s.model, gesture};
}

std::optional<SessionService::Cached> SessionService::cached(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto found = cache_.find(id);
  if (found == cache_.end()) return std::nullopt;
  return found->second;
}

Result<std::optional<SessionService::Cached>> SessionService::fresh(const std::string& id) const {
  int64_t cached_revision = -1;
  {
    std::lock_guard lock(mutex_);
    const auto found = cache_.find(id);
    if (!store_->shared()) {
      if (found == cache_.end()) return std::optional<Cached>();
      return std::optional<Cached>(found->second);
    }
    if (found != cache_.end()) cached_revision = found->second.session.revision;
  }
  auto revision = store_->session_revision(id);
  if (!revision.ok()) return revision.error();
  if (!*revision) {
    std::lock_guard lock(mutex_);
    cache_.erase(id);
    return std::optional<Cached>();
  }
  if (**revision == cached_revision) {
    std::lock_guard lock(mutex_);
    const auto found = cache_.find(id);
    if (found != cache_.end() && found->second.session.revision == cached_revision)
      return std::optional<Cached>(found->second);
  }
  // Changed through another replica (or not read here yet): read it again.
  auto row = store_->session(id);
  if (!row.ok()) return row.error();
  std::lock_guard lock(mutex_);
  if (!*row) {
    cache_.erase(id);
    return std::optional<Cached>();
  }
  auto session = session_of_row(**row, *model_);
  if (!session.ok()) return session.error();
  if (cache_.size() >= kMaxSessions) cache_.erase(cache_.begin());  // a bound, not a policy: it is only a cache
  Cached entry{std::move(session).value(), (*row)->gesture};
  cache_[id] = entry;
  return std::optional<Cached>(std::move(entry));
}

std::mutex& SessionService::writer_lock(const std::string& id) {
  return writers_[std::hash<std::string>{}(id) % writers_.size()];
}

Result<std::pair<Session, std::string>> SessionService::create(Session initial) {
  const std::string token = secrets::random_token(32);
  initial.id = secrets::random_hex(16);
  initial.token_sha256 = secrets::sha256_hex(token);
  initial.revision = 1;
  initial.created_at = initial.updated_at = now_seconds();
  if (Status s = store_->insert_session(stored(initial, "")); !s.ok()) return s.error();
  std::lock_guard lock(mutex_);
  cache_[initial.id] = {initial, ""};
  return std::pair{initial, token};
}

std::optional<Session> SessionService::get(const std::string& id) const {
  auto found = fresh(id);
  if (!found.ok() || !*found) return std::nullopt;
  return (*found)->session;
}

Access SessionService::check(const std::string& id, const std::optional<std::string>& bearer) const {
  // A session's token never changes: a cached copy answers this. (One deleted through another
  // replica meanwhile is found gone by the read or the write that follows: they check.)
  Result<std::optional<Cached>> found = cached(id);
  if (!*found) found = fresh(id);
  if (!found.ok()) return Access::unavailable;
  if (!*found) return Access::no_session;
  if (!bearer || bearer->empty()) return Access::missing_token;
  // Comparing hashes: equal-length strings, and the secret never meets the stored value.
  const std::string hash = secrets::sha256_hex(*bearer);
  const std::string& stored_hash = (*found)->session.token_sha256;
  unsigned char difference = 0;
  for (size_t i = 0; i < hash.size() && i < stored_hash.size(); ++i)
    difference |= static_cast<unsigned char>(hash[i] ^ stored_hash[i]);
  return difference == 0 && hash.size() == stored_hash.size() ? Access::granted : Access::wrong_token;
}

Status SessionService::remove(const std::string& id) {
  std::lock_guard writer(writer_lock(id));
  if (Status s = store_->remove_session(id); !s.ok()) return s;
  {
    std::lock_guard lock(mutex_);
    cache_.erase(id);
  }
  deliver(id, kDeletedEvent, true);
  if (store_->shared())
    (void)store_->database().notify(kChannel, nlohmann::json{{"o", replica_}, {"s", id}, {"d", 1}}.dump());
  return Status::success();
}

void Listener::push(std::string event) {
  std::lock_guard lock(mutex_);
  events_.push_back(std::move(event));
  ready_.notify_one();
}

std::string Listener::next(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  ready_.wait_for(lock, timeout, [&] { return !events_.empty() || closed_; });
  if (events_.empty()) return "";
  std::string event = std::move(events_.front());
  events_.pop_front();
  return event;
}

void Listener::close() {
  std::lock_guard lock(mutex_);
  closed_ = true;
  ready_.notify_all();
}

bool Listener::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

std::shared_ptr<Listener> SessionService::listen(const std::string& id) {
  auto listener = std::make_shared<Listener>();
  std::lock_guard lock(mutex_);
  if (closing_) listener->close();
  listeners_.emplace(id, listener);
  return listener;
}

void SessionService::close_listeners() {
  std::lock_guard lock(mutex_);
  closing_ = true;
  for (auto& [id, weak] : listeners_)
    if (auto l = weak.lock()) l->close();
  listeners_.clear();
}

void SessionService::deliver(const std::string& id, const std::string& event, bool close) {
  std::lock_guard lock(mutex_);
  auto [begin, end] = listeners_.equal_range(id);
  for (auto it = begin; it != end;) {
    if (auto l = it->second.lock()) {
      l->push(event);
      if (close) l->close();
      ++it;
    } else {
      it = listeners_.erase(it);
    }
  }
  if (close) listeners_.erase(id);
}

// The notice that tells the other replicas of a change; it is committed with the change.
std::pair<std::string, std::string> SessionService::notice(const Session& session, const std::string& what) const {
  if (!store_->shared()) return {};
  return {kChannel, nlohmann::json{{"o", replica_}, {"s", session.id}, {"r", session.revision}, {"c", what}}.dump()};
}

void SessionService::publish(const std::string& id, const Session& session, const std::string& what) {
  deliver(id, change_event(session.revision, what), false);
}

void SessionService::hear_other_replicas() {
  if (!store_->shared() || hearing_) return;
  hearing_ = true;
  store_->database().listen(kChannel, [this](const std::string& notice) { heard(notice); });
}

SessionService::~SessionService() {
  if (hearing_) store_->database().stop_listening();
}

void SessionService::heard(const std::string& notice) {
  const auto n = nlohmann::json::parse(notice, nullptr, false);
  if (!n.is_object() || n.value("o", "") == replica_ || !n.contains("s") || !n["s"].is_string()) return;
  const std::string id = n["s"].get<std::string>();
  if (n.contains("d")) {
    {
      std::lock_guard lock(mutex_);
      cache_.erase(id);
    }
    deliver(id, kDeletedEvent, true);
    return;
  }
  if (!n.contains("r") || !n["r"].is_number_integer()) return;
  deliver(id, change_event(n["r"].get<int64_t>(), n.value("c", "state")), false);
}

Result<Session> SessionService::mutate(const std::string& id, std::optional<int64_t> if_match,
                                       const std::function<bool(Session&)>& change, const std::string& what,
                                       const std::string& gesture) {
  std::lock_guard writer(writer_lock(id));
  // Another replica may commit between our read and our write; then the write finds the row
  // moved on, and the change is made again on what that replica wrote (or, with If-Match, refused).
  for (int attempt = 0;; ++attempt) {
    // First from the cache: a write names the revision it replaces, so a stale copy costs a
    // failed write and a second try, not a wrong answer; an up-to-date one saves a read.
    Result<std::optional<Cached>> found = attempt == 0 ? cached(id) : std::optional<Cached>();
    if (!*found || (if_match && *if_match != (**found).session.revision)) found = fresh(id);
    if (!found.ok()) return found.error();
    if (!*found) return Error{"no session " + id, ErrorCode::not_found};
    const Session& current = (*found)->session;
    if (if_match && *if_match != current.revision) return stale_revision_error(current.revision);
    Session copy = current;
    if (!change(copy)) return Error{"the change is invalid", ErrorCode::invalid_input};
    ++copy.revision;
    copy.updated_at = now_seconds();
    // A run of changes with one gesture name (a drag) is one undo step: the state before its first.
    const bool same_gesture = !gesture.empty() && gesture == (*found)->gesture;
    std::vector<storage::HistoryEdit> edits;
    if (!same_gesture) edits.push_back({storage::HistoryEdit::Op::push, 0, state_to_json(current, *model_).dump()});
    edits.push_back({storage::HistoryEdit::Op::clear, 1, {}});
    auto won =
        store_->commit_session(stored(copy, gesture), current.revision, edits, kHistorySteps, notice(copy, what));
    if (!won.ok()) return won.error();
    if (*won) {
      {
        std::lock_guard lock(mutex_);
        cache_[id] = {copy, gesture};
      }
      publish(id, copy, what);
      return copy;
    }
    // Lost to another replica: with If-Match that is the client's 412 only if the copy was
    // current (a stale cached copy is read again and tried once more).
    if ((if_match && attempt > 0) || attempt >= 20) return lost_race_error(id);
  }
}

Result<Session> SessionService::step(const std::string& id, std::optional<int64_t> if_match, bool back) {
  std::lock_guard writer(writer_lock(id));
  for (int attempt = 0;; ++attempt) {
    auto found = fresh(id);
    if (!found.ok()) return found.error();
    if (!*found) return Error{"no session " + id, ErrorCode::not_found};
    const Session& current = (*found)->session;
    if (if_match && *if_match != current.revision) return stale_revision_error(current.revision);
    auto top = store_->history_top(id, back ? 0 : 1);
    if (!top.ok()) return top.error();
    if (!*top) return Error{back ? "there is nothing to undo" : "there is nothing to redo", ErrorCode::nothing_to_do};
    auto restored = parse_stored_state(**top, *model_, "session " + id + ": a stored undo step");
    if (!restored.ok()) return restored.error();
    restored.value().id = current.id;
    restored.value().token_sha256 = current.token_sha256;
    restored.value().revision = current.revision + 1;  // revisions only grow, so ETags stay unique
    restored.value().updated_at = now_seconds();
    const std::vector<storage::HistoryEdit> edits = {
        {storage::HistoryEdit::Op::pop, back ? 0 : 1, {}},
        {storage::HistoryEdit::Op::push, back ? 1 : 0, state_to_json(current, *model_).dump()}};
    auto won = store_->commit_session(stored(*restored, ""), current.revision, edits, kHistorySteps,
                                      notice(*restored, back ? "undo" : "redo"));
    if (!won.ok()) return won.error();
    if (*won) {
      {
        std::lock_guard lock(mutex_);
        cache_[id] = {*restored, ""};
      }
      publish(id, *restored, back ? "undo" : "redo");
      return *restored;
    }
    if (if_match || attempt >= 20) return lost_race_error(id);
  }
}

Error SessionService::lost_race_error(const std::string& id) const {
  Error error{"the session was changed by another server meanwhile", ErrorCode::stale_revision};
  if (auto now = fresh(id); now.ok() && *now) error.current_revision = (**now).session.revision;
  return error;
}

Result<Session> SessionService::undo(const std::string& id, std::optional<int64_t> if_match) {
  return step(id, if_match, true);
}
Result<Session> SessionService::redo(const std::string& id, std::optional<int64_t> if_match) {
  return step(id, if_match, false);
}

Result<size_t> SessionService::count() const {
  if (!store_->shared()) {
    std::lock_guard lock(mutex_);
    return cache_.size();
  }
  auto n = store_->count_sessions();
  if (!n.ok()) return n.error();
  return size_t(*n);
}

size_t SessionService::count_on_model(const std::string& model) const {
  auto n = store_->count_sessions_on_model(model);
  return n.ok() ? size_t(*n) : 0;
}

}  // namespace mien::sessions

namespace mien::sessions {

namespace {

bool refers_to(const Session& session, const std::string& sha256) {
  return std::any_of(session.animation.speech.begin(), session.animation.speech.end(),
                     [&](const SpeechClip& c) { return c.audio == sha256; });
}

}  // namespace

Status SessionService::store_recording(const std::string& id, const std::string& sha256, const std::string& bytes) {
  std::lock_guard writer(writer_lock(id));
  auto found = fresh(id);
  if (!found.ok()) return found.error();
  if (!*found) return Error{"no such session", ErrorCode::not_found};
  auto stored = store_->recordings(id);
  if (!stored.ok()) return stored.error();
  int64_t total = int64_t(bytes.size());
  for (const auto& [sha, size] : *stored) {
    if (sha == sha256) return Status::success();  // the same sound again
    total += size;
  }
  if (total <= int64_t(recording_limit_)) return store_->put_recording(id, sha256, bytes);
  // Over the bound: drop the recordings no clip uses any more, in the session or its history.
  auto history_texts = store_->history_states(id);
  if (!history_texts.ok()) return history_texts.error();
  std::vector<Session> history;
  for (const std::string& text : *history_texts)
    if (auto step = parse_stored_state(text, *model_, "an undo step"); step.ok())
      history.push_back(std::move(step).value());
  for (const auto& entry : *stored) {
    const std::string& sha = entry.first;  // (a lambda may not capture a structured binding in C++20)
    const auto uses = [&sha](const Session& s) { return refers_to(s, sha); };
    if (uses((*found)->session) || std::any_of(history.begin(), history.end(), uses)) continue;
    if (Status s = store_->remove_recording(id, sha); !s.ok()) return s;
    total -= entry.second;
  }
  if (total > int64_t(recording_limit_))
    return Error{"the session's recordings would take " + std::to_string(total) + " bytes, more than the " +
                     std::to_string(recording_limit_ >> 20) + " MiB a session may keep",
                 ErrorCode::invalid_input};
  return store_->put_recording(id, sha256, bytes);
}

Result<std::optional<std::string>> SessionService::recording(const std::string& id, const std::string& sha256) const {
  return store_->recording(id, sha256);
}

Result<size_t> SessionService::expire_before(int64_t cutoff) {
  auto ids = store_->expire_sessions_before(cutoff);
  if (!ids.ok()) return ids.error();
  for (const auto& id : *ids) {
    {
      std::lock_guard lock(mutex_);
      cache_.erase(id);
    }
    deliver(id, kDeletedEvent, true);
  }
  return ids->size();
}

}  // namespace mien::sessions
