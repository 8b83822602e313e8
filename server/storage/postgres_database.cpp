// The PostgreSQL driver (libpq): a pool of connections, each unit of work on one of them, with
// every value sent and received in binary (bytea as it is, no escaping); and LISTEN on a
// connection of its own for the notices other replicas send.
#include <endian.h>
#include <poll.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#include <libpq-fe.h>

#include "base/shared_library.hpp"
#include "storage/database.hpp"
#include "storage/drivers.hpp"

namespace mien::storage {
namespace {

// libpq is opened when a server first connects to PostgreSQL (base/shared_library.hpp): with
// Kerberos, LDAP and GnuTLS it was a sixth of every start of `mien` while it was linked.
#define MIEN_LIBPQ_FUNCTIONS(X) \
  X(PQclear)                    \
  X(PQcmdTuples)                \
  X(PQconnectdb)                \
  X(PQconsumeInput)             \
  X(PQerrorMessage)             \
  X(PQexec)                     \
  X(PQexecParams)               \
  X(PQfinish)                   \
  X(PQfreemem)                  \
  X(PQftype)                    \
  X(PQgetisnull)                \
  X(PQgetlength)                \
  X(PQgetvalue)                 \
  X(PQnfields)                  \
  X(PQnotifies)                 \
  X(PQntuples)                  \
  X(PQreset)                    \
  X(PQresultErrorMessage)       \
  X(PQresultStatus)             \
  X(PQsocket)                   \
  X(PQstatus)
MIEN_LIBRARY_TABLE(LibpqApi, MIEN_LIBPQ_FUNCTIONS);

const Result<const LibpqApi*>& libpq() {
  return base::load_library<LibpqApi>("libpq.so.5", "PostgreSQL");
}
// (Only once open_postgresql found the library.)
const LibpqApi& pq() {
  return **libpq();
}

// Type OIDs (pg_type.dat) of the parameters we send and the whole numbers we read.
constexpr Oid kInt8 = 20, kInt4 = 23, kInt2 = 21, kText = 25, kBytea = 17, kBool = 16;

std::string connection_error(PGconn* c) {
  std::string m = c ? pq().PQerrorMessage(c) : "out of memory";
  while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
  return m;
}

class PgConnection final : public Connection {
 public:
  explicit PgConnection(PGconn* c) : c_(c) {}
  ~PgConnection() override { pq().PQfinish(c_); }
  PGconn* handle() const { return c_; }
  bool broken() const { return pq().PQstatus(c_) != CONNECTION_OK; }

  using Connection::query;
  Result<Rows> query(std::string_view sql, const std::vector<Param>& params) override {
    std::vector<Oid> types;
    std::vector<const char*> values;
    std::vector<int> lengths, formats;
    std::vector<uint64_t> integers(params.size());
    size_t i = 0;
    for (const Param& p : params) {
      formats.push_back(1);
      switch (p.kind) {
        case Param::Kind::null:
          types.push_back(0);
          values.push_back(nullptr);
          lengths.push_back(0);
          break;
        case Param::Kind::integer:
          integers[i] = htobe64(uint64_t(p.integer));
          types.push_back(kInt8);
          values.push_back(reinterpret_cast<const char*>(&integers[i]));
          lengths.push_back(8);
          break;
        case Param::Kind::text:
        case Param::Kind::blob:
          types.push_back(p.kind == Param::Kind::text ? kText : kBytea);
          values.push_back(p.bytes.data() ? p.bytes.data() : "");
          lengths.push_back(int(p.bytes.size()));
          break;
      }
      ++i;
    }
    const std::string text(sql);
    PGresult* r = pq().PQexecParams(c_, text.c_str(), int(values.size()), types.data(), values.data(), lengths.data(),
                                    formats.data(), 1);
    struct Clear {
      PGresult* r;
      ~Clear() { pq().PQclear(r); }
    } clear{r};
    const ExecStatusType status = pq().PQresultStatus(r);
    if (status != PGRES_TUPLES_OK && status != PGRES_COMMAND_OK)
      return Error{"storage: " + std::string(r ? pq().PQresultErrorMessage(r) : connection_error(c_))};
    Rows out;
    const int columns = pq().PQnfields(r);
    for (int row = 0; row < pq().PQntuples(r); ++row) {
      std::vector<std::optional<std::string>> values_out(static_cast<size_t>(columns));
      for (int c = 0; c < columns; ++c) {
        if (pq().PQgetisnull(r, row, c)) continue;
        const char* v = pq().PQgetvalue(r, row, c);
        const int n = pq().PQgetlength(r, row, c);
        uint64_t be = 0;
        switch (pq().PQftype(r, c)) {
          case kInt8:
            std::memcpy(&be, v, 8);
            values_out[size_t(c)] = std::to_string(int64_t(be64toh(be)));
            break;
          case kInt4: {
            uint32_t w;
            std::memcpy(&w, v, 4);
            values_out[size_t(c)] = std::to_string(int32_t(be32toh(w)));
            break;
          }
          case kInt2: {
            uint16_t w;
            std::memcpy(&w, v, 2);
            values_out[size_t(c)] = std::to_string(int16_t(be16toh(w)));
            break;
          }
          case kBool:
            values_out[size_t(c)] = v[0] ? "1" : "0";
            break;
          default:
            values_out[size_t(c)] = std::string(v, size_t(n));
        }
      }
      out.rows.emplace_back(std::move(values_out));
    }
    const char* affected = pq().PQcmdTuples(r);
    out.affected = affected && *affected ? std::atoll(affected) : 0;
    return out;
  }

