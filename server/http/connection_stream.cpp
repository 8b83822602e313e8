#include "http/connection_stream.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string_view>

namespace mien::http {

namespace {

int poll_for(int socket, short events, std::chrono::microseconds timeout) {
  pollfd p{socket, events, 0};
  const int ms = int(std::max<int64_t>(0, (timeout.count() + 999) / 1000));
  for (;;) {
    const int ready = ::poll(&p, 1, ms);
    if (ready < 0 && errno == EINTR) continue;
    return ready;
  }
}

void address_of(const sockaddr_storage& address, socklen_t length, std::string& ip, int& port) {
  char host[NI_MAXHOST] = "";
  char service[NI_MAXSERV] = "";
  if (::getnameinfo(reinterpret_cast<const sockaddr*>(&address), length, host, sizeof host, service, sizeof service,
                    NI_NUMERICHOST | NI_NUMERICSERV) == 0) {
    ip = host;
    port = std::atoi(service);
  }
}

}  // namespace

ConnectionStream::ConnectionStream(int socket, std::chrono::microseconds read_timeout,
                                   std::chrono::microseconds write_timeout)
    : socket_(socket), read_timeout_(read_timeout), write_timeout_(write_timeout) {}

bool ConnectionStream::is_readable() const {
  return taken_ < buffered_ || poll_for(socket_, POLLIN, read_timeout_) > 0;
}

bool ConnectionStream::is_writable() const {
  return poll_for(socket_, POLLOUT, write_timeout_) > 0;
}

ssize_t ConnectionStream::read(char* into, size_t size) {
  if (taken_ == buffered_) {
    if (!is_readable()) return -1;
    ssize_t n;
    do n = ::recv(socket_, buffer_, sizeof buffer_, 0);
    while (n < 0 && errno == EINTR);
    if (n <= 0) return n;
    buffered_ = size_t(n);
    taken_ = 0;
  }
  const size_t n = std::min(size, buffered_ - taken_);
  std::memcpy(into, buffer_ + taken_, n);
  taken_ += n;
  return ssize_t(n);
}

ssize_t ConnectionStream::write(const char* from, size_t size) {
  if (!is_writable()) return -1;
  ssize_t n;
  do n = ::send(socket_, from, size, MSG_NOSIGNAL);
  while (n < 0 && errno == EINTR);
  return n;
}

void ConnectionStream::get_remote_ip_and_port(std::string& ip, int& port) const {
  sockaddr_storage address{};
  socklen_t length = sizeof address;
  if (::getpeername(socket_, reinterpret_cast<sockaddr*>(&address), &length) == 0)
    address_of(address, length, ip, port);
}

void ConnectionStream::get_local_ip_and_port(std::string& ip, int& port) const {
  sockaddr_storage address{};
  socklen_t length = sizeof address;
  if (::getsockname(socket_, reinterpret_cast<sockaddr*>(&address), &length) == 0)
    address_of(address, length, ip, port);
}

bool ConnectionStream::wait_for_request(std::chrono::milliseconds timeout, const std::atomic<int>& listening) const {
  if (taken_ < buffered_) return true;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  // In short polls, so that a stopping server is noticed (as httplib's own loop does).
  while (listening.load() != -1) {
    const int ready = poll_for(socket_, POLLIN, std::chrono::milliseconds(10));
    if (ready < 0) return false;
    if (ready > 0) return true;
    if (std::chrono::steady_clock::now() > deadline) return false;
  }
  return false;
}

ConnectionStream::Peeked ConnectionStream::peek_request_line(std::chrono::milliseconds timeout,
                                                             const std::atomic<int>& listening, std::string& line) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const std::string_view held(buffer_ + taken_, buffered_ - taken_);
    if (const size_t end = held.find("\r\n"); end != std::string_view::npos) {
      line.assign(held.substr(0, end));
      return Peeked::line;
    }
    if (held.size() == sizeof buffer_) return Peeked::other;  // longer than any request line httplib takes
    if (taken_ > 0) {                                         // room for the rest of the line
      std::memmove(buffer_, buffer_ + taken_, held.size());
      buffered_ = held.size();
      taken_ = 0;
    }
    int ready = 0;
    while (ready == 0) {
      if (listening.load() == -1 || std::chrono::steady_clock::now() >= deadline) return Peeked::nothing;
      ready = poll_for(socket_, POLLIN, std::chrono::milliseconds(10));
    }
    if (ready < 0) return Peeked::other;
    ssize_t n;
    do n = ::recv(socket_, buffer_ + buffered_, sizeof buffer_ - buffered_, 0);
    while (n < 0 && errno == EINTR);
    if (n <= 0) return Peeked::other;  // gone, or an error: httplib's reading sees it too
    buffered_ += size_t(n);
  }
}

std::string ConnectionStream::take_buffered() {
  std::string held(buffer_ + taken_, buffered_ - taken_);
  taken_ = buffered_ = 0;
  return held;
}

std::string get_path_of(const std::string& request_line) {
  if (request_line.rfind("GET ", 0) != 0) return "";
  const size_t start = 4, end = request_line.find_first_of(" ?", start);
  return request_line.substr(start, end == std::string::npos ? std::string::npos : end - start);
}

}  // namespace mien::http
