#include "sessions/session_store.hpp"

#include <sqlite3.h>

namespace mien::sessions {
namespace {

// RAII for prepared statements.
struct Statement {
  sqlite3_stmt* handle = nullptr;
  Statement(sqlite3* db, const char* sql) { sqlite3_prepare_v2(db, sql, -1, &handle, nullptr); }
  ~Statement() { sqlite3_finalize(handle); }
  void text(int i, const std::string& s) { sqlite3_bind_text(handle, i, s.data(), int(s.size()), SQLITE_TRANSIENT); }
  void integer(int i, int64_t v) { sqlite3_bind_int64(handle, i, v); }
  void blob(int i, const std::string& b) { sqlite3_bind_blob64(handle, i, b.data(), b.size(), SQLITE_STATIC); }
};

std::string column_text(sqlite3_stmt* s, int i) {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s, i));
  return p ? std::string(p, size_t(sqlite3_column_bytes(s, i))) : std::string();
}

}  // namespace

Result<std::unique_ptr<SessionStore>> SessionStore::open(const std::filesystem::path& directory) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec) return Error{"cannot create the data directory " + directory.string() + ": " + ec.message()};
  std::unique_ptr<SessionStore> store(new SessionStore());
  store->file_ = directory / "mien.sqlite3";
  if (sqlite3_open_v2(store->file_.c_str(), &store->db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr) != SQLITE_OK)
    return Error{"cannot open " + store->file_.string() + ": " + sqlite3_errmsg(store->db_)};
  sqlite3_busy_timeout(store->db_, 5000);
  for (const char* sql : {"PRAGMA journal_mode=WAL", "PRAGMA synchronous=FULL",
                          "CREATE TABLE IF NOT EXISTS sessions (id TEXT PRIMARY KEY, token_sha256 TEXT NOT NULL, "
                          "revision INTEGER NOT NULL, state TEXT NOT NULL, updated_at INTEGER NOT NULL)",
                          // Undo (stack 0) and redo (stack 1): a restart or an upgrade keeps them.
                          "CREATE TABLE IF NOT EXISTS history (session TEXT NOT NULL, stack INTEGER NOT NULL, "
                          "position INTEGER NOT NULL, state TEXT NOT NULL, PRIMARY KEY (session, stack, position))",
                          // The sound files of a session's recorded clips, by SHA-256, as uploaded.
                          "CREATE TABLE IF NOT EXISTS recordings (session TEXT NOT NULL, sha256 TEXT NOT NULL, "
                          "bytes BLOB NOT NULL, PRIMARY KEY (session, sha256))",
                          // Uploaded models (avatars): the file as uploaded and the rig's edited mapping.
                          "CREATE TABLE IF NOT EXISTS models (id TEXT PRIMARY KEY, token_sha256 TEXT NOT NULL, "
                          "name TEXT NOT NULL, created_at INTEGER NOT NULL, glb BLOB NOT NULL, mapping TEXT NOT NULL)"})
    if (Status s = store->exec(sql); !s.ok()) return s.error();
  return store;
}

SessionStore::~SessionStore() {
  if (db_) sqlite3_close(db_);
}

Status SessionStore::exec(const char* sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
    std::string text = message ? message : "unknown error";
    sqlite3_free(message);
    return Error{"storage: " + text};
  }
  return Status::success();
}

namespace {

Status write_session(sqlite3* db, const StoredSession& session) {
  Statement s(db,
              "INSERT INTO sessions (id, token_sha256, revision, state, updated_at) VALUES (?1, ?2, ?3, ?4, ?5) "
              "ON CONFLICT(id) DO UPDATE SET revision = ?3, state = ?4, updated_at = ?5");
  s.text(1, session.id);
  s.text(2, session.token_sha256);
  s.integer(3, session.revision);
  s.text(4, session.state);
  s.integer(5, session.updated_at);
  if (sqlite3_step(s.handle) != SQLITE_DONE) return Error{std::string("storage: ") + sqlite3_errmsg(db)};
  return Status::success();
}

Status run(sqlite3* db, Statement& s) {
  if (sqlite3_step(s.handle) != SQLITE_DONE) return Error{std::string("storage: ") + sqlite3_errmsg(db)};
  return Status::success();
}

Status write_history(sqlite3* db, const std::string& id, const HistoryEdit& edit) {
  switch (edit.op) {
    case HistoryEdit::Op::push: {
      Statement s(db,
                  "INSERT INTO history (session, stack, position, state) VALUES (?1, ?2, "
                  "(SELECT coalesce(max(position), 0) + 1 FROM history WHERE session = ?1 AND stack = ?2), ?3)");
      s.text(1, id);
      s.integer(2, edit.stack);
      s.text(3, edit.state);
      return run(db, s);
    }
    case HistoryEdit::Op::pop: {
      Statement s(db,
                  "DELETE FROM history WHERE session = ?1 AND stack = ?2 AND position = "
                  "(SELECT max(position) FROM history WHERE session = ?1 AND stack = ?2)");
      s.text(1, id);
      s.integer(2, edit.stack);
      return run(db, s);
    }
    case HistoryEdit::Op::clear: {
      Statement s(db, "DELETE FROM history WHERE session = ?1 AND stack = ?2");
      s.text(1, id);
      s.integer(2, edit.stack);
      return run(db, s);
    }
  }
  return Status::success();
}

}  // namespace