  Status begin() override { return simple("BEGIN"); }
  Status commit() override { return simple("COMMIT"); }
  void rollback() override { (void)simple("ROLLBACK"); }

  Status simple(const char* sql) {
    PGresult* r = pq().PQexec(c_, sql);
    const bool ok = pq().PQresultStatus(r) == PGRES_COMMAND_OK;
    std::string message = ok ? "" : (r ? pq().PQresultErrorMessage(r) : connection_error(c_));
    pq().PQclear(r);
    if (!ok) return Error{"storage: " + message};
    return Status::success();
  }

 private:
  PGconn* c_;
};

Result<std::unique_ptr<PgConnection>> connect_to(const std::string& url) {
  PGconn* c = pq().PQconnectdb(url.c_str());
  if (pq().PQstatus(c) != CONNECTION_OK) {
    std::string message = connection_error(c);
    pq().PQfinish(c);
    return Error{"cannot connect to PostgreSQL: " + message};
  }
  auto connection = std::make_unique<PgConnection>(c);
  // Mien's notices are short and its rows are read whole: no need for anything but the defaults,
  // except that a statement never waits forever on a lock a dead replica's transaction held.
  if (Status s = connection->simple("SET lock_timeout = '10s'"); !s.ok()) return s.error();
  return connection;
}

class PgDatabase final : public Database {
 public:
  PgDatabase(std::string url, int pool) : url_(std::move(url)), pool_(pool) {}
  ~PgDatabase() override { stop_listening(); }
  Dialect dialect() const override { return Dialect::postgresql; }
  std::string describe() const override { return redacted(url_); }
  bool shared() const override { return true; }

  Result<Lease> connect() override {
    std::unique_ptr<PgConnection> c;
    {
      std::unique_lock lock(mutex_);
      available_.wait(lock, [&] { return !idle_.empty() || open_ < pool_; });
      if (!idle_.empty()) {
        c = std::move(idle_.back());
        idle_.pop_back();
      } else {
        ++open_;
      }
    }
    if (c && c->broken()) {
      pq().PQreset(c->handle());  // the server restarted, or the network dropped the connection
      if (c->broken()) c.reset();
    }
    if (!c) {
      auto made = connect_to(url_);
      if (!made.ok()) {
        std::lock_guard lock(mutex_);
        --open_;
        available_.notify_one();
        return made.error();
      }
      c = std::move(made).value();
    }
    PgConnection* raw = c.release();
    return Lease(raw, [this, raw] {
      std::lock_guard lock(mutex_);
      idle_.emplace_back(raw);
      available_.notify_one();
    });
  }

  Status notify(const std::string& channel, const std::string& payload) override {
    auto c = connect();
    if (!c.ok()) return c.error();
    auto r = (*c)->query("SELECT pg_notify($1, $2)", {channel, payload});
    return r.ok() ? Status::success() : Status(r.error());
  }

  void listen(const std::string& channel, std::function<void(const std::string&)> heard) override {
    listeners_.emplace_back([this, channel, heard = std::move(heard)] { listen_loop(channel, heard); });
  }

  void stop_listening() override {
    stopping_ = true;
    for (std::thread& t : listeners_)
      if (t.joinable()) t.join();
    listeners_.clear();
  }

 private:
  void listen_loop(const std::string& channel, const std::function<void(const std::string&)>& heard) {
    bool first = true;
    while (!stopping_) {
      auto made = connect_to(url_);
      if (!made.ok() || !(*made)->simple(("LISTEN \"" + channel + "\"").c_str()).ok()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
        continue;
      }
      if (!first) heard("");  // notices may have been missed while the connection was down
      first = false;
      PGconn* c = (*made)->handle();
      while (!stopping_ && pq().PQstatus(c) == CONNECTION_OK) {
        pollfd fd{pq().PQsocket(c), POLLIN, 0};
        if (::poll(&fd, 1, 100) < 0) break;
        if (!pq().PQconsumeInput(c)) break;
        while (PGnotify* n = pq().PQnotifies(c)) {
          heard(n->extra ? n->extra : "");
          pq().PQfreemem(n);
        }
      }
    }
  }

  static std::string redacted(const std::string& url) {
    const auto scheme = url.find("://");
    const auto at = url.find('@');
    if (scheme == std::string::npos || at == std::string::npos) return url;
    const auto colon = url.find(':', scheme + 3);
    if (colon == std::string::npos || colon > at) return url;
    return url.substr(0, colon + 1) + "***" + url.substr(at);
  }

  std::string url_;
  int pool_;
  std::mutex mutex_;
  std::condition_variable available_;
  std::vector<std::unique_ptr<PgConnection>> idle_;
  int open_ = 0;
  std::atomic<bool> stopping_ = false;
  std::vector<std::thread> listeners_;
};

}  // namespace

Result<std::unique_ptr<Database>> open_postgresql(const std::string& url, int pool) {
  if (!libpq().ok()) return libpq().error();
  auto db = std::make_unique<PgDatabase>(url, pool < 1 ? 1 : pool);
  {
    auto c = db->connect();  // fail now, with libpq's reason, rather than at the first request
    if (!c.ok()) return c.error();
  }
  return std::unique_ptr<Database>(std::move(db));
}

}  // namespace mien::storage
