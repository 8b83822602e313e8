// The HTTP layer fed raw bytes: each input is sent as it is over a real loopback connection
// to the server's own request handling (httplib, the router, every route), running in this
// process so the sanitizers see it. The server must never answer 5xx and must keep serving.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>
#include <cstdlib>
#include <cstring>
#include <string>

#include "fuzz_support.hpp"

namespace {

// Sends `bytes`, closes the sending side, and returns what the server answered.
std::string exchange(int port, const uint8_t* bytes, size_t size) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  timeval timeout{0, 500000};  // an event stream's first event comes at once
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(uint16_t(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string answer;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0) {
    for (size_t sent = 0; sent < size;) {
      const ssize_t n = ::send(fd, bytes + sent, size - sent, MSG_NOSIGNAL);
      if (n <= 0) break;
      sent += size_t(n);
    }
    ::shutdown(fd, SHUT_WR);
    char buffer[4096];
    for (ssize_t n; (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0;) answer.append(buffer, size_t(n));
  }
  ::close(fd);
  return answer;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  mien::fuzz::Service& service = mien::fuzz::service();
  // The session's id and token stand in for placeholders, so inputs can reach its routes.
  std::string bytes(reinterpret_cast<const char*>(data), size);
  // ?after= of a mesh is a deliberate wait of up to 10 s: neutralised, as are the waits of
  // no answer (each costs the receive timeout).
  for (const auto& [placeholder, value] :
       {std::pair{std::string("{id}"), service.session_id}, std::pair{std::string("{token}"), service.token},
        std::pair{std::string("after="), std::string("later=")}})
    for (size_t at; (at = bytes.find(placeholder)) != std::string::npos;) bytes.replace(at, placeholder.size(), value);
  const std::string answer = exchange(service.port(), reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  // Every status line in the answer (keep-alive may carry several) is below 500.
  for (size_t at = answer.find("HTTP/1.1 "); at != std::string::npos; at = answer.find("HTTP/1.1 ", at + 1))
    if (answer.compare(at + 9, 1, "5") == 0) {
      std::fprintf(stderr, "5xx answer:\n%s\n", answer.c_str());
      std::abort();
    }
  return 0;
}
