// What the live channel's API tests share (live_api_test.cpp: text, frames, the handshake,
// bounds; live_audio_api_test.cpp: audio in): opening a stream as a browser does, and reading it.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "api/api_support.hpp"
#include "api/live_client.hpp"

namespace mien {

using test::LiveClient;
using Message = LiveClient::Message;

inline std::string live_path(const Created& s) {
  return "/api/v1/sessions/" + s.id + "/live";
}

// Opens the channel, and logs the handshake's answer for validate_responses.mjs as Client does.
inline bool open_logged(LiveClient& live, int port, const std::string& path,
                        std::vector<std::pair<std::string, std::string>> headers) {
  const bool opened = live.open(port, path, std::move(headers));
  if (live.status) log_response("GET", path, live.status, live.content_type, live.body);
  return opened;
}

// Opens a stream with the token offered as a subprotocol, as a browser must, and reads `ready`.
inline bool open_live(LiveClient& live, int port, const Created& s, json* ready = nullptr) {
  if (!open_logged(live, port, live_path(s), {{"Sec-WebSocket-Protocol", "mien.live.v1, bearer." + s.token}}))
    return false;
  auto first = live.read();
  if (!first || first->binary) return false;
  if (ready) *ready = first->json();
  return first->json()["type"] == "ready";
}

inline std::vector<json> texts_of(const std::vector<Message>& seen, const std::string& type) {
  std::vector<json> out;
  for (const Message& m : seen)
    if (!m.binary && m.json()["type"] == type) out.push_back(m.json());
  return out;
}

// Reads frames (and all else) until the stream's clock passes `t`.
inline void read_until_time(LiveClient& live, std::vector<Message>& seen, double t) {
  for (auto frame = live.read_until("frame", seen); frame && (*frame)["t"].get<double>() < t;
       frame = live.read_until("frame", seen)) {
  }
}

}  // namespace mien
