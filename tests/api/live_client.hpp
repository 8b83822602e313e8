// A WebSocket client for the live channel's tests (Boost.Beast, as the server): every operation
// waits at most a stated time, so a server that stops answering fails the test, not the run.
#pragma once

#include <chrono>
#include <cstring>
#include <optional>
#include <string>
#include <utility>  // (before Boost 1.74's Asio, which uses std::exchange without it)
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

namespace mien::test {

class LiveClient {
 public:
  struct Message {
    bool binary = false;
    std::string data;
    std::chrono::steady_clock::time_point arrived;
    nlohmann::json json() const { return nlohmann::json::parse(data); }
    // An audio chunk: "PCM1", float64 t, uint32 rate, int16 samples.
    double audio_time() const {
      double t = 0;
      std::memcpy(&t, data.data() + 4, 8);
      return t;
    }
    uint32_t audio_rate() const {
      uint32_t r = 0;
      std::memcpy(&r, data.data() + 12, 4);
      return r;
    }
    size_t audio_samples() const { return (data.size() - 16) / 2; }
  };

  // Connects and asks for the upgrade; false with `status` and `body` of the refusal (or 0 when
  // no answer came).
  // With `first` set, that path is asked for with a plain GET on the same connection first (as a
  // proxy that keeps its connections alive does).
  bool open(int port, const std::string& target, std::vector<std::pair<std::string, std::string>> headers = {},
            const std::string& first = "") {
    namespace beast = boost::beast;
    beast::error_code e;
    ws_.next_layer().expires_after(std::chrono::seconds(10));
    if (receive_buffer) {  // a small window: a reader that is slow, as far as the server can tell
      ws_.next_layer().socket().open(boost::asio::ip::tcp::v4());
      ws_.next_layer().socket().set_option(boost::asio::socket_base::receive_buffer_size(receive_buffer));
    }
    ws_.next_layer().connect(boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port), e);
    if (e) return false;
    if (!first.empty()) {
      beast::http::request<beast::http::empty_body> request(beast::http::verb::get, first, 11);
      request.set(beast::http::field::host, "127.0.0.1");
      request.keep_alive(true);
      beast::http::write(ws_.next_layer(), request, e);
      beast::flat_buffer buffer;
      beast::http::response<beast::http::string_body> answer;
      if (!e) beast::http::read(ws_.next_layer(), buffer, answer, e);
      first_status = e ? 0 : int(answer.result_int());
      if (e || !answer.keep_alive()) return false;
    }
    ws_.set_option(boost::beast::websocket::stream_base::decorator([headers](auto& request) {
      for (const auto& [name, value] : headers) request.set(name, value);
    }));
    bool done = false;
    ws_.async_handshake(response_, "127.0.0.1:" + std::to_string(port), target, [&](beast::error_code error) {
      e = error;
      done = true;
    });
    run_until(done, std::chrono::seconds(10));
    status = int(response_.result_int());
    body = response_.body();
    protocol = std::string(response_[boost::beast::http::field::sec_websocket_protocol]);
    content_type = std::string(response_[boost::beast::http::field::content_type]);
    open_ = done && !e;
    ws_.next_layer().expires_never();
    return open_;
  }

  void send(const nlohmann::json& message) { send_text(message.dump()); }
  void send_text(const std::string& text) {
    ws_.text(true);
    ws_.write(boost::asio::buffer(text));
  }
  void send_binary(const std::string& bytes) {
    ws_.binary(true);
    ws_.write(boost::asio::buffer(bytes));
  }

  // The next message, or nothing when none came within `timeout` or the stream closed
  // (close_code then says how).
  std::optional<Message> read(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    namespace beast = boost::beast;
    if (!open_) return std::nullopt;
    beast::flat_buffer buffer;
    bool done = false;
    beast::error_code e;
    ws_.async_read(buffer, [&](beast::error_code error, size_t) {
      e = error;
      done = true;
    });
    if (!run_until(done, timeout)) {
      ws_.next_layer().cancel();
      run_until(done, std::chrono::seconds(5));
      return std::nullopt;
    }
    if (e) {
      open_ = false;
      close_code = ws_.reason().code;
      close_reason = std::string(ws_.reason().reason.c_str());
      return std::nullopt;
    }
    return Message{ws_.got_binary(), beast::buffers_to_string(buffer.data()), std::chrono::steady_clock::now()};
  }

  // Reads until a text message of this type (keeping everything read in `seen`).
  std::optional<nlohmann::json> read_until(const std::string& type, std::vector<Message>& seen,
                                           std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = read(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
      if (!m) return std::nullopt;
      seen.push_back(*m);
      if (!m->binary && m->json().value("type", "") == type) return m->json();
    }
    return std::nullopt;
  }

  bool is_open() const { return open_; }

  int receive_buffer = 0;  // bytes of the socket's receive buffer, set before open() (0: the system's)
  int status = 0, first_status = 0;
  std::string body, protocol, content_type;  // of the handshake's answer
  int close_code = 0;
  std::string close_reason;

 private:
  bool run_until(const bool& done, std::chrono::steady_clock::duration timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    io_.restart();
    while (!done && std::chrono::steady_clock::now() < deadline) io_.run_one_for(std::chrono::milliseconds(20));
    return done;
  }

  boost::asio::io_context io_;
  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_{io_};
  boost::beast::websocket::response_type response_;
  bool open_ = false;
};

}  // namespace mien::test
