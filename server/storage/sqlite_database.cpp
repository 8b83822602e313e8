// The SQLite driver: one connection (WAL, synchronous=FULL, so a commit survives a power cut),
// shared by the server's threads one unit of work at a time, with its statements prepared once.
#include <sqlite3.h>

#include <mutex>
#include <unordered_map>

#include "storage/database.hpp"
#include "storage/drivers.hpp"

namespace mien::storage {
namespace {

class SqliteConnection final : public Connection {
 public:
  explicit SqliteConnection(sqlite3* db) : db_(db) {}
  ~SqliteConnection() override {
    for (auto& [sql, statement] : statements_) sqlite3_finalize(statement);
    sqlite3_close(db_);
  }

  using Connection::query;
  Result<Rows> query(std::string_view sql, const std::vector<Param>& params) override {
    sqlite3_stmt* s = prepared(sql);
    if (!s) return failure();
    struct Reset {
      sqlite3_stmt* s;
      ~Reset() {
        sqlite3_reset(s);
        sqlite3_clear_bindings(s);
      }
    } reset{s};
    int i = 0;
    for (const Param& p : params) {
      const std::string name = "$" + std::to_string(++i);
      const int at = sqlite3_bind_parameter_index(s, name.c_str());
      if (at == 0) continue;  // a parameter the statement does not use
      switch (p.kind) {
        case Param::Kind::null:
          sqlite3_bind_null(s, at);
          break;
        case Param::Kind::integer:
          sqlite3_bind_int64(s, at, p.integer);
          break;
        case Param::Kind::text:
          sqlite3_bind_text64(s, at, p.bytes.data(), p.bytes.size(), SQLITE_STATIC, SQLITE_UTF8);
          break;
        case Param::Kind::blob:
          sqlite3_bind_blob64(s, at, p.bytes.data(), p.bytes.size(), SQLITE_STATIC);
          break;
      }
    }
    Rows out;
    int rc;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
      std::vector<std::optional<std::string>> columns(static_cast<size_t>(sqlite3_column_count(s)));
      for (int c = 0; c < int(columns.size()); ++c) {
        switch (sqlite3_column_type(s, c)) {
          case SQLITE_NULL:
            break;
          case SQLITE_INTEGER:
            columns[size_t(c)] = std::to_string(sqlite3_column_int64(s, c));
            break;
          default: {
            const auto* p = static_cast<const char*>(sqlite3_column_blob(s, c));
            columns[size_t(c)] = std::string(p ? p : "", size_t(sqlite3_column_bytes(s, c)));
          }
        }
      }
      out.rows.emplace_back(std::move(columns));
    }
    if (rc != SQLITE_DONE) return failure();
    out.affected = sqlite3_changes64(db_);
    return out;
  }

  Status begin() override { return exec("BEGIN IMMEDIATE"); }
  Status commit() override { return exec("COMMIT"); }
  void rollback() override { (void)exec("ROLLBACK"); }

  Status exec(const char* sql) {
    char* message = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
      std::string text = message ? message : sqlite3_errmsg(db_);
      sqlite3_free(message);
      return Error{"storage: " + text};
    }
    return Status::success();
  }

 private:
  sqlite3_stmt* prepared(std::string_view sql) {
    auto found = statements_.find(std::string(sql));
    if (found != statements_.end()) return found->second;
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v3(db_, sql.data(), int(sql.size()), SQLITE_PREPARE_PERSISTENT, &s, nullptr) != SQLITE_OK)
      return nullptr;
    statements_.emplace(std::string(sql), s);
    return s;
  }
  Error failure() const { return Error{std::string("storage: ") + sqlite3_errmsg(db_)}; }

  sqlite3* db_;
  std::unordered_map<std::string, sqlite3_stmt*> statements_;
};

class SqliteDatabase final : public Database {
 public:
  SqliteDatabase(std::filesystem::path file, std::unique_ptr<SqliteConnection> c)
      : file_(std::move(file)), connection_(std::move(c)) {}
  Dialect dialect() const override { return Dialect::sqlite; }
  std::string describe() const override { return file_.string(); }
  bool shared() const override { return false; }
  Result<Lease> connect() override {
    mutex_.lock();
    return Lease(connection_.get(), [this] { mutex_.unlock(); });
  }
  Status notify(const std::string&, const std::string&) override { return Status::success(); }
  void listen(const std::string&, std::function<void(const std::string&)>) override {}
  void stop_listening() override {}

 private:
  std::filesystem::path file_;
  std::unique_ptr<SqliteConnection> connection_;
  std::recursive_mutex mutex_;  // a unit of work may call helpers that connect again
};

}  // namespace

Result<std::unique_ptr<Database>> open_sqlite(const std::filesystem::path& file) {
  std::error_code ec;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) return Error{"cannot create the data directory " + file.parent_path().string() + ": " + ec.message()};
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr) !=
      SQLITE_OK) {
    std::string message = "cannot open " + file.string() + ": " + sqlite3_errmsg(db);
    sqlite3_close(db);
    return Error{message};
  }
  sqlite3_busy_timeout(db, 5000);
  auto connection = std::make_unique<SqliteConnection>(db);
  for (const char* sql : {"PRAGMA journal_mode=WAL", "PRAGMA synchronous=FULL"})
    if (Status s = connection->exec(sql); !s.ok()) return s.error();
  return std::unique_ptr<Database>(new SqliteDatabase(file, std::move(connection)));
}

}  // namespace mien::storage
