#include "storage/migrations.hpp"

#include <string>
#include <vector>

namespace mien::storage {
namespace {

// One statement, written once: {int} and {blob} are each dialect's 64-bit integer and byte
// string; a statement whose spelling differs more has both.
struct Statement {
  const char* sql;
  const char* postgresql = nullptr;  // when it differs from `sql` by more than the types
};
struct Migration {
  int version;
  const char* what;
  std::vector<Statement> statements;
};

const std::vector<Migration>& migrations() {
  static const std::vector<Migration> all = {
      {1,
       "sessions, their undo history, recordings, uploaded models",
       {
           // IF NOT EXISTS: databases written before there was a version table already have these.
           {"CREATE TABLE IF NOT EXISTS sessions (id TEXT PRIMARY KEY, token_sha256 TEXT NOT NULL, "
            "revision {int} NOT NULL, state TEXT NOT NULL, updated_at {int} NOT NULL)"},
           // Undo (stack 0) and redo (stack 1): a restart or an upgrade keeps them.
           {"CREATE TABLE IF NOT EXISTS history (session TEXT NOT NULL, stack {int} NOT NULL, "
            "position {int} NOT NULL, state TEXT NOT NULL, PRIMARY KEY (session, stack, position))"},
           // The sound files of a session's recorded clips, by SHA-256, as uploaded.
           {"CREATE TABLE IF NOT EXISTS recordings (session TEXT NOT NULL, sha256 TEXT NOT NULL, "
            "bytes {blob} NOT NULL, PRIMARY KEY (session, sha256))"},
           // Uploaded models (avatars): the file as uploaded and the rig's edited mapping.
           {"CREATE TABLE IF NOT EXISTS models (id TEXT PRIMARY KEY, token_sha256 TEXT NOT NULL, "
            "name TEXT NOT NULL, created_at {int} NOT NULL, glb {blob} NOT NULL, mapping TEXT NOT NULL)"},
       }},
      {2,
       "replicas: what a session animates and its open gesture, model revisions, the job queue",
       {
           {"ALTER TABLE sessions ADD COLUMN model TEXT NOT NULL DEFAULT ''"},
           // The gesture of the newest undo step while it may still grow (a slider's drag), so that
           // a drag whose requests reach different replicas is still one step.
           {"ALTER TABLE sessions ADD COLUMN gesture TEXT NOT NULL DEFAULT ''"},
           // (A state that is not JSON is left for the server to report, by its session, as it loads.)
           {"UPDATE sessions SET model = coalesce(nullif(json_extract(state, '$.model'), 'default'), '') "
            "WHERE json_valid(state)",
            "UPDATE sessions SET model = coalesce(nullif(state::json->>'model', 'default'), '')"},
           {"CREATE INDEX sessions_by_age ON sessions (updated_at)"},
           {"ALTER TABLE models ADD COLUMN revision {int} NOT NULL DEFAULT 1"},
           // Background jobs: any replica may take a waiting one, and one whose replica stopped
           // renewing its lease (lease_until, the database's clock in ms) is taken up again.
           {"CREATE TABLE jobs (id TEXT PRIMARY KEY, kind TEXT NOT NULL, lane {int} NOT NULL, "
            "session TEXT NOT NULL, token_sha256 TEXT NOT NULL, state TEXT NOT NULL, "
            "done {int} NOT NULL DEFAULT 0, total {int} NOT NULL, error TEXT NOT NULL DEFAULT '', "
            "issues TEXT NOT NULL DEFAULT '', spec TEXT NOT NULL, input {blob}, "
            "content_type TEXT NOT NULL DEFAULT '', filename TEXT NOT NULL DEFAULT '', result {blob}, "
            "result_bytes {int} NOT NULL DEFAULT 0, owner TEXT NOT NULL DEFAULT '', "
            "lease_until {int} NOT NULL DEFAULT 0, attempts {int} NOT NULL DEFAULT 0, created_at {int} NOT NULL)"},
           {"CREATE INDEX jobs_waiting ON jobs (lane, state, created_at)"},
       }},
  };
  return all;
}

std::string spelled(const Statement& s, Dialect d) {
  std::string sql = d == Dialect::postgresql && s.postgresql ? s.postgresql : s.sql;
  const auto replace = [&](const std::string& token, const char* with) {
    for (size_t at; (at = sql.find(token)) != std::string::npos;) sql.replace(at, token.size(), with);
  };
  replace("{int}", d == Dialect::postgresql ? "BIGINT" : "INTEGER");
  replace("{blob}", d == Dialect::postgresql ? "BYTEA" : "BLOB");
  return sql;
}

}  // namespace

int latest_schema_version() {
  return migrations().back().version;
}

Result<int> schema_version(Connection& c) {
  auto has = c.query("SELECT max(version) FROM schema_version");
  if (!has.ok()) return 0;  // no version table yet
  return has->rows.empty() ? 0 : int(has->rows[0].integer(0));
}

Status migrate(Database& db) {
  auto lease = db.connect();
  if (!lease.ok()) return lease.error();
  Connection& c = **lease;
  const Dialect d = db.dialect();
  const char* version_table =
      "CREATE TABLE IF NOT EXISTS schema_version (version INTEGER PRIMARY KEY, applied_at TEXT NOT NULL)";
  return in_transaction(c, [&]() -> Status {
    // One transaction for all of it: replicas starting together queue on the lock, and the
    // ones after the first find nothing left to do. (SQLite's BEGIN IMMEDIATE is its lock.)
    if (d == Dialect::postgresql)
      if (auto locked = c.query("SELECT pg_advisory_xact_lock(7250419)"); !locked.ok()) return locked.error();
    if (auto made = c.query(version_table); !made.ok()) return made.error();
    auto at = c.query("SELECT coalesce(max(version), 0) FROM schema_version");
    if (!at.ok()) return at.error();
    const int current = int(at->rows[0].integer(0));
    if (current > latest_schema_version())
      return Error{"the database " + db.describe() + " is at schema version " + std::to_string(current) +
                   ", newer than this server's " + std::to_string(latest_schema_version()) +
                   ": upgrade the server rather than writing it with an older one"};
    for (const Migration& m : migrations()) {
      if (m.version <= current) continue;
      for (const Statement& s : m.statements)
        if (auto done = c.query(spelled(s, d)); !done.ok())
          return Error{"migration " + std::to_string(m.version) + " (" + m.what + "): " + done.error().message};
      const char* record = d == Dialect::postgresql
                               ? "INSERT INTO schema_version (version, applied_at) VALUES ($1, now()::text)"
                               : "INSERT INTO schema_version (version, applied_at) VALUES ($1, datetime('now'))";
      if (auto done = c.query(record, {m.version}); !done.ok()) return done.error();
    }
    return Status::success();
  });
}

}  // namespace mien::storage
