#include "sessions/session_service.hpp"

#include <algorithm>
#include <chrono>

#include <openssl/evp.h>
#include <openssl/rand.h>

namespace mien::sessions {
namespace {
int64_t now_seconds() {
  return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

std::string random_hex(size_t bytes) {
  std::vector<unsigned char> raw(bytes);
  if (RAND_bytes(raw.data(), int(raw.size())) != 1) throw std::runtime_error("no random bytes");
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char b : raw) {
    out += digits[b >> 4];
    out += digits[b & 15];
  }
  return out;
}

std::string random_token(size_t bytes) {
  std::vector<unsigned char> raw(bytes);
  if (RAND_bytes(raw.data(), int(raw.size())) != 1) throw std::runtime_error("no random bytes");
  static const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  std::string out;
  uint32_t buffer = 0;
  int bits = 0;
  for (unsigned char b : raw) {
    buffer = (buffer << 8) | b;
    bits += 8;
    while (bits >= 6) {
      out += alphabet[(buffer >> (bits - 6)) & 63];
      bits -= 6;
    }
  }
  if (bits > 0) out += alphabet[(buffer << (6 - bits)) & 63];
  return out;
}

std::string sha256_hex(const std::string& text) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(text.data(), text.size(), digest, &length, EVP_sha256(), nullptr);
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < length; ++i) {
    out += digits[digest[i] >> 4];
    out += digits[digest[i] & 15];
  }
  return out;
}

SessionService::SessionService(std::shared_ptr<const FaceModel> model, std::shared_ptr<SessionStore> store)
    : model_(std::move(model)), store_(std::move(store)) {}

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

}  // namespace

Status SessionService::load() {
  auto stored = store_->load_all();
  if (!stored.ok()) return stored.error();
  std::lock_guard lock(mutex_);
  for (const StoredSession& row : *stored) {
    auto session = parse_stored_state(row.state, *model_, "session " + row.id + ": the stored state");
    if (!session.ok()) return session.error();
    session.value().id = row.id;
    session.value().token_sha256 = row.token_sha256;
    session.value().revision = row.revision;
    sessions_[row.id] = std::move(session).value();
  }
  auto history = store_->load_history();
  if (!history.ok()) return history.error();
  for (const StoredHistoryEntry& entry : *history) {
    const auto owner = sessions_.find(entry.session);
    if (owner == sessions_.end()) continue;  // left by a crash between the two deletes
    auto step = parse_stored_state(entry.state, *model_, "session " + entry.session + ": a stored undo step");
    if (!step.ok()) return step.error();
    step.value().id = owner->second.id;
    step.value().token_sha256 = owner->second.token_sha256;
    std::deque<Session>& stack = entry.stack == 0 ? history_[entry.session].undo : history_[entry.session].redo;
    stack.push_back(std::move(step).value());
    if (stack.size() > kHistorySteps) stack.pop_front();
  }
  return Status::success();
}

StoredSession SessionService::stored(const Session& s) const {
  return {s.id, s.token_sha256, s.revision, state_to_json(s, *model_).dump(), s.updated_at};
}

Status SessionService::persist(const Session& s) {
  return store_->put(stored(s));
}

Result<std::pair<Session, std::string>> SessionService::create(Session initial) {
  const std::string token = random_token(32);
  initial.id = random_hex(16);
  initial.token_sha256 = sha256_hex(token);
  initial.revision = 1;
  initial.created_at = initial.updated_at = now_seconds();
  std::lock_guard lock(mutex_);
  if (Status s = persist(initial); !s.ok()) return s.error();
  sessions_[initial.id] = initial;
  return std::pair{initial, token};
}

std::optional<Session> SessionService::get(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto found = sessions_.find(id);
  return found == sessions_.end() ? std::nullopt : std::optional<Session>(found->second);
}

Access SessionService::check(const std::string& id, const std::optional<std::string>& bearer) const {
  std::lock_guard lock(mutex_);
  const auto found = sessions_.find(id);
  if (found == sessions_.end()) return Access::no_session;
  if (!bearer || bearer->empty()) return Access::missing_token;
  // Comparing hashes: equal-length strings, and the secret never meets the stored value.
  const std::string hash = sha256_hex(*bearer);
  unsigned char difference = 0;
  for (size_t i = 0; i < hash.size() && i < found->second.token_sha256.size(); ++i)
    difference |= static_cast<unsigned char>(hash[i] ^ found->second.token_sha256[i]);
  return difference == 0 && hash.size() == found->second.token_sha256.size() ? Access::granted : Access::wrong_token;
}

Status SessionService::remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  if (Status s = store_->remove(id); !s.ok()) return s;
  sessions_.erase(id);
  history_.erase(id);
  auto [begin, end] = listeners_.equal_range(id);
  for (auto it = begin; it != end; ++it)
    if (auto l = it->second.lock()) {
      l->push("event: deleted\ndata: {}\n\n");
      l->close();
    }
  listeners_.erase(id);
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

