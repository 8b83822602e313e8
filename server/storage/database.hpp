// A thin SQL driver over the two databases Mien stores its state in: SQLite (one server, the
// default) and PostgreSQL through libpq (several replicas). The store (storage/store.hpp) is
// written once on top of it, in the SQL both understand: parameters are $1, $2, …; the few
// spellings that differ are the dialect's (ddl types, the clock, row locks).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"

namespace mien::storage {

// A bound parameter: a whole number, text, bytes or NULL.
struct Param {
  enum class Kind { null, integer, text, blob };
  Kind kind = Kind::null;
  int64_t integer = 0;
  std::string_view bytes;  // text or blob; must outlive the call
  Param() = default;
  Param(int64_t v) : kind(Kind::integer), integer(v) {}
  Param(int v) : kind(Kind::integer), integer(v) {}
  Param(const std::string& s) : kind(Kind::text), bytes(s) {}
  Param(const char* s) : kind(Kind::text), bytes(s) {}
  static Param blob(std::string_view b) {
    Param p;
    p.kind = Kind::blob;
    p.bytes = b;
    return p;
  }
};

// One row of a result: each column as its bytes (text and blobs alike) or a whole number.
class Row {
 public:
  explicit Row(std::vector<std::optional<std::string>> columns) : columns_(std::move(columns)) {}
  const std::string& text(size_t i) const;  // "" for NULL
  int64_t integer(size_t i) const;          // 0 for NULL
  bool null(size_t i) const { return !columns_.at(i).has_value(); }
  std::string take(size_t i) { return columns_.at(i) ? std::move(*columns_[i]) : std::string(); }

 private:
  std::vector<std::optional<std::string>> columns_;
};

struct Rows {
  std::vector<Row> rows;
  int64_t affected = 0;  // rows an INSERT, UPDATE or DELETE changed
};

enum class Dialect { sqlite, postgresql };

// One connection, held by one thread for a unit of work (a transaction, or one statement).
class Connection {
 public:
  virtual ~Connection() = default;
  virtual Result<Rows> query(std::string_view sql, const std::vector<Param>& params) = 0;
  Result<Rows> query(std::string_view sql, std::initializer_list<Param> params = {}) {
    return query(sql, std::vector<Param>(params));
  }
  virtual Status begin() = 0;  // a write transaction (SQLite takes its write lock at once)
  virtual Status commit() = 0;
  virtual void rollback() = 0;
};

// A database: a connection for each unit of work (PostgreSQL: from a pool; SQLite: its one
// connection, locked), and change notices between the processes that share it.
class Database {
 public:
  virtual ~Database() = default;
  virtual Dialect dialect() const = 0;
  // Where it is, for logs and errors (a PostgreSQL URL without its password).
  virtual std::string describe() const = 0;
  // Whether other processes may write it: their changes can then make a cached row stale.
  virtual bool shared() const = 0;

  // A connection for the caller's unit of work, returned when the handle goes.
  class Lease {
   public:
    Lease(Connection* c, std::function<void()> release) : c_(c), release_(std::move(release)) {}
    Lease(Lease&& o) noexcept : c_(o.c_), release_(std::move(o.release_)) { o.release_ = nullptr; }
    Lease(const Lease&) = delete;
    ~Lease() {
      if (release_) release_();
    }
    Connection* operator->() const { return c_; }
    Connection& operator*() const { return *c_; }

   private:
    Connection* c_;
    std::function<void()> release_;
  };
  virtual Result<Lease> connect() = 0;

  // Sends a notice to every process listening on the database (PostgreSQL NOTIFY; SQLite has
  // one process, which hears its own changes directly, so it sends nothing).
  virtual Status notify(const std::string& channel, const std::string& payload) = 0;
  // Calls `heard` with each notice on `channel` from any process, on a thread of its own, until
  // the database closes. Returns at once; reconnects after a lost connection (then calls
  // `heard` with "" so that caches drop what they may have missed).
  virtual void listen(const std::string& channel, std::function<void(const std::string&)> heard) = 0;
  // Stops every listener and waits for their threads: after it, no `heard` is called.
  virtual void stop_listening() = 0;
};

// Opens `where`: a postgresql:// or postgres:// URL (libpq's connection URI), or else the path
// of an SQLite file (created if missing). `pool` bounds PostgreSQL connections.
Result<std::unique_ptr<Database>> open_database(const std::string& where, int pool = 8);
bool is_postgresql_url(std::string_view where);

// Runs `work` in a write transaction, committing when it succeeds and rolling back otherwise.
Status in_transaction(Connection& c, const std::function<Status()>& work);

}  // namespace mien::storage