Status SessionStore::put(const StoredSession& session) {
  std::lock_guard lock(mutex_);
  return write_session(db_, session);
}

Status SessionStore::commit(const StoredSession& session, const std::vector<HistoryEdit>& edits, size_t keep) {
  std::lock_guard lock(mutex_);
  if (Status s = exec("BEGIN IMMEDIATE"); !s.ok()) return s;
  auto body = [&]() -> Status {
    if (Status s = write_session(db_, session); !s.ok()) return s;
    for (const HistoryEdit& edit : edits)
      if (Status s = write_history(db_, session.id, edit); !s.ok()) return s;
    Statement trim(db_,
                   "DELETE FROM history WHERE session = ?1 AND stack = 0 AND position <= "
                   "(SELECT max(position) FROM history WHERE session = ?1 AND stack = 0) - ?2");
    trim.text(1, session.id);
    trim.integer(2, int64_t(keep));
    return run(db_, trim);
  };
  if (Status s = body(); !s.ok()) {
    (void)exec("ROLLBACK");  // the first error is the one to report
    return s;
  }
  return exec("COMMIT");
}

Result<std::vector<StoredHistoryEntry>> SessionStore::load_history() {
  std::lock_guard lock(mutex_);
  Statement s(db_, "SELECT session, stack, state FROM history ORDER BY session, stack, position");
  std::vector<StoredHistoryEntry> out;
  int rc;
  while ((rc = sqlite3_step(s.handle)) == SQLITE_ROW)
    out.push_back({column_text(s.handle, 0), int(sqlite3_column_int64(s.handle, 1)), column_text(s.handle, 2)});
  if (rc != SQLITE_DONE) return Error{std::string("storage: ") + sqlite3_errmsg(db_)};
  return out;
}

Status SessionStore::remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  // History and recordings first: a crash in between leaves a session without them, never the reverse.
  for (const char* sql : {"DELETE FROM history WHERE session = ?1", "DELETE FROM recordings WHERE session = ?1"}) {
    Statement dependent(db_, sql);
    dependent.text(1, id);
    if (Status st = run(db_, dependent); !st.ok()) return st;
  }
  Statement s(db_, "DELETE FROM sessions WHERE id = ?1");
  s.text(1, id);
  return run(db_, s);
}

Status SessionStore::put_recording(const std::string& session, const std::string& sha256, const std::string& bytes) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "INSERT OR IGNORE INTO recordings (session, sha256, bytes) VALUES (?1, ?2, ?3)");
  s.text(1, session);
  s.text(2, sha256);
  s.blob(3, bytes);
  return run(db_, s);
}

Result<std::optional<std::string>> SessionStore::recording(const std::string& session, const std::string& sha256) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "SELECT bytes FROM recordings WHERE session = ?1 AND sha256 = ?2");
  s.text(1, session);
  s.text(2, sha256);
  const int rc = sqlite3_step(s.handle);
  if (rc == SQLITE_DONE) return std::optional<std::string>();
  if (rc != SQLITE_ROW) return Error{std::string("storage: ") + sqlite3_errmsg(db_)};
  const auto* p = static_cast<const char*>(sqlite3_column_blob(s.handle, 0));
  return std::optional<std::string>(std::string(p ? p : "", size_t(sqlite3_column_bytes(s.handle, 0))));
}

Result<std::vector<std::pair<std::string, int64_t>>> SessionStore::recordings(const std::string& session) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "SELECT sha256, length(bytes) FROM recordings WHERE session = ?1");
  s.text(1, session);
  std::vector<std::pair<std::string, int64_t>> out;
  int rc;
  while ((rc = sqlite3_step(s.handle)) == SQLITE_ROW)
    out.emplace_back(column_text(s.handle, 0), sqlite3_column_int64(s.handle, 1));
  if (rc != SQLITE_DONE) return Error{std::string("storage: ") + sqlite3_errmsg(db_)};
  return out;
}

Status SessionStore::remove_recording(const std::string& session, const std::string& sha256) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "DELETE FROM recordings WHERE session = ?1 AND sha256 = ?2");
  s.text(1, session);
  s.text(2, sha256);
  return run(db_, s);
}

Status SessionStore::put_model(const StoredModel& model) {
  std::lock_guard lock(mutex_);
  Statement s(db_,
              "INSERT OR REPLACE INTO models (id, token_sha256, name, created_at, glb, mapping) "
              "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
  s.text(1, model.id);
  s.text(2, model.token_sha256);
  s.text(3, model.name);
  s.integer(4, model.created_at);
  s.blob(5, model.glb);
  s.text(6, model.mapping);
  return run(db_, s);
}

Status SessionStore::set_model_mapping(const std::string& id, const std::string& mapping) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE models SET mapping = ?2 WHERE id = ?1");
  s.text(1, id);
  s.text(2, mapping);
  return run(db_, s);
}

