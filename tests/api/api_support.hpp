// What the API tests share: a logging client, the real `mien serve` in a child process, and
// a fixture with a fresh server per test.
#pragma once

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <httplib.h>
#include <libpq-fe.h>
#include <nlohmann/json.hpp>

#include "unit/test_support.hpp"

namespace mien {

using nlohmann::json;

// An httplib client that appends every response it receives to
// MIEN_API_RESPONSE_LOG/<pid>.jsonl (when set); tests/api/validate_responses.mjs then checks
// each against the OpenAPI document: its status must be documented for its route, and a JSON
// body must match that answer's schema.
// Appends one answer to the log validate_responses.mjs checks (when MIEN_API_RESPONSE_LOG, or
// on PostgreSQL MIEN_TEST_POSTGRES_FILE, says where): the Client below logs each it receives,
// and the live channel's tests their handshakes' answers.
inline void log_response(const std::string& method, const std::string& path, int status, const std::string& type,
                         const std::string& body) {
  // On PostgreSQL the log is its own, beside the URL file (tests/CMakeLists.txt).
  std::string dir = std::getenv("MIEN_API_RESPONSE_LOG") ? std::getenv("MIEN_API_RESPONSE_LOG") : "";
  if (dir.empty() && std::getenv("MIEN_TEST_POSTGRES_FILE"))
    dir = (std::filesystem::path(std::getenv("MIEN_TEST_POSTGRES_FILE")).parent_path() / "api-responses-postgresql")
              .string();
  if (dir.empty()) return;
  json record = {
      {"method", method}, {"path", path.substr(0, path.find('?'))}, {"status", status}, {"content_type", type}};
  // (A body the client left compressed, or one that is not JSON, is logged without it.)
  if (type.find("json") != std::string::npos && !body.empty()) {
    json parsed = json::parse(body, nullptr, false);
    if (!parsed.is_discarded()) record["body"] = std::move(parsed);
  }
  static std::mutex mutex;
  std::lock_guard lock(mutex);
  std::ofstream(dir + "/" + std::to_string(::getpid()) + ".jsonl", std::ios::app)
      << record.dump(-1, ' ', false, json::error_handler_t::replace) << "\n";
}

class Client : public httplib::Client {
 public:
  using httplib::Client::Client;
  template <class... A>
  httplib::Result Get(const std::string& path, A&&... a) {
    return logged("GET", path, httplib::Client::Get(path, std::forward<A>(a)...));
  }
  template <class... A>  // (headers as a braced list cannot be deduced)
  httplib::Result Get(const std::string& path, const httplib::Headers& headers, A&&... a) {
    return logged("GET", path, httplib::Client::Get(path, headers, std::forward<A>(a)...));
  }
  template <class... A>
  httplib::Result Post(const std::string& path, A&&... a) {
    return logged("POST", path, httplib::Client::Post(path, std::forward<A>(a)...));
  }
  template <class... A>  // (headers as a braced list cannot be deduced)
  httplib::Result Post(const std::string& path, const httplib::Headers& headers, A&&... a) {
    return logged("POST", path, httplib::Client::Post(path, headers, std::forward<A>(a)...));
  }
  template <class... A>
  httplib::Result Put(const std::string& path, A&&... a) {
    return logged("PUT", path, httplib::Client::Put(path, std::forward<A>(a)...));
  }
  template <class... A>  // (headers as a braced list cannot be deduced)
  httplib::Result Put(const std::string& path, const httplib::Headers& headers, A&&... a) {
    return logged("PUT", path, httplib::Client::Put(path, headers, std::forward<A>(a)...));
  }
  template <class... A>
  httplib::Result Patch(const std::string& path, A&&... a) {
    return logged("PATCH", path, httplib::Client::Patch(path, std::forward<A>(a)...));
  }
  template <class... A>  // (headers as a braced list cannot be deduced)
  httplib::Result Patch(const std::string& path, const httplib::Headers& headers, A&&... a) {
    return logged("PATCH", path, httplib::Client::Patch(path, headers, std::forward<A>(a)...));
  }
  template <class... A>
  httplib::Result Delete(const std::string& path, A&&... a) {
    return logged("DELETE", path, httplib::Client::Delete(path, std::forward<A>(a)...));
  }
  template <class... A>  // (headers as a braced list cannot be deduced)
  httplib::Result Delete(const std::string& path, const httplib::Headers& headers, A&&... a) {
    return logged("DELETE", path, httplib::Client::Delete(path, headers, std::forward<A>(a)...));
  }

