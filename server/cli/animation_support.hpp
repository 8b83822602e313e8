// What the animation commands share (sample, export, plot and import, speak and voices): an
// animation file with its model and recordings, reading recordings, and exporting.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli/frame_options.hpp"
#include "mien/animation/animation.hpp"
#include "mien/media/audio.hpp"
#include "mien/media/webm_writer.hpp"
#include "mien/speech/speech.hpp"

namespace mien::cli {

struct Loaded {
  LoadedModel model;
  Animation animation;
  std::filesystem::path directory;  // where the animation file is: its clips' audio_file are relative to it
  std::map<std::string, std::shared_ptr<const SoundTrack>> recordings;  // by SHA-256, already decoded
};

// `avatar`: a .glb instead of the default head (--model).
Result<Loaded> load_with_animation(const std::string& file, const std::string& avatar = "");
// A file's bytes, refused past `max_bytes`.
Result<std::vector<uint8_t>> read_bytes(const std::filesystem::path& file, size_t max_bytes);
// A recording as a speech clip may have it: decoded, within the bounds.
Result<SoundTrack> read_recording(const std::filesystem::path& file);
// The recorded clips' sound: decoded already, or from their audio_file.
RecordedSound recorded_sound(const Loaded& loaded);

struct ExportOptions {
  FrameOptions frame;
  std::string file, out;
  double fps = 0.0, from = 0.0, to = -1.0;
  // WebM only.
  std::string audio;  // another sound track instead of the animation's speech
  int crf = kDefaultCrf, bitrate = 0, speed = kDefaultVideoSpeed;
  // glb only: "relaxed" (the pose shown: an avatar's raised arms lowered) or "file".
  std::string rest_pose = "relaxed";
  std::string command = "export";  // the subcommand its messages name (speak renders through it too)
};

// Renders the animation to o.out (WebM, GIF, PNG frames, or one picture with --frame).
int export_animation(const Loaded& loaded, const ExportOptions& o);

}  // namespace mien::cli
