// Durable session storage in SQLite (WAL, synchronous=FULL): a write returns only after it is
// committed, so every acknowledged change survives kill -9.
#pragma once

#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "mien/error.hpp"

struct sqlite3;

namespace mien::sessions {

struct StoredSession {
  std::string id;
  std::string token_sha256;
  int64_t revision = 0;
  std::string state;  // JSON
  int64_t updated_at = 0;
};

// An uploaded model (an avatar): its file as uploaded and, when edited, its rig's mapping.
struct StoredModel {
  std::string id;
  std::string token_sha256;
  std::string name;
  int64_t created_at = 0;
  std::string glb;      // the binary glTF, as uploaded
  std::string mapping;  // JSON (GET /models/{id}/mapping); empty: the rig derived from the file
};

// Copies the database in DIR to `out` with SQLite's online backup API: a consistent snapshot,
// taken while a server keeps writing (WAL readers do not block it). Checks the copy's integrity
// and writes it atomically (a .partial file renamed at the end). Returns the sessions copied.
Result<int64_t> backup_database(const std::filesystem::path& directory, const std::filesystem::path& out);

// One edit of a session's undo (stack 0) or redo (stack 1) history, committed together with the
// session's row: push a state on top, pop the top, or clear the stack.
struct HistoryEdit {
  enum class Op { push, pop, clear };
  Op op = Op::push;
  int stack = 0;
  std::string state;  // JSON, for push
};
struct StoredHistoryEntry {
  std::string session;
  int stack = 0;
  std::string state;  // JSON; entries come oldest first
};

class SessionStore {
 public:
  // Opens (creating) DIR/mien.sqlite3.
  static Result<std::unique_ptr<SessionStore>> open(const std::filesystem::path& directory);
  ~SessionStore();

  Status put(const StoredSession& session);  // insert or replace, committed on return
  // The session's row and its history edits in one transaction, committed on return; the undo
  // stack is then trimmed to its `keep` newest entries.
  Status commit(const StoredSession& session, const std::vector<HistoryEdit>& edits, size_t keep);
  Result<std::vector<StoredHistoryEntry>> load_history();
  Status remove(const std::string& id);
  Result<std::vector<StoredSession>> load_all();
  // A session's recordings (the sound files of its recorded clips) by SHA-256, deleted with it.
  Status put_recording(const std::string& session, const std::string& sha256, const std::string& bytes);
  Result<std::optional<std::string>> recording(const std::string& session, const std::string& sha256);
  Result<std::vector<std::pair<std::string, int64_t>>> recordings(const std::string& session);  // sha256, bytes
  Status remove_recording(const std::string& session, const std::string& sha256);
  // Deletes sessions last changed before `cutoff` (unix seconds); returns their ids.
  Result<std::vector<std::string>> expire_before(int64_t cutoff);
  // Uploaded models, kept like sessions: committed on return, loaded at start-up.
  Status put_model(const StoredModel& model);  // insert or replace
  Status set_model_mapping(const std::string& id, const std::string& mapping);
  Result<std::vector<StoredModel>> load_models();
  Status remove_model(const std::string& id);
  std::filesystem::path file() const { return file_; }

 private:
  SessionStore() = default;
  Status exec(const char* sql);
  sqlite3* db_ = nullptr;
  std::mutex mutex_;
  std::filesystem::path file_;
};

}  // namespace mien::sessions
