// Everything Mien keeps, in one database (storage/database.hpp): sessions with their undo
// history and recordings, uploaded models, and background jobs with their results. Each call is
// committed when it returns, so an acknowledged change survives kill -9 of the server (and, on
// PostgreSQL, is what every other replica reads next).
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mien/base/error.hpp"
#include "storage/database.hpp"

namespace mien::storage {

struct SessionRow {
  std::string id;
  std::string token_sha256;
  int64_t revision = 0;  // the row's version: a commit names the one it replaces
  std::string state;     // JSON
  int64_t updated_at = 0;
  std::string model;    // "" for the built-in head
  std::string gesture;  // of the newest undo step, while a drag may still add to it
};

// One edit of a session's undo (stack 0) or redo (stack 1) history, committed together with the
// session's row: push a state on top, pop the top, or clear the stack.
struct HistoryEdit {
  enum class Op { push, pop, clear };
  Op op = Op::push;
  int stack = 0;
  std::string state;  // JSON, for push
};

// An uploaded model (an avatar): its file as uploaded and, when edited, its rig's mapping.
struct ModelRow {
  std::string id;
  std::string token_sha256;
  std::string name;
  int64_t created_at = 0;
  std::string glb;      // the binary glTF, as uploaded
  std::string mapping;  // JSON (GET /models/{id}/mapping); empty: the rig derived from the file
  int64_t revision = 1;
};

// A background job. `spec` (JSON) and `input` (bytes, a recording) are what a replica needs to
// run it; `owner` and the lease say which replica runs it now.
struct JobRow {
  std::string id, kind;
  int lane = 0;
  std::string session, token_sha256;
  std::string state = "queued";  // queued, running, done, failed
  int64_t done = 0, total = 0;
  std::string error, issues;  // issues: a JSON array of {pointer, message}, or ""
  std::string spec, input;
  std::string content_type, filename;
  int64_t result_bytes = 0;
  std::string owner;
  int64_t attempts = 0;
  int64_t created_at = 0;  // ms, the database's clock
};

class Store {
 public:
  // Opens (creating) the database `where` names (a postgresql:// URL or an SQLite file) and
  // brings its schema up to date.
  static Result<std::shared_ptr<Store>> open(const std::string& where, int pool = 8);
  explicit Store(std::unique_ptr<Database> db);

  Database& database() { return *db_; }
  bool shared() const { return db_->shared(); }
  std::string describe() const { return db_->describe(); }

  // Sessions.
  Status insert_session(const SessionRow& row);
  Result<std::optional<SessionRow>> session(const std::string& id);
  Result<std::optional<int64_t>> session_revision(const std::string& id);
  // Replaces the row at revision `expected` with `row` and applies the history edits, in one
  // transaction; then trims the undo stack to its `keep` newest steps. False, with nothing
  // written, when the stored row is no longer at `expected` (another writer won).
  // `notice`, when given, goes to the other processes on the database (Database::notify) as
  // part of the same transaction: they hear of the change exactly when it is committed.
  Result<bool> commit_session(const SessionRow& row, int64_t expected, const std::vector<HistoryEdit>& edits,
                              size_t keep, const std::pair<std::string, std::string>& notice = {});
  Result<std::optional<std::string>> history_top(const std::string& id, int stack);
  Result<std::vector<std::string>> history_states(const std::string& id);  // both stacks
  Result<std::vector<SessionRow>> sessions();
  Result<int64_t> count_sessions();
  Result<int64_t> count_sessions_on_model(const std::string& model);
  Status remove_session(const std::string& id);  // with its history and recordings
  // Deletes sessions last changed before `cutoff` (unix seconds); returns their ids.
  Result<std::vector<std::string>> expire_sessions_before(int64_t cutoff);

  // A session's recordings (the sound files of its recorded clips) by SHA-256.
  Status put_recording(const std::string& session, const std::string& sha256, const std::string& bytes);
  Result<std::optional<std::string>> recording(const std::string& session, const std::string& sha256);
  Result<std::vector<std::pair<std::string, int64_t>>> recordings(const std::string& session);  // sha256, bytes
  Status remove_recording(const std::string& session, const std::string& sha256);

  // Uploaded models.
  Status insert_model(const ModelRow& row);
  Result<std::optional<ModelRow>> model(const std::string& id);
  Result<std::optional<int64_t>> model_revision(const std::string& id);
  Result<std::vector<std::pair<std::string, int64_t>>> model_revisions();  // id, revision; oldest first
  Result<int64_t> count_models();
  // Sets the mapping and moves the revision on; returns the new revision (nullopt: no such model).
  Result<std::optional<int64_t>> set_model_mapping(const std::string& id, const std::string& mapping);
  Status remove_model(const std::string& id);

  // Jobs.
  Status insert_job(const JobRow& row);
  Result<std::optional<JobRow>> job(const std::string& id);  // without its spec, input and result
  Result<std::optional<std::string>> job_result(const std::string& id);
  // Takes the oldest waiting job of `lane`, or a running one whose lease has run out, for
  // `owner` until `lease_ms` from now; jobs already tried `max_attempts` times fail instead.
  Result<std::optional<JobRow>> claim_job(int lane, const std::string& owner, int64_t lease_ms, int max_attempts);
  // These act only while `owner` holds the job: false when its lease was lost to another replica.
  Result<bool> renew_job(const std::string& id, const std::string& owner, int64_t done, int64_t lease_ms);
  Result<bool> finish_job(const std::string& id, const std::string& owner, const std::string& result,
                          const std::string& content_type, const std::string& filename);
  Result<bool> fail_job(const std::string& id, const std::string& owner, const std::string& error,
                        const std::string& issues);
  Result<bool> release_job(const std::string& id, const std::string& owner);  // back to the queue
  Result<int64_t> pending_jobs(int lane);                                     // queued or running
  Status trim_jobs(size_t keep);  // drops finished jobs past the newest `keep`

 private:
  std::string now_ms() const;  // the database's clock, as SQL
  std::unique_ptr<Database> db_;
};

// Copies the SQLite database `file` to `out` with SQLite's online backup API: a consistent
// snapshot, taken while a server keeps writing. Checks the copy's integrity and writes it
// atomically (a .partial file renamed at the end). Returns the sessions copied.
Result<int64_t> backup_sqlite(const std::filesystem::path& file, const std::filesystem::path& out);

// Copies every row of one database into another whose tables are empty (`mien migrate`), in
// one transaction on the target; returns the rows copied per table.
Result<std::vector<std::pair<std::string, int64_t>>> copy_database(Database& from, Database& to);

}  // namespace mien::storage
