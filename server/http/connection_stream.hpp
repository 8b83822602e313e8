// One client connection as httplib reads and writes it. httplib keeps its own private, with the
// keep-alive loop that serves a connection's requests; HttpServer runs that loop itself because
// it looks at each request line before httplib does (a WebSocket upgrade goes to the live
// channel, server/live/, even on a connection a proxy keeps alive), and httplib offers no way
// back into its own loop after that.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <string>

#include <httplib.h>

namespace mien::http {

class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int socket, std::chrono::microseconds read_timeout, std::chrono::microseconds write_timeout);

  bool is_readable() const override;  // data buffered, or arriving within the read timeout
  bool is_writable() const override;
  ssize_t read(char* into, size_t size) override;
  ssize_t write(const char* from, size_t size) override;
  void get_remote_ip_and_port(std::string& ip, int& port) const override;
  void get_local_ip_and_port(std::string& ip, int& port) const override;
  int socket() const override { return socket_; }

  // Waits until the next request starts to arrive (true), the client goes or `timeout` passes
  // (false), or `listening` becomes -1 (the server stopping: false).
  bool wait_for_request(std::chrono::milliseconds timeout, const std::atomic<int>& listening) const;

  // Reads (into the buffer, taking nothing) until the next request line has come.
  enum class Peeked {
    line,     // `line` holds it, without its CRLF
    nothing,  // none within the timeout, or the server stopping: the connection is done with
    other,    // the client went, or sent what is no request line (httplib answers that)
  };
  Peeked peek_request_line(std::chrono::milliseconds timeout, const std::atomic<int>& listening, std::string& line);
  // What has been read and not taken: for whoever takes the connection over.
  std::string take_buffered();

 private:
  int socket_;
  std::chrono::microseconds read_timeout_, write_timeout_;
  // Reads are buffered: httplib reads request lines a byte at a time.
  char buffer_[4096];
  size_t buffered_ = 0, taken_ = 0;
};

// The path of a request line "GET /path?query HTTP/1.1" when its method is GET, else "".
std::string get_path_of(const std::string& request_line);

}  // namespace mien::http
