#include "live/live_protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "mien/animation/animation.hpp"

namespace mien::live {

namespace {

using json = nlohmann::json;

std::optional<double> number(const json& message, const char* name, double low, double high, InputIssues& issues) {
  if (!message.contains(name)) return std::nullopt;
  const json& v = message[name];
  if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < low || v.get<double>() > high) {
    char range[64];
    std::snprintf(range, sizeof range, "must be a number from %g to %g", low, high);
    issues.push_back({std::string("/") + name, range});
    return std::nullopt;
  }
  return v.get<double>();
}

}  // namespace

InputIssues parse_command(std::string_view message, Command& command) {
  InputIssues issues;
  const json m = json::parse(message, nullptr, false);
  if (m.is_discarded()) return {{"", "the message is not JSON"}};
  if (!m.is_object()) return {{"", "the message must be a JSON object"}};
  if (!m.contains("type") || !m["type"].is_string())
    return {{"/type", "must be one of configure, text, flush, interrupt, end, timing"}};
  const std::string type = m["type"].get<std::string>();
  static const std::vector<std::pair<std::string, std::vector<std::string>>> kinds = {
      {"configure", {"type", "voice", "rate", "pitch", "fps", "outputs", "record", "behaviour", "marks"}},
      {"text", {"type", "text", "flush"}},
      {"flush", {"type"}},
      {"interrupt", {"type"}},
      {"end", {"type"}},
      {"timing", {"type", "cues", "at"}}};
  const auto kind = std::find_if(kinds.begin(), kinds.end(), [&](const auto& k) { return k.first == type; });
  if (kind == kinds.end())
    return {{"/type", "must be one of configure, text, flush, interrupt, end, timing, not '" + type + "'"}};
  for (const auto& [name, value] : m.items())
    if (std::find(kind->second.begin(), kind->second.end(), name) == kind->second.end())
      issues.push_back({"/" + name, "is not a field of a '" + type + "' message"});
  command = Command{};
  command.kind = Command::Kind(kind - kinds.begin());
  if (type == "text") {
    if (!m.contains("text") || !m["text"].is_string())
      issues.push_back({"/text", "must be a string"});
    else
      command.text = m["text"].get<std::string>();
    if (m.contains("flush")) {
      if (!m["flush"].is_boolean())
        issues.push_back({"/flush", "must be true or false"});
      else
        command.flush = m["flush"].get<bool>();
    }
  } else if (type == "timing") {
    // The cues as POST …/speech takes them in its 'cues' part: JSON (given as JSON here, or as a
    // string), or Rhubarb's TSV as a string.
    if (!m.contains("cues") || !(m["cues"].is_string() || m["cues"].is_object() || m["cues"].is_array()))
      issues.push_back({"/cues", "must be a timing file: a JSON object or list, or a string (Rhubarb's TSV)"});
    else
      command.cues = m["cues"].is_string() ? m["cues"].get<std::string>() : m["cues"].dump();
    command.at = number(m, "at", 0.0, 3600.0, issues);
  } else if (type == "configure") {
    if (m.contains("voice")) {
      if (!m["voice"].is_string())
        issues.push_back({"/voice", "must be a voice's name (GET /api/v1/voices lists them)"});
      else
        command.voice = m["voice"].get<std::string>();
    }
    command.rate = number(m, "rate", kMinSpeechRate, kMaxSpeechRate, issues);
    command.pitch = number(m, "pitch", kMinSpeechPitch, kMaxSpeechPitch, issues);
    command.fps = number(m, "fps", kMinLiveFps, kMaxLiveFps, issues);
    if (m.contains("outputs")) {
      const json& o = m["outputs"];
      std::vector<std::string> outputs;
      bool good = o.is_array() && !o.empty();
      for (const json& name : o.is_array() ? o : json::array()) {
        const bool known = name.is_string() && std::find(std::begin(kFrameOutputs), std::end(kFrameOutputs),
                                                         name.get<std::string>()) != std::end(kFrameOutputs);
        good = good && known;
        if (known) outputs.push_back(name.get<std::string>());
      }
      if (!good)
        issues.push_back({"/outputs", "must be a non-empty list of parameters, arkit, shapes, vertices"});
      else
        command.outputs = outputs;
    }
    if (m.contains("record")) {
      if (!m["record"].is_boolean())
        issues.push_back({"/record", "must be true or false"});
      else
        command.record = m["record"].get<bool>();
    }
    if (m.contains("marks")) {
      if (!m["marks"].is_boolean())
        issues.push_back({"/marks", "must be true or false"});
      else
        command.marks = m["marks"].get<bool>();
    }
    if (m.contains("behaviour"))
      if (auto settings = behaviour_settings_from_json(m["behaviour"], "/behaviour", issues); settings.ok())
        command.behaviour = *settings;
    if (command.voice || command.rate || command.pitch) {
      SpeechInput probe;
      probe.text = "x";
      probe.voice = command.voice.value_or(kDefaultVoice);
      probe.rate = command.rate.value_or(kDefaultSpeechRate);
      probe.pitch = command.pitch.value_or(kDefaultSpeechPitch);
      for (const InputIssue& i : speech_input_issues(probe)) issues.push_back(i);
    }
  }
  return issues;
}

