// What the animation commands share (animation_support.hpp).
#include <unistd.h>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "cli/animation_support.hpp"
#include "cli/commands.hpp"
#include "cli/frame_options.hpp"
#include "mien/animation/animation.hpp"
#include "mien/animation/frame_export.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/base/file_io.hpp"
#include "mien/io/arkit.hpp"
#include "mien/io/gltf_export.hpp"
#include "mien/media/audio.hpp"
#include "mien/media/gif_writer.hpp"
#include "mien/media/image.hpp"
#include "mien/media/webm_writer.hpp"
#include "mien/render/render.hpp"
#include "mien/speech/recorded_speech.hpp"
#include "mien/speech/speech.hpp"

namespace mien::cli {

Result<Loaded> load_with_animation(const std::string& file, const std::string& avatar) {
  auto loaded = load_model(avatar);
  if (!loaded.ok()) return loaded.error();
  auto animation = load_animation(file, *loaded->model);
  if (!animation.ok()) return animation.error();
  return Loaded{std::move(loaded).value(), std::move(animation).value(), std::filesystem::path(file).parent_path(), {}};
}

Result<std::vector<uint8_t>> read_bytes(const std::filesystem::path& file, size_t max_bytes) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Error{"cannot read " + file.string() + ": " + std::strerror(errno)};
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() > max_bytes)
    return Error{file.string() + " is " + std::to_string(bytes.size()) + " bytes, more than the " +
                 std::to_string(max_bytes) + " allowed"};
  return bytes;
}

// A recording as a speech clip may have it: decoded, within the bounds.
Result<SoundTrack> read_recording(const std::filesystem::path& file) {
  auto bytes = read_bytes(file, kMaxRecordingBytes);
  if (!bytes.ok()) return bytes.error();
  auto sound = decode_recording(*bytes);
  if (!sound.ok()) {
    std::string reason = sound.error().message;  // "audio: …": the option names it already
    if (reason.rfind("audio: ", 0) == 0) reason.erase(0, 7);
    return Error{file.string() + ": " + reason};
  }
  return std::move(sound).value();
}

// The recorded clips' sound: decoded already, or from their audio_file.
RecordedSound recorded_sound(const Loaded& loaded) {
  return [&loaded](const SpeechClip& clip) -> Result<std::shared_ptr<const SoundTrack>> {
    if (const auto found = loaded.recordings.find(clip.audio); found != loaded.recordings.end()) return found->second;
    if (clip.audio_file.empty())
      return Error{"clip " + clip.id + ": its sound is not here (the clip has no audio_file)"};
    const std::filesystem::path file = std::filesystem::path(clip.audio_file).is_absolute()
                                           ? std::filesystem::path(clip.audio_file)
                                           : loaded.directory / clip.audio_file;
    auto sound = read_recording(file);
    if (!sound.ok()) return Error{"clip " + clip.id + ": " + sound.error().message};
    return std::make_shared<const SoundTrack>(std::move(sound).value());
  };
}

}  // namespace mien::cli
