#include "storage/store.hpp"

#include <sqlite3.h>

#include "storage/migrations.hpp"

namespace mien::storage {
namespace {

Result<Rows> run(Database& db, std::string_view sql, std::initializer_list<Param> params = {}) {
  auto c = db.connect();
  if (!c.ok()) return c.error();
  return (*c)->query(sql, params);
}

// The rows of a successful result, to move columns out of.
std::vector<Row>& rows_of(Result<Rows>& r) {
  return r.value().rows;
}

// The first row of a result, made into a T by `of`; nullopt when there is none.
template <class T, class Of>
Result<std::optional<T>> first_row(Result<Rows> r, Of of) {
  if (!r.ok()) return r.error();
  if (r->rows.empty()) return std::optional<T>();
  return std::optional<T>(of(rows_of(r)[0]));
}

Status done(const Result<Rows>& r) {
  return r.ok() ? Status::success() : Status(r.error());
}

SessionRow session_of(Row& r) {
  return {r.take(0), r.take(1), r.integer(2), r.take(3), r.integer(4), r.take(5), r.take(6)};
}
constexpr const char* kSessionColumns = "id, token_sha256, revision, state, updated_at, model, gesture";

ModelRow model_of(Row& r) {
  return {r.take(0), r.take(1), r.take(2), r.integer(3), r.take(4), r.take(5), r.integer(6)};
}

JobRow job_of(Row& r) {
  JobRow j;
  j.id = r.take(0);
  j.kind = r.take(1);
  j.lane = int(r.integer(2));
  j.session = r.take(3);
  j.token_sha256 = r.take(4);
  j.state = r.take(5);
  j.done = r.integer(6);
  j.total = r.integer(7);
  j.error = r.take(8);
  j.issues = r.take(9);
  j.content_type = r.take(10);
  j.filename = r.take(11);
  j.result_bytes = r.integer(12);
  j.owner = r.take(13);
  j.attempts = r.integer(14);
  j.created_at = r.integer(15);
  return j;
}
constexpr const char* kJobColumns =
    "id, kind, lane, session, token_sha256, state, done, total, error, issues, content_type, filename, "
    "result_bytes, owner, attempts, created_at";

Status apply_history(Connection& c, const std::string& id, const HistoryEdit& edit) {
  switch (edit.op) {
    case HistoryEdit::Op::push:
      return done(
          c.query("INSERT INTO history (session, stack, position, state) VALUES ($1, $2, "
                  "(SELECT coalesce(max(position), 0) + 1 FROM history WHERE session = $1 AND stack = $2), $3)",
                  {id, edit.stack, edit.state}));
    case HistoryEdit::Op::pop:
      return done(
          c.query("DELETE FROM history WHERE session = $1 AND stack = $2 AND position = "
                  "(SELECT max(position) FROM history WHERE session = $1 AND stack = $2)",
                  {id, edit.stack}));
    case HistoryEdit::Op::clear:
      return done(c.query("DELETE FROM history WHERE session = $1 AND stack = $2", {id, edit.stack}));
  }
  return Status::success();
}

}  // namespace

Result<std::shared_ptr<Store>> Store::open(const std::string& where, int pool) {
  auto db = open_database(where, pool);
  if (!db.ok()) return db.error();
  if (Status s = migrate(**db); !s.ok()) return s.error();
  return std::make_shared<Store>(std::move(db).value());
}

Store::Store(std::unique_ptr<Database> db) : db_(std::move(db)) {}

std::string Store::now_ms() const {
  return db_->dialect() == Dialect::postgresql ? "CAST(extract(epoch FROM clock_timestamp()) * 1000 AS BIGINT)"
                                               : "CAST((julianday('now') - 2440587.5) * 86400000 AS INTEGER)";
}

// Sessions.

Status Store::insert_session(const SessionRow& s) {
  return done(run(*db_,
                  "INSERT INTO sessions (id, token_sha256, revision, state, updated_at, model, gesture) "
                  "VALUES ($1, $2, $3, $4, $5, $6, $7)",
                  {s.id, s.token_sha256, s.revision, s.state, s.updated_at, s.model, s.gesture}));
}

Result<std::optional<SessionRow>> Store::session(const std::string& id) {
  return first_row<SessionRow>(
      run(*db_, std::string("SELECT ") + kSessionColumns + " FROM sessions WHERE id = $1", {id}),
      [](Row& row) { return session_of(row); });
}

Result<std::optional<int64_t>> Store::session_revision(const std::string& id) {
  return first_row<int64_t>(run(*db_, "SELECT revision FROM sessions WHERE id = $1", {id}),
                            [](Row& row) { return row.integer(0); });
}

Result<bool> Store::commit_session(const SessionRow& s, int64_t expected, const std::vector<HistoryEdit>& edits,
                                   size_t keep, const std::pair<std::string, std::string>& notice) {
  auto c = db_->connect();
  if (!c.ok()) return c.error();
  bool won = false;
  Status st = in_transaction(**c, [&]() -> Status {
    // The row first: its lock holds back any other writer of this session until we commit, and
    // the revision condition is checked on the newest row (a writer that won meanwhile changed it).
    auto updated = (*c)->query(
        "UPDATE sessions SET revision = $2, state = $3, updated_at = $4, model = $5, gesture = $6 "
        "WHERE id = $1 AND revision = $7",
        {s.id, s.revision, s.state, s.updated_at, s.model, s.gesture, expected});
    if (!updated.ok()) return updated.error();
    if (updated->affected == 0) return Error{"another writer changed the session first", ErrorCode::lost_race};
    for (const HistoryEdit& edit : edits)
      if (Status e = apply_history(**c, s.id, edit); !e.ok()) return e;
    won = true;
    if (!notice.first.empty() && db_->dialect() == Dialect::postgresql)
      if (Status n = done((*c)->query("SELECT pg_notify($1, $2)", {notice.first, notice.second})); !n.ok()) return n;
    return done(
        (*c)->query("DELETE FROM history WHERE session = $1 AND stack = 0 AND position <= "
                    "(SELECT max(position) FROM history WHERE session = $1 AND stack = 0) - $2",
                    {s.id, int64_t(keep)}));
  });
  if (!st.ok()) {
    if (st.error().code == ErrorCode::lost_race) return false;
    return st.error();
  }
  return won;
}

Result<std::optional<std::string>> Store::history_top(const std::string& id, int stack) {
  return first_row<std::string>(
      run(*db_, "SELECT state FROM history WHERE session = $1 AND stack = $2 ORDER BY position DESC LIMIT 1",
          {id, stack}),
      [](Row& row) { return row.text(0); });
}

Result<std::vector<std::string>> Store::history_states(const std::string& id) {
  auto r = run(*db_, "SELECT state FROM history WHERE session = $1 ORDER BY stack, position", {id});
  if (!r.ok()) return r.error();
  std::vector<std::string> out;
  for (Row& row : rows_of(r)) out.push_back(row.take(0));
  return out;
}

Result<std::vector<SessionRow>> Store::sessions() {
  auto r = run(*db_, std::string("SELECT ") + kSessionColumns + " FROM sessions");
  if (!r.ok()) return r.error();
  std::vector<SessionRow> out;
  for (Row& row : rows_of(r)) out.push_back(session_of(row));
  return out;
}

Result<int64_t> Store::count_sessions() {
  auto r = run(*db_, "SELECT count(*) FROM sessions");
  if (!r.ok()) return r.error();
  return r->rows[0].integer(0);
}

Result<int64_t> Store::count_sessions_on_model(const std::string& model) {
  auto r = run(*db_, "SELECT count(*) FROM sessions WHERE model = $1", {model});
  if (!r.ok()) return r.error();
  return r->rows[0].integer(0);
}

Status Store::remove_session(const std::string& id) {
  auto c = db_->connect();
  if (!c.ok()) return c.error();
  return in_transaction(**c, [&]() -> Status {
    for (const char* sql : {"DELETE FROM history WHERE session = $1", "DELETE FROM recordings WHERE session = $1",
                            "DELETE FROM sessions WHERE id = $1"})
      if (Status s = done((*c)->query(sql, {id})); !s.ok()) return s;
    return Status::success();
  });
}

Result<std::vector<std::string>> Store::expire_sessions_before(int64_t cutoff) {
  auto r = run(*db_, "SELECT id FROM sessions WHERE updated_at < $1", {cutoff});
  if (!r.ok()) return r.error();
  std::vector<std::string> ids;
  for (const Row& row : r->rows) ids.push_back(row.text(0));
  for (const auto& id : ids)
    if (Status st = remove_session(id); !st.ok()) return st.error();
  return ids;
}

// Recordings.

Status Store::put_recording(const std::string& session, const std::string& sha256, const std::string& bytes) {
  return done(run(*db_,
                  "INSERT INTO recordings (session, sha256, bytes) VALUES ($1, $2, $3) "
                  "ON CONFLICT (session, sha256) DO NOTHING",
                  {session, sha256, Param::blob(bytes)}));
}

Result<std::optional<std::string>> Store::recording(const std::string& session, const std::string& sha256) {
  return first_row<std::string>(
      run(*db_, "SELECT bytes FROM recordings WHERE session = $1 AND sha256 = $2", {session, sha256}),
      [](Row& row) { return row.take(0); });
}

Result<std::vector<std::pair<std::string, int64_t>>> Store::recordings(const std::string& session) {
  auto r = run(*db_, "SELECT sha256, length(bytes) FROM recordings WHERE session = $1", {session});
  if (!r.ok()) return r.error();
  std::vector<std::pair<std::string, int64_t>> out;
  for (const Row& row : r->rows) out.emplace_back(row.text(0), row.integer(1));
  return out;
}

Status Store::remove_recording(const std::string& session, const std::string& sha256) {
  return done(run(*db_, "DELETE FROM recordings WHERE session = $1 AND sha256 = $2", {session, sha256}));
}

// Models.

Status Store::insert_model(const ModelRow& m) {
  return done(run(*db_,
                  "INSERT INTO models (id, token_sha256, name, created_at, glb, mapping, revision) "
                  "VALUES ($1, $2, $3, $4, $5, $6, $7)",
                  {m.id, m.token_sha256, m.name, m.created_at, Param::blob(m.glb), m.mapping, m.revision}));
}

Result<std::optional<ModelRow>> Store::model(const std::string& id) {
  return first_row<ModelRow>(
      run(*db_, "SELECT id, token_sha256, name, created_at, glb, mapping, revision FROM models WHERE id = $1", {id}),
      [](Row& row) { return model_of(row); });
}

Result<std::optional<int64_t>> Store::model_revision(const std::string& id) {
  return first_row<int64_t>(run(*db_, "SELECT revision FROM models WHERE id = $1", {id}),
                            [](Row& row) { return row.integer(0); });
}

Result<std::vector<std::pair<std::string, int64_t>>> Store::model_revisions() {
  auto r = run(*db_, "SELECT id, revision FROM models ORDER BY created_at, id");
  if (!r.ok()) return r.error();
  std::vector<std::pair<std::string, int64_t>> out;
  for (const Row& row : r->rows) out.emplace_back(row.text(0), row.integer(1));
  return out;
}

Result<int64_t> Store::count_models() {
  auto r = run(*db_, "SELECT count(*) FROM models");
  if (!r.ok()) return r.error();
  return r->rows[0].integer(0);
}

Result<std::optional<int64_t>> Store::set_model_mapping(const std::string& id, const std::string& mapping) {
  return first_row<int64_t>(
      run(*db_, "UPDATE models SET mapping = $2, revision = revision + 1 WHERE id = $1 RETURNING revision",
          {id, mapping}),
      [](Row& row) { return row.integer(0); });
}

Status Store::remove_model(const std::string& id) {
  return done(run(*db_, "DELETE FROM models WHERE id = $1", {id}));
}

// Jobs.

Status Store::insert_job(const JobRow& j) {
  const std::string sql =
      "INSERT INTO jobs (id, kind, lane, session, token_sha256, state, total, spec, input, created_at) "
      "VALUES ($1, $2, $3, $4, $5, 'queued', $6, $7, $8, " +
      now_ms() + ")";
  return done(run(*db_, sql, {j.id, j.kind, j.lane, j.session, j.token_sha256, j.total, j.spec, Param::blob(j.input)}));
}

Result<std::optional<JobRow>> Store::job(const std::string& id) {
  return first_row<JobRow>(run(*db_, std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = $1", {id}),
                           [](Row& row) { return job_of(row); });
}

Result<std::optional<std::string>> Store::job_result(const std::string& id) {
  return first_row<std::string>(run(*db_, "SELECT result FROM jobs WHERE id = $1 AND state = 'done'", {id}),
                                [](Row& row) { return row.take(0); });
}

Result<std::optional<JobRow>> Store::claim_job(int lane, const std::string& owner, int64_t lease_ms, int max_attempts) {
  const std::string now = now_ms();
  // Jobs whose replica stopped renewing their lease too often are not tried again.
  if (auto given_up =
          run(*db_,
              "UPDATE jobs SET state = 'failed', error = 'the job was stopped ' || CAST(attempts AS TEXT) || "
              "' times, each time with the server running it' WHERE lane = $1 AND state = 'running' AND "
              "lease_until < " +
                  now + " AND attempts >= $2",
              {lane, max_attempts});
      !given_up.ok())
    return given_up.error();
  const std::string lock = db_->dialect() == Dialect::postgresql ? " FOR UPDATE SKIP LOCKED" : "";
  const std::string sql = "UPDATE jobs SET state = 'running', owner = $2, lease_until = " + now +
                          " + $3, attempts = attempts + 1 WHERE id = (SELECT id FROM jobs WHERE lane = $1 AND "
                          "(state = 'queued' OR (state = 'running' AND lease_until < " +
                          now + ")) ORDER BY created_at, id LIMIT 1" + lock + ") RETURNING " + kJobColumns +
                          ", spec, input";
  auto r = run(*db_, sql, {lane, owner, lease_ms});
  if (!r.ok()) return r.error();
  if (r->rows.empty()) return std::optional<JobRow>();
  Row& row = rows_of(r)[0];
  JobRow j = job_of(row);
  j.spec = row.take(16);
  j.input = row.take(17);
  return std::optional<JobRow>(std::move(j));
}

Result<bool> Store::renew_job(const std::string& id, const std::string& owner, int64_t done_steps, int64_t lease_ms) {
  auto r = run(*db_,
               "UPDATE jobs SET done = $3, lease_until = " + now_ms() +
                   " + $4 WHERE id = $1 AND owner = $2 AND state = 'running'",
               {id, owner, done_steps, lease_ms});
  if (!r.ok()) return r.error();
  return r->affected > 0;
}

Result<bool> Store::finish_job(const std::string& id, const std::string& owner, const std::string& result,
                               const std::string& content_type, const std::string& filename) {
  auto r = run(*db_,
               "UPDATE jobs SET state = 'done', done = total, result = $3, result_bytes = $4, content_type = $5, "
               "filename = $6, input = NULL WHERE id = $1 AND owner = $2 AND state = 'running'",
               {id, owner, Param::blob(result), int64_t(result.size()), content_type, filename});
  if (!r.ok()) return r.error();
  return r->affected > 0;
}

Result<bool> Store::fail_job(const std::string& id, const std::string& owner, const std::string& error,
                             const std::string& issues) {
  auto r = run(*db_,
               "UPDATE jobs SET state = 'failed', error = $3, issues = $4, input = NULL "
               "WHERE id = $1 AND owner = $2 AND state = 'running'",
               {id, owner, error, issues});
  if (!r.ok()) return r.error();
  return r->affected > 0;
}

Result<bool> Store::release_job(const std::string& id, const std::string& owner) {
  auto r = run(*db_,
               "UPDATE jobs SET state = 'queued', owner = '', lease_until = 0, done = 0, attempts = attempts - 1 "
               "WHERE id = $1 AND owner = $2 AND state = 'running'",
               {id, owner});
  if (!r.ok()) return r.error();
  return r->affected > 0;
}

Result<int64_t> Store::pending_jobs(int lane) {
  auto r = run(*db_, "SELECT count(*) FROM jobs WHERE lane = $1 AND state IN ('queued', 'running')", {lane});
  if (!r.ok()) return r.error();
  return r->rows[0].integer(0);
}

Status Store::trim_jobs(size_t keep) {
  return done(run(*db_,
                  "DELETE FROM jobs WHERE state IN ('done', 'failed') AND id NOT IN (SELECT id FROM jobs WHERE "
                  "state IN ('done', 'failed') ORDER BY created_at DESC, id DESC LIMIT $1)",
                  {int64_t(keep)}));
}

}  // namespace mien::storage

namespace mien::storage {

Result<int64_t> backup_sqlite(const std::filesystem::path& file, const std::filesystem::path& out) {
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

namespace {

// Each table's columns and what they hold (i: a whole number, t: text, b: bytes), in the order
// the newest schema has them.
struct TableColumns {
  const char* table;
  std::vector<std::pair<const char*, char>> columns;
};
const std::vector<TableColumns>& all_tables() {
  static const std::vector<TableColumns> tables = {
      {"sessions",
       {{"id", 't'},
        {"token_sha256", 't'},
        {"revision", 'i'},
        {"state", 't'},
        {"updated_at", 'i'},
        {"model", 't'},
        {"gesture", 't'}}},
      {"history", {{"session", 't'}, {"stack", 'i'}, {"position", 'i'}, {"state", 't'}}},
      {"recordings", {{"session", 't'}, {"sha256", 't'}, {"bytes", 'b'}}},
      {"models",
       {{"id", 't'},
        {"token_sha256", 't'},
        {"name", 't'},
        {"created_at", 'i'},
        {"glb", 'b'},
        {"mapping", 't'},
        {"revision", 'i'}}},
      {"jobs", {{"id", 't'},           {"kind", 't'},  {"lane", 'i'},         {"session", 't'},  {"token_sha256", 't'},
                {"state", 't'},        {"done", 'i'},  {"total", 'i'},        {"error", 't'},    {"issues", 't'},
                {"spec", 't'},         {"input", 'b'}, {"content_type", 't'}, {"filename", 't'}, {"result", 'b'},
                {"result_bytes", 'i'}, {"owner", 't'}, {"lease_until", 'i'},  {"attempts", 'i'}, {"created_at", 'i'}}},
  };
  return tables;
}

}  // namespace

Result<std::vector<std::pair<std::string, int64_t>>> copy_database(Database& from, Database& to) {
  auto source = from.connect();
  if (!source.ok()) return source.error();
  auto target = to.connect();
  if (!target.ok()) return target.error();
  std::vector<std::pair<std::string, int64_t>> copied;
  Status st = in_transaction(**target, [&]() -> Status {
    for (const TableColumns& t : all_tables()) {
      auto existing = (*target)->query(std::string("SELECT count(*) FROM ") + t.table);
      if (!existing.ok()) return existing.error();
      if (existing->rows[0].integer(0) > 0)
        return Error{to.describe() + " already holds " + t.table + " (" + existing->rows[0].text(0) +
                     " rows): migrate into an empty database"};
      std::string names, placeholders;
      for (size_t i = 0; i < t.columns.size(); ++i) {
        names += (i ? ", " : "") + std::string(t.columns[i].first);
        placeholders += (i ? ", $" : "$") + std::to_string(i + 1);
      }
      auto rows = (*source)->query("SELECT " + names + " FROM " + t.table);
      if (!rows.ok()) return rows.error();
      const std::string insert =
          std::string("INSERT INTO ") + t.table + " (" + names + ") VALUES (" + placeholders + ")";
      for (const Row& row : rows->rows) {
        std::vector<Param> params;
        for (size_t i = 0; i < t.columns.size(); ++i) {
          if (row.null(i))
            params.emplace_back();
          else if (t.columns[i].second == 'i')
            params.emplace_back(row.integer(i));
          else if (t.columns[i].second == 'b')
            params.push_back(Param::blob(row.text(i)));
          else
            params.emplace_back(row.text(i));
        }
        if (auto put = (*target)->query(insert, params); !put.ok())
          return Error{std::string(t.table) + ": " + put.error().message};
      }
      copied.emplace_back(t.table, int64_t(rows->rows.size()));
    }
    return Status::success();
  });
  if (!st.ok()) return st.error();
  return copied;
}

}  // namespace mien::storage
