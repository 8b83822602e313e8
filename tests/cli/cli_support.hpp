// What the CLI tests share: `mien` run as a user runs it (a real process, its output and its exit
// code), a scratch directory per test, and the files they hand it.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "mien/media/audio.hpp"
#include "unit/test_support.hpp"

namespace mien {

struct ProcessResult {
  int exit_code;
  std::string output;  // stdout and stderr together
};

// `environment` is prefixed to the command line: "NAME=value " assignments.
inline ProcessResult mien(const std::string& arguments, const std::string& environment = "") {
  const std::string command = environment + std::string(MIEN_TEST_CLI) + " " + arguments + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  ProcessResult run{-1, ""};
  if (!pipe) return run;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) run.output.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

// A command line `mien` must refuse: exit code 2 and `message` somewhere in what it prints.
struct RefusedCommand {
  std::string arguments, message;
};
template <size_t N>
void expect_refused(const RefusedCommand (&commands)[N]) {
  for (const RefusedCommand& c : commands) {
    const ProcessResult run = mien(c.arguments);
    EXPECT_EQ(run.exit_code, 2) << c.arguments << "\n" << run.output;
    EXPECT_NE(run.output.find(c.message), std::string::npos) << c.arguments << "\n" << run.output;
  }
}

class Cli : public ::testing::Test {
 protected:
  std::filesystem::path dir = test::temporary_directory("cli");
};

// A linear animation of ten frames: the jaw opens and the smile comes, with a light key at the end.
inline constexpr const char* kAnimation = R"({ "format": "mien-animation", "version": 1, "fps": 10,
  "interpolation": "linear",
  "keyframes": [ { "frame": 0, "parameters": { "jawangle": 0, "smile": 0 } },
                 { "frame": 10, "parameters": { "jawangle": 20, "smile": 1 },
                   "light": { "position": [0, 0, 80], "color": [1, 0.5, 0.5] } } ] })";

inline std::filesystem::path write_animation(const std::filesystem::path& dir, const std::string& text = kAnimation) {
  const auto file = dir / "anim.json";
  std::ofstream(file) << text;
  return file;
}

inline std::filesystem::path write_wav(const std::filesystem::path& file, const SoundTrack& track) {
  auto wav = encode_wav(track);
  EXPECT_TRUE(wav.ok());
  std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char*>(wav->data()), std::streamsize(wav->size()));
  return file;
}

}  // namespace mien
