// Sessions, stored in the database (storage/store.hpp) and cached here: every change is committed
// before it is acknowledged. With several replicas on one PostgreSQL database, a cached session
// is checked against the database's revision before each use, a change is written only over the
// revision it was made from (so two replicas never both win a race), and change notices reach the
// event streams of every replica (LISTEN/NOTIFY). Thread-safe; changes to one session are made
// one at a time, changes to different sessions in parallel.
#pragma once

#include <array>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "mien/model/face_model.hpp"
#include "sessions/session.hpp"
#include "storage/store.hpp"

namespace mien::sessions {

// A change that named a revision the session is no longer at (HTTP: 412 with its ETag).
Error stale_revision_error(int64_t current);

enum class Access { granted, missing_token, wrong_token, no_session, unavailable };  // unavailable: the database

// Change notices for server-sent events: one queue per listener.
class Listener {
 public:
  void push(std::string event);
  // The next event, or "" after `timeout` (or when closed).
  std::string next(std::chrono::milliseconds timeout);
  void close();
  bool closed() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::string> events_;
  bool closed_ = false;
};

// Sessions one server holds at most: far more than its editors use at once (idle ones expire
// after the TTL), and a bound that a script creating sessions in a loop runs into instead of
// the machine's memory.
inline constexpr size_t kMaxSessions = 10000;
// The sound files one session keeps for its recorded clips (each at most kMaxRecordingBytes).
inline constexpr size_t kMaxSessionRecordingBytes = 256u << 20;

class SessionService {
 public:
  // `replica` names this server among those sharing the database (its notices carry it).
  SessionService(std::shared_ptr<const FaceModel> model, std::shared_ptr<storage::Store> store,
                 std::string replica = "");
  ~SessionService();  // stops hearing other replicas first: their notices would reach a service gone
  Status load();      // reads every stored session into the cache, checking that each one reads (at start-up)
  // Hears the changes other replicas make (PostgreSQL notices) and passes them to this one's
  // event streams. Nothing to hear on SQLite, which one server has to itself.
  void hear_other_replicas();

  // Creates and stores a session; returns it and its bearer token (shown once).
  Result<std::pair<Session, std::string>> create(Session initial);
  std::optional<Session> get(const std::string& id) const;
  Access check(const std::string& id, const std::optional<std::string>& bearer) const;
  Status remove(const std::string& id);

  // Applies `change` to a copy of the session; if it returns true the copy, with the revision
  // incremented, is stored and becomes the session; false leaves the session as it was
  // (ErrorCode::invalid_input). An `if_match` revision other than the current one stops it
  // first (ErrorCode::stale_revision); an unknown id is ErrorCode::not_found.
  // Changes sent with the same non-empty `gesture` one after another (a slider drag) make one undo
  // step: the state before the first of them.
  Result<Session> mutate(const std::string& id, std::optional<int64_t> if_match,
                         const std::function<bool(Session&)>& change, const std::string& what = "state",
                         const std::string& gesture = "");

  // Listens to a session's changes; every listener is closed when the session is deleted or
  // the server shuts down.
  std::shared_ptr<Listener> listen(const std::string& id);
  void close_listeners();
  // Steps back or forward through the session's history (kHistorySteps deep, stored with the
  // session, so it survives a restart);
  // each step is itself a change with a new revision. An empty history is
  // ErrorCode::nothing_to_do.
  static constexpr size_t kHistorySteps = 200;
  Result<Session> undo(const std::string& id, std::optional<int64_t> if_match);
  Result<Session> redo(const std::string& id, std::optional<int64_t> if_match);
  Result<size_t> count() const;                           // in the database (an error: it cannot be reached)
  size_t count_on_model(const std::string& model) const;  // sessions that animate this model

  // A recorded clip's sound file, by its SHA-256, kept in the store with the session (and deleted
  // with it). Past the recording limit (default kMaxSessionRecordingBytes) the recordings no clip of the session or its
  // history uses are dropped; if that is not enough, invalid_input.
  Status store_recording(const std::string& id, const std::string& sha256, const std::string& bytes);
  void set_recording_limit(size_t bytes) { recording_limit_ = bytes; }  // (`serve --recording-storage`)
  Result<std::optional<std::string>> recording(const std::string& id, const std::string& sha256) const;
  // Deletes sessions unchanged since `cutoff` (unix seconds); returns how many.
  Result<size_t> expire_before(int64_t cutoff);

 private:
  // A session as last read or written, with the gesture its newest undo step may grow by.
  struct Cached {
    Session session;
    std::string gesture;
  };
  // The session as the database has it now: the cached copy when its revision is current (on
  // SQLite the cache is the truth: this process is its only writer).
  Result<std::optional<Cached>> fresh(const std::string& id) const;
  std::optional<Cached> cached(const std::string& id) const;  // as last seen here, unchecked
  Result<Session> step(const std::string& id, std::optional<int64_t> if_match, bool back);
  // A change that lost to another replica's for good: stale, at the revision that replica wrote.
  Error lost_race_error(const std::string& id) const;
  void publish(const std::string& id, const Session& session, const std::string& what);  // to this one's listeners
  std::pair<std::string, std::string> notice(const Session& session, const std::string& what) const;
  void deliver(const std::string& id, const std::string& event, bool close);
  void heard(const std::string& notice);
  std::mutex& writer_lock(const std::string& id);
  storage::SessionRow stored(const Session& session, const std::string& gesture) const;
  std::multimap<std::string, std::weak_ptr<Listener>> listeners_;
  bool closing_ = false;
  std::shared_ptr<const FaceModel> model_;
  std::shared_ptr<storage::Store> store_;
  std::string replica_;
  bool hearing_ = false;
  mutable std::mutex mutex_;  // the cache and the listeners
  mutable std::map<std::string, Cached> cache_;
  std::array<std::mutex, 64> writers_;  // one change at a time per session, by a hash of its id
  size_t recording_limit_ = kMaxSessionRecordingBytes;
};

}  // namespace mien::sessions