 private:
  static httplib::Result logged(const char* method, const std::string& path, httplib::Result result) {
    if (result) log_response(method, path, result->status, result->get_header_value("Content-Type"), result->body);
    return result;
  }
};

// The PostgreSQL server the suite runs against, when it does: MIEN_TEST_POSTGRES is the URL of
// a scratch server's database (script/lib/scratch-postgres), or MIEN_TEST_POSTGRES_FILE names
// the file it is in (CTest's postgres fixture writes it); "" on SQLite.
inline std::string test_postgres() {
  if (const char* url = std::getenv("MIEN_TEST_POSTGRES")) return url;
  const char* file = std::getenv("MIEN_TEST_POSTGRES_FILE");
  if (!file) return "";
  std::string url;
  std::ifstream(file) >> url;
  if (url.empty()) ADD_FAILURE() << "no PostgreSQL URL in " << file << " (did the postgres fixture start?)";
  return url;
}

// A database of the scratch PostgreSQL server for one data directory: a server restarted on the
// same directory gets the same database (a marker file in the directory says it has one), a new
// directory a new, empty one.
inline std::string postgres_database_for(const std::filesystem::path& data) {
  const std::string base = test_postgres();
  char name[32];
  std::snprintf(name, sizeof name, "t%016zx", std::hash<std::string>{}(std::filesystem::absolute(data).string()));
  const std::filesystem::path marker = data / ".test-postgres-database";
  if (!std::filesystem::exists(marker)) {
    PGconn* c = PQconnectdb(base.c_str());
    if (PQstatus(c) != CONNECTION_OK) {
      ADD_FAILURE() << "cannot reach the test PostgreSQL at " << base << ": " << PQerrorMessage(c);
    } else {
      PQclear(PQexec(c, "SET client_min_messages = warning"));  // (no notice that it did not exist)
      PQclear(PQexec(c, (std::string("DROP DATABASE IF EXISTS ") + name + " WITH (FORCE)").c_str()));
      PGresult* made = PQexec(c, (std::string("CREATE DATABASE ") + name).c_str());
      if (PQresultStatus(made) != PGRES_COMMAND_OK) ADD_FAILURE() << "CREATE DATABASE: " << PQerrorMessage(c);
      PQclear(made);
    }
    PQfinish(c);
    std::filesystem::create_directories(data);
    std::ofstream(marker) << name << "\n";
  }
  return base.substr(0, base.rfind('/') + 1) + name;
}

// Runs `sql` on the database of the servers on `data` (SQLite's file, or its PostgreSQL
// database), for tests that put it in a state only a crash leaves. `$1`, if the statement has
// it, is `bytes`.
inline void run_sql(const std::filesystem::path& data, std::string sql, const std::string& bytes = "") {
  if (test_postgres().empty()) {
    const auto file = data.parent_path() / "run_sql.bytes";
    std::ofstream(file, std::ios::binary) << bytes;
    if (const auto at = sql.find("$1"); at != std::string::npos)
      sql.replace(at, 2, "readfile('" + file.string() + "')");
    const std::string command = "sqlite3 " + (data / "mien.sqlite3").string() + " \"" + sql + "\"";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    return;
  }
  PGconn* c = PQconnectdb(postgres_database_for(data).c_str());
  const char* values[] = {bytes.data()};
  const int lengths[] = {int(bytes.size())}, formats[] = {1};
  PGresult* done = sql.find("$1") == std::string::npos
                       ? PQexec(c, sql.c_str())
                       : PQexecParams(c, sql.c_str(), 1, nullptr, values, lengths, formats, 0);
  EXPECT_EQ(PQresultStatus(done), PGRES_COMMAND_OK) << PQerrorMessage(c);
  PQclear(done);
  PQfinish(c);
}

// One `mien serve` process: started on port 0, its port read from its start-up line. On
// PostgreSQL (MIEN_TEST_POSTGRES) its database is the data directory's own.
class Server {
 public:
  explicit Server(const std::filesystem::path& data, std::vector<std::string> extra = {}) : data_(data) {
    log_ = data.string() + ".log";
    if (!test_postgres().empty() && std::find(extra.begin(), extra.end(), "--database") == extra.end())
      extra.insert(extra.end(), {"--database", postgres_database_for(data)});
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      std::vector<std::string> args = {MIEN_TEST_CLI, "serve", "--port", "0", "--data", data.string()};
      if (std::find(extra.begin(), extra.end(), "--threads") == extra.end())
        args.insert(args.end(), {"--threads", "8"});
      // The suite starts a few hundred servers: most skip drawing a frame per render worker
      // before they answer (RenderersAreOnlyThoseOfTheRenderWorkers checks that it happens).
      if (std::find(extra.begin(), extra.end(), "--warm-up") == extra.end())
        args.push_back("--no-warm-up");
      else
        extra.erase(std::find(extra.begin(), extra.end(), "--warm-up"));
      args.insert(args.end(), extra.begin(), extra.end());
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    for (int i = 0; i < 600 && port_ == 0; ++i) {  // up to 15 s: slow under the sanitizers on a busy machine
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
      std::ifstream in(log_);
      std::string line;
      while (std::getline(in, line)) {
        const auto at = line.find("listening on http://127.0.0.1:");
        if (at != std::string::npos) port_ = std::stoi(line.substr(at + 30));
      }
    }
    if (port_ == 0) ADD_FAILURE() << "mien serve did not start; its log is " << log_;
  }
  ~Server() { stop(SIGTERM); }