// Called with mutex_ held.
void SessionService::publish(const std::string& id, const Session& session, const std::string& what) {
  const nlohmann::json data = {{"revision", session.revision}, {"changed", what}};
  const std::string event =
      "event: change\nid: " + std::to_string(session.revision) + "\ndata: " + data.dump() + "\n\n";
  auto [begin, end] = listeners_.equal_range(id);
  for (auto it = begin; it != end;) {
    if (auto l = it->second.lock()) {
      l->push(event);
      ++it;
    } else {
      it = listeners_.erase(it);
    }
  }
}

Result<Session> SessionService::mutate(const std::string& id, std::optional<int64_t> if_match,
                                       const std::function<bool(Session&)>& change, const std::string& what,
                                       const std::string& gesture) {
  std::lock_guard lock(mutex_);
  const auto found = sessions_.find(id);
  if (found == sessions_.end()) return Error{"no session " + id, ErrorCode::not_found};
  if (if_match && *if_match != found->second.revision)
    return Error{"the session is at revision " + std::to_string(found->second.revision), ErrorCode::stale_revision};
  Session copy = found->second;
  if (!change(copy)) return Error{"the change is invalid", ErrorCode::invalid_input};
  ++copy.revision;
  copy.updated_at = now_seconds();
  History& h = history_[id];
  const bool same_gesture = !gesture.empty() && gesture == h.gesture && !h.undo.empty() && h.redo.empty();
  // The change and its undo step are committed together.
  std::vector<HistoryEdit> edits;
  if (!same_gesture) edits.push_back({HistoryEdit::Op::push, 0, state_to_json(found->second, *model_).dump()});
  if (!h.redo.empty()) edits.push_back({HistoryEdit::Op::clear, 1, {}});
  if (Status s = store_->commit(stored(copy), edits, kHistorySteps); !s.ok()) return s.error();
  if (!same_gesture) h.undo.push_back(found->second);
  if (h.undo.size() > kHistorySteps) h.undo.pop_front();
  h.redo.clear();
  h.gesture = gesture;
  found->second = copy;
  publish(id, copy, what);
  return copy;
}

Result<Session> SessionService::step(const std::string& id, std::optional<int64_t> if_match, bool back) {
  std::lock_guard lock(mutex_);
  const auto found = sessions_.find(id);
  if (found == sessions_.end()) return Error{"no session " + id, ErrorCode::not_found};
  if (if_match && *if_match != found->second.revision)
    return Error{"the session is at revision " + std::to_string(found->second.revision), ErrorCode::stale_revision};
  History& h = history_[id];
  std::deque<Session>& from = back ? h.undo : h.redo;
  std::deque<Session>& to = back ? h.redo : h.undo;
  if (from.empty())
    return Error{back ? "there is nothing to undo" : "there is nothing to redo", ErrorCode::nothing_to_do};
  Session restored = from.back();
  restored.revision = found->second.revision + 1;  // revisions only grow, so ETags stay unique
  restored.updated_at = now_seconds();
  const std::vector<HistoryEdit> edits = {
      {HistoryEdit::Op::pop, back ? 0 : 1, {}},
      {HistoryEdit::Op::push, back ? 1 : 0, state_to_json(found->second, *model_).dump()}};
  if (Status s = store_->commit(stored(restored), edits, kHistorySteps); !s.ok()) return s.error();
  from.pop_back();
  to.push_back(found->second);
  h.gesture.clear();
  found->second = restored;
  publish(id, restored, back ? "undo" : "redo");
  return restored;
}

Result<Session> SessionService::undo(const std::string& id, std::optional<int64_t> if_match) {
  return step(id, if_match, true);
}
Result<Session> SessionService::redo(const std::string& id, std::optional<int64_t> if_match) {
  return step(id, if_match, false);
}

size_t SessionService::count() const {
  std::lock_guard lock(mutex_);
  return sessions_.size();
}

size_t SessionService::count_on_model(const std::string& model) const {
  std::lock_guard lock(mutex_);
  return size_t(std::count_if(sessions_.begin(), sessions_.end(),
                              [&](const auto& entry) { return entry.second.model == model; }));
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
  std::lock_guard lock(mutex_);
  const auto found = sessions_.find(id);
  if (found == sessions_.end()) return Error{"no such session", ErrorCode::not_found};
  auto stored = store_->recordings(id);
  if (!stored.ok()) return stored.error();
  int64_t total = int64_t(bytes.size());
  for (const auto& [sha, size] : *stored) {
    if (sha == sha256) return Status::success();  // the same sound again
    total += size;
  }
  if (total <= int64_t(recording_limit_)) return store_->put_recording(id, sha256, bytes);
  // Over the bound: drop the recordings no clip uses any more, in the session or its history.
  const History& history = history_[id];
  for (const auto& entry : *stored) {
    const std::string& sha = entry.first;  // (a lambda may not capture a structured binding in C++20)
    const auto uses = [&sha](const Session& s) { return refers_to(s, sha); };
    const bool used = uses(found->second) || std::any_of(history.undo.begin(), history.undo.end(), uses) ||
                      std::any_of(history.redo.begin(), history.redo.end(), uses);
    if (used) continue;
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
  auto ids = store_->expire_before(cutoff);
  if (!ids.ok()) return ids.error();
  std::lock_guard lock(mutex_);
  for (const auto& id : *ids) {
    sessions_.erase(id);
    history_.erase(id);
  }
  return ids->size();
}

}  // namespace mien::sessions
