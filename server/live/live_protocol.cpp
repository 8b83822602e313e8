#include "live/live_protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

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
    return {{"/type", "must be one of configure, text, flush, interrupt, end"}};
  const std::string type = m["type"].get<std::string>();
  static const std::vector<std::pair<std::string, std::vector<std::string>>> kinds = {
      {"configure", {"type", "voice", "rate", "pitch", "fps", "outputs", "record"}},
      {"text", {"type", "text", "flush"}},
      {"flush", {"type"}},
      {"interrupt", {"type"}},
      {"end", {"type"}}};
  const auto kind = std::find_if(kinds.begin(), kinds.end(), [&](const auto& k) { return k.first == type; });
  if (kind == kinds.end())
    return {{"/type", "must be one of configure, text, flush, interrupt, end, not '" + type + "'"}};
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
        issues.push_back({"/outputs", "must be a non-empty list of parameters, arkit"});
      else
        command.outputs = outputs;
    }
    if (m.contains("record")) {
      if (!m["record"].is_boolean())
        issues.push_back({"/record", "must be true or false"});
      else
        command.record = m["record"].get<bool>();
    }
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

std::string encode_audio_chunk(double t, uint32_t rate, std::span<const int16_t> samples) {
  std::string out(16 + samples.size() * 2, '\0');
  std::memcpy(out.data(), "PCM1", 4);
  // (x86-64 and ARM64 are little-endian, as the format is.)
  std::memcpy(out.data() + 4, &t, 8);
  std::memcpy(out.data() + 12, &rate, 4);
  std::memcpy(out.data() + 16, samples.data(), samples.size() * 2);
  return out;
}

}  // namespace mien::live