  // Stops the server; when it had died on its own, or the test failed, prints what the server
  // said (its log, without the access lines) so that a crash under the sanitizers shows its report.
  void stop(int signal) {
    if (pid_ <= 0) return;
    int status = 0;
    const bool died = ::waitpid(pid_, &status, WNOHANG) == pid_;
    if (!died) {
      ::kill(pid_, signal);
      ::waitpid(pid_, &status, 0);
    }
    pid_ = -1;
    if ((died && WIFSIGNALED(status)) || ::testing::Test::HasFailure()) print_log(died, status);
  }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  Client client() const {
    Client c("127.0.0.1", port_);
    c.set_read_timeout(30, 0);
    return c;
  }

 private:
  void print_log(bool died, int status) const {
    std::ifstream in(log_);
    std::vector<std::string> said;
    for (std::string line; std::getline(in, line);)
      if (line.rfind("{\"duration_ms\"", 0) != 0) said.push_back(line);
    std::fprintf(stderr, "--- mien serve (%s), %s:\n", log_.c_str(),
                 !died                 ? "stopped by the test"
                 : WIFSIGNALED(status) ? ("killed by signal " + std::to_string(WTERMSIG(status))).c_str()
                                       : ("exited with " + std::to_string(WEXITSTATUS(status))).c_str());
    for (size_t i = said.size() > 60 ? said.size() - 60 : 0; i < said.size(); ++i)
      std::fprintf(stderr, "%s\n", said[i].c_str());
  }

  std::filesystem::path data_;
  std::string log_;
  pid_t pid_ = -1;
  int port_ = 0;
};

inline json body_of(const httplib::Result& r) {
  return r ? json::parse(r->body) : json();
}

struct Created {
  std::string id, token;
  httplib::Headers auth() const { return {{"Authorization", "Bearer " + token}}; }
};

inline Created create(Client& c, const std::string& body = "") {
  auto r = c.Post("/api/v1/sessions", body, "application/json");
  EXPECT_TRUE(r);
  if (!r) return {};
  EXPECT_EQ(r->status, 201);
  const json j = body_of(r);
  return {j["id"], j["token"]};
}

// Polls a job until it is done or failed (at most a minute), noting its progress as it goes.
inline json wait_for_job(Client& c, const Created& s, const std::string& job, std::vector<double>* progress = nullptr) {
  json status;
  for (int i = 0; i < 1200; ++i) {
    status = body_of(c.Get("/api/v1/jobs/" + job, s.auth()));
    if (progress) progress->push_back(status.value("progress", 0.0));
    if (status["state"] == "done" || status["state"] == "failed") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return status;
}

class Api : public ::testing::Test {
 protected:
  std::filesystem::path dir = test::temporary_directory("api");
  std::unique_ptr<Server> server = std::make_unique<Server>(dir / "data");
  std::unique_ptr<Client> client_ = std::make_unique<Client>(server->client());
  Client& c = *client_;
  // A new client for the (restarted) server: `c` names the old one, so take *client_ after.
  void reconnect() { client_ = std::make_unique<Client>(server->client()); }
  void SetUp() override { ASSERT_GT(server->port(), 0) << "the server did not start"; }
};

}  // namespace mien
