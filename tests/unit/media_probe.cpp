#include "unit/media_probe.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace mien::test {
namespace {

std::string quoted(const std::filesystem::path& path) {
  std::string out = "'";
  for (char c : path.string()) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// A command's standard output; stderr goes to the test log.
std::vector<uint8_t> run(const std::string& command) {
  std::vector<uint8_t> out;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) {
    ADD_FAILURE() << "cannot run " << command;
    return out;
  }
  uint8_t buffer[1 << 16];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.insert(out.end(), buffer, buffer + n);
  const int status = ::pclose(pipe);
  if (status != 0) ADD_FAILURE() << command << " exited with status " << status;
  return out;
}

}  // namespace

const ProbedStream* Probe::stream(const std::string& type) const {
  for (const ProbedStream& s : streams)
    if (s.type == type) return &s;
  return nullptr;
}

Probe probe_media(const std::filesystem::path& file) {
  Probe probe;
  const auto out =
      run("ffprobe -v error -count_frames -count_packets -show_streams -show_format -of json " + quoted(file));
  const auto doc = nlohmann::json::parse(out.begin(), out.end(), nullptr, false);
  if (doc.is_discarded() || !doc.contains("streams")) {
    ADD_FAILURE() << "ffprobe gave no JSON for " << file;
    return probe;
  }
  auto number = [](const nlohmann::json& j, const char* key) -> double {
    if (!j.contains(key)) return 0;
    return j[key].is_string() ? std::atof(j[key].get<std::string>().c_str()) : j[key].get<double>();
  };
  for (const auto& s : doc["streams"]) {
    ProbedStream p;
    p.type = s.value("codec_type", "");
    p.codec = s.value("codec_name", "");
    p.width = s.value("width", 0);
    p.height = s.value("height", 0);
    p.frames = long(number(s, p.type == "video" ? "nb_read_frames" : "nb_read_packets"));
    p.sample_rate = int(number(s, "sample_rate"));
    p.channels = s.value("channels", 0);
    p.start_time = number(s, "start_time");
    probe.streams.push_back(p);
  }
  probe.duration = number(doc["format"], "duration");
  probe.format = doc["format"].value("format_name", "");
  return probe;
}

std::vector<Image> decode_video(const std::filesystem::path& file, int width, int height) {
  const auto bytes = run("ffmpeg -v error -i " + quoted(file) + " -map 0:v:0 -f rawvideo -pix_fmt rgba -");
  const size_t frame_bytes = size_t(width) * size_t(height) * 4;
  std::vector<Image> frames;
  for (size_t at = 0; at + frame_bytes <= bytes.size(); at += frame_bytes)
    frames.push_back(
        Image{width, height, std::vector<uint8_t>(bytes.begin() + long(at), bytes.begin() + long(at + frame_bytes))});
  EXPECT_EQ(bytes.size() % frame_bytes, 0u) << "a partial frame at the end";
  return frames;
}

std::vector<double> video_frame_times(const std::filesystem::path& file) {
  const auto out =
      run("ffprobe -v error -select_streams v:0 -show_entries frame=best_effort_timestamp_time -of csv=p=0 " +
          quoted(file));
  std::vector<double> times;
  std::string line;
  for (uint8_t c : out) {
    if (c != '\n') {
      line += char(c);
      continue;
    }
    if (!line.empty()) times.push_back(std::atof(line.c_str()));
    line.clear();
  }
  return times;
}

std::vector<int16_t> decode_sound(const std::filesystem::path& file) {
  const auto bytes = run("ffmpeg -v error -i " + quoted(file) + " -map 0:a:0 -f s16le -ac 1 -ar 48000 -");
  std::vector<int16_t> samples(bytes.size() / 2);
  for (size_t i = 0; i < samples.size(); ++i) samples[i] = int16_t(bytes[2 * i] | (bytes[2 * i + 1] << 8));
  return samples;
}

double psnr(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height) return 0;
  double squared = 0;
  for (size_t p = 0; p < size_t(a.width) * size_t(a.height); ++p)
    for (size_t c = 0; c < 3; ++c) {
      const double d = double(a.rgba[p * 4 + c]) - double(b.rgba[p * 4 + c]);
      squared += d * d;
    }
  const double mse = squared / (double(a.width) * a.height * 3);
  return mse == 0 ? std::numeric_limits<double>::infinity() : 10 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace mien::test