InputIssues parse_audio_chunk(std::string_view message, AudioChunk& chunk) {
  if (message.size() < 16 || (message.substr(0, 4) != "PCM1" && message.substr(0, 4) != "OPUS"))
    return {{"",
             "a binary message is an audio chunk: 'PCM1' or 'OPUS', its time (float64), its rate (uint32), "
             "then the audio (docs/live.md)"}};
  chunk = AudioChunk{};
  chunk.format = message.substr(0, 4) == "PCM1" ? AudioChunk::Format::pcm : AudioChunk::Format::opus;
  std::memcpy(&chunk.t, message.data() + 4, 8);
  std::memcpy(&chunk.rate, message.data() + 12, 4);
  InputIssues issues;
  if (!std::isfinite(chunk.t) || chunk.t < 0 || chunk.t > 3600)
    issues.push_back({"/t", "must be the chunk's time on the audio's clock, from 0 to 3600 seconds"});
  const std::string_view data = message.substr(16);
  if (chunk.format == AudioChunk::Format::pcm) {
    if (chunk.rate < kMinAudioRate || chunk.rate > kMaxAudioRate)
      issues.push_back({"/rate", "must be from " + std::to_string(kMinAudioRate) + " to " +
                                     std::to_string(kMaxAudioRate) + " Hz, not " + std::to_string(chunk.rate)});
    if (data.size() % 2) issues.push_back({"/samples", "must be whole 16-bit samples (an even number of bytes)"});
    if (data.empty()) issues.push_back({"/samples", "has no samples"});
    if (issues.empty()) {
      chunk.samples.resize(data.size() / 2);
      std::memcpy(chunk.samples.data(), data.data(), chunk.samples.size() * 2);
    }
  } else {
    static const uint32_t kOpusRates[] = {8000, 12000, 16000, 24000, 48000};
    if (std::find(std::begin(kOpusRates), std::end(kOpusRates), chunk.rate) == std::end(kOpusRates))
      issues.push_back(
          {"/rate", "must be an Opus rate: 8000, 12000, 16000, 24000 or 48000, not " + std::to_string(chunk.rate)});
    // RFC 6716: a packet is at most 1275 bytes a frame, and at most 48 frames (120 ms).
    if (data.empty() || data.size() > 1275 * 48)
      issues.push_back({"/packet", "must be one Opus packet (1 to 61200 bytes)"});
    if (issues.empty()) chunk.packet.assign(data);
  }
  return issues;
}

std::string encode_audio_chunk(double t, uint32_t rate, std::span<const int16_t> samples) {
  std::string out(16 + samples.size() * 2, '\0');
  std::memcpy(out.data(), "PCM1", 4);
  // (x86-64 and ARM64 are little-endian, as the format is.)
  std::memcpy(out.data() + 4, &t, 8);
  std::memcpy(out.data() + 12, &rate, 4);
  if (!samples.empty()) std::memcpy(out.data() + 16, samples.data(), samples.size() * 2);
  return out;
}

VertexBox vertex_box(const float rest_min[3], const float rest_max[3]) {
  float extent = 0;
  for (int a = 0; a < 3; ++a) extent = std::max(extent, rest_max[a] - rest_min[a]);
  extent = std::max(extent, 1e-6f);
  VertexBox box;
  for (int a = 0; a < 3; ++a) {
    const float centre = 0.5f * (rest_min[a] + rest_max[a]);
    box.origin[a] = centre - extent;
    box.step[a] = 2 * extent / 65535.0f;
  }
  return box;
}

std::string encode_vertices(double t, const VertexBox& box, std::span<const float> positions,
                            std::span<const float> normals) {
  const uint32_t n = uint32_t(positions.size() / 3);
  std::string out(kVertexHeaderBytes + size_t(n) * kVertexBytes, '\0');
  char* at = out.data();
  std::memcpy(at, "VTX1", 4);
  std::memcpy(at + 4, &t, 8);
  std::memcpy(at + 12, &n, 4);
  std::memcpy(at + 16, box.origin, 12);
  std::memcpy(at + 28, box.step, 12);
  auto* q = reinterpret_cast<uint8_t*>(at + kVertexHeaderBytes);
  for (size_t i = 0; i < size_t(n) * 3; ++i) {
    const float v = std::round((positions[i] - box.origin[i % 3]) / box.step[i % 3]);
    const auto u = uint16_t(std::clamp(v, 0.0f, 65535.0f));
    std::memcpy(q + i * 2, &u, 2);
  }
  auto* nq = reinterpret_cast<int8_t*>(q + size_t(n) * 6);
  for (size_t i = 0; i < size_t(n) * 3 && i < normals.size(); ++i)
    nq[i] = int8_t(std::clamp(std::round(normals[i] * 127.0f), -127.0f, 127.0f));
  return out;
}

}  // namespace mien::live