Result<std::vector<StoredModel>> SessionStore::load_models() {
  std::lock_guard lock(mutex_);
  Statement s(db_, "SELECT id, token_sha256, name, created_at, glb, mapping FROM models ORDER BY created_at, id");
  std::vector<StoredModel> out;
  int rc;
  while ((rc = sqlite3_step(s.handle)) == SQLITE_ROW) {
    const auto* glb = static_cast<const char*>(sqlite3_column_blob(s.handle, 4));
    out.push_back({column_text(s.handle, 0), column_text(s.handle, 1), column_text(s.handle, 2),
                   sqlite3_column_int64(s.handle, 3),
                   std::string(glb ? glb : "", size_t(sqlite3_column_bytes(s.handle, 4))), column_text(s.handle, 5)});
  }
  if (rc != SQLITE_DONE) return Error{std::string("storage: ") + sqlite3_errmsg(db_)};
  return out;
}

Status SessionStore::remove_model(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "DELETE FROM models WHERE id = ?1");
  s.text(1, id);
  return run(db_, s);
}

Result<std::vector<StoredSession>> SessionStore::load_all() {
  std::lock_guard lock(mutex_);
  Statement s(db_, "SELECT id, token_sha256, revision, state, updated_at FROM sessions");
  std::vector<StoredSession> out;
  int rc;
  while ((rc = sqlite3_step(s.handle)) == SQLITE_ROW)
    out.push_back({column_text(s.handle, 0), column_text(s.handle, 1), sqlite3_column_int64(s.handle, 2),
                   column_text(s.handle, 3), sqlite3_column_int64(s.handle, 4)});
  if (rc != SQLITE_DONE) return Error{std::string("storage: ") + sqlite3_errmsg(db_)};
  return out;
}

Result<std::vector<std::string>> SessionStore::expire_before(int64_t cutoff) {
  std::vector<std::string> ids;
  {
    std::lock_guard lock(mutex_);
    Statement s(db_, "SELECT id FROM sessions WHERE updated_at < ?1");
    s.integer(1, cutoff);
    while (sqlite3_step(s.handle) == SQLITE_ROW) ids.push_back(column_text(s.handle, 0));
  }
  for (const auto& id : ids)
    if (Status st = remove(id); !st.ok()) return st.error();
  return ids;
}

Result<int64_t> backup_database(const std::filesystem::path& directory, const std::filesystem::path& out) {
  const std::filesystem::path file = directory / "mien.sqlite3";
  if (!std::filesystem::exists(file)) return Error{"no database at " + file.string()};
  // Both handles close on every path out of here.
  struct Handle {
    sqlite3* db = nullptr;
    ~Handle() { sqlite3_close(db); }
  } source, target;
  if (sqlite3_open_v2(file.c_str(), &source.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
    return Error{"cannot open " + file.string() + ": " + sqlite3_errmsg(source.db)};
  sqlite3_busy_timeout(source.db, 5000);
  const std::filesystem::path partial = out.string() + ".partial";
  std::error_code ec;
  std::filesystem::remove(partial, ec);
  if (sqlite3_open_v2(partial.c_str(), &target.db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK)
    return Error{"cannot create " + partial.string() + ": " + sqlite3_errmsg(target.db)};
  sqlite3_backup* backup = sqlite3_backup_init(target.db, "main", source.db, "main");
  if (!backup) return Error{std::string("cannot start the backup: ") + sqlite3_errmsg(target.db)};
  int rc = SQLITE_OK;
  // All pages in one step: a snapshot of one moment; busy or locked means a writer is mid-commit.
  while ((rc = sqlite3_backup_step(backup, -1)) == SQLITE_BUSY || rc == SQLITE_LOCKED) sqlite3_sleep(20);
  sqlite3_backup_finish(backup);
  if (rc != SQLITE_DONE) {
    std::filesystem::remove(partial, ec);
    return Error{std::string("the backup failed: ") + sqlite3_errstr(rc)};
  }
  // The copy must be whole before it replaces anything.
  sqlite3_stmt* stmt = nullptr;
  std::string integrity;
  int64_t sessions = -1;
  if (sqlite3_prepare_v2(target.db, "PRAGMA integrity_check", -1, &stmt, nullptr) == SQLITE_OK &&
      sqlite3_step(stmt) == SQLITE_ROW)
    integrity = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
  sqlite3_finalize(stmt);
  if (sqlite3_prepare_v2(target.db, "SELECT count(*) FROM sessions", -1, &stmt, nullptr) == SQLITE_OK &&
      sqlite3_step(stmt) == SQLITE_ROW)
    sessions = sqlite3_column_int64(stmt, 0);
  sqlite3_finalize(stmt);
  sqlite3_close(target.db);
  target.db = nullptr;
  if (integrity != "ok" || sessions < 0) {
    std::filesystem::remove(partial, ec);
    return Error{"the copy failed its integrity check (" + integrity + ")"};
  }
  std::filesystem::rename(partial, out, ec);
  if (ec) return Error{"cannot write " + out.string() + ": " + ec.message()};
  return sessions;
}

}  // namespace mien::sessions
