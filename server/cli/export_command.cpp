// mien export: an animation file as a video with sound, a GIF, an image sequence or glTF.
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
#include "mien/animation/animation_sound.hpp"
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

namespace {

// An export renders at most this many frames (a 40-minute clip at 120 fps).
constexpr long kMaxExportFrames = 288000;

// ---- export ---------------------------------------------------------------------------------

bool has_extension(const std::string& path, std::string_view wanted) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
  return extension == wanted;
}

bool is_webm(const std::string& path) {
  return has_extension(path, ".webm");
}

// The animation as a binary glTF: the head, its rig and the channels (mien/io/gltf_export.hpp).
int export_gltf(const Loaded& loaded, const ExportOptions& o) {
  auto parameters = base_parameters(o.frame, loaded.model);
  if (!parameters.ok()) return fail("export: " + parameters.error().message, kExitUsage);
  const double to = o.to < 0 ? loaded.animation.last_frame() : o.to;
  if (!std::isfinite(o.from) || !std::isfinite(to) || o.from < 0 || to < o.from)
    return fail("export: --from and --to must be frames with 0 ≤ from ≤ to, got " + format_number(o.from) + " and " +
                    format_number(to),
                kExitUsage);
  if (o.rest_pose != "relaxed" && o.rest_pose != "file")
    return fail("export: --rest-pose must be relaxed or file, got '" + o.rest_pose + "'", kExitUsage);
  auto file =
      export_glb(*loaded.model.model, loaded.animation, *parameters, GlbOptions{o.from, to, o.rest_pose == "file"});
  if (!file.ok()) return fail("export: " + file.error().message);
  if (Status s = write_file(o.out, file->bytes); !s.ok()) return fail("export: " + s.error().message);
  // What each channel became, so nobody has to open the file to learn what is exact.
  for (const GlbChannel& c : file->channels)
    std::fprintf(stderr, "export: %s %s: %s, %zu keys (%s)\n", c.node.c_str(), c.path.c_str(), c.interpolation.c_str(),
                 c.keys, c.reason.c_str());
  return wrote("export", o.out, std::to_string(file->channels.size()) + " animation channels");
}

// The sound a WebM of `animation` gets: --audio's file, else the speech clips' audio, else none.
Result<std::optional<SoundTrack>> export_sound(const Loaded& loaded, const ExportOptions& o) {
  const Animation& animation = loaded.animation;
  if (!o.audio.empty()) {
    std::ifstream in(o.audio, std::ios::binary);
    if (!in) return Error{"--audio: cannot read " + o.audio + ": " + std::strerror(errno)};
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto decoded = decode_audio(bytes);
    if (!decoded.ok())
      return Error{"--audio: " + o.audio + " is not a sound file we can read: " + decoded.error().message};
    return std::optional<SoundTrack>(std::move(decoded).value());
  }
  if (animation.speech.empty()) return std::optional<SoundTrack>();
  auto sound = animation_sound(animation, synthesize_shared, recorded_sound(loaded));
  if (!sound.ok()) return sound.error();
  return std::optional<SoundTrack>(std::move(sound).value());
}

// "%04d" → 7 becomes "0007"; any other pattern text is kept.
Result<std::string> frame_file(const std::string& pattern, long index) {
  const size_t percent = pattern.find('%');
  if (percent == std::string::npos || pattern.find('%', percent + 1) != std::string::npos)
    return Error{"--out for frames needs exactly one %d-style field, e.g. frames/%04d.png"};
  size_t end = percent + 1;
  while (end < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[end]))) ++end;
  if (end >= pattern.size() || pattern[end] != 'd')
    return Error{"--out for frames needs exactly one %d-style field, e.g. frames/%04d.png"};
  char number[32];
  std::snprintf(number, sizeof number, ("%" + pattern.substr(percent + 1, end - percent) + "").c_str(), index);
  return pattern.substr(0, percent) + number + pattern.substr(end + 1);
}

// A progress bar with ETA on stderr, only when it is a terminal.
class Progress {
 public:
  explicit Progress(long total) : total_(total), shown_(::isatty(STDERR_FILENO) == 1) {}
  void update(long done) {
    if (!shown_) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double eta = done > 0 ? elapsed / double(done) * double(total_ - done) : 0.0;
    constexpr int kWidth = 30;
    const int filled = int(double(kWidth) * double(done) / double(total_));
    std::fprintf(stderr, "\r[%s%s] %ld/%ld frames, ETA %.0f s ", std::string(size_t(filled), '#').c_str(),
                 std::string(size_t(kWidth - filled), ' ').c_str(), done, total_, eta);
    if (done == total_) std::fprintf(stderr, "\n");
  }

 private:
  long total_;
  bool shown_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

int run_export(const ExportOptions& o) {
  if (o.out.empty())
    return fail("export: --out is required (anim.webm, anim.gif, face.glb or frames/%04d.png)", kExitUsage);
  if (has_extension(o.out, ".glb")) {
    // glTF keys are in seconds at the animation's own rate, and a glb carries no sound.
    if (o.fps > 0)
      return fail("export: --fps is for pictures and video; a glb keeps the animation's times", kExitUsage);
    if (!o.audio.empty()) return fail("export: --audio is for video (--out FILE.webm); a glb has no sound", kExitUsage);
    auto loaded = load_with_animation(o.file, o.frame.model);
    if (!loaded.ok()) return fail("export: " + loaded.error().message, kExitUsage);
    return export_gltf(*loaded, o);
  }
  if (o.rest_pose != "relaxed")
    return fail("export: --rest-pose is for glb (--out FILE.glb); pictures show the pose shown", kExitUsage);
  const auto format = image_format_from_path(o.out);
  const bool gif = format == ImageFormat::gif, webm = is_webm(o.out);
  if (!webm && (!format || (!gif && *format != ImageFormat::png && *format != ImageFormat::bmp)))
    return fail(
        "export: --out must be FILE.webm, FILE.gif, FILE.glb, or a frame pattern ending in .png or .bmp, got '" +
            o.out + "'",
        kExitUsage);
  if (!webm && !o.audio.empty())
    return fail("export: --audio is for video (--out FILE.webm); pictures have no sound", kExitUsage);
  if (!gif && !webm) {
    auto first = frame_file(o.out, 0);
    if (!first.ok()) return fail("export: " + first.error().message, kExitUsage);
    // An image sequence goes into its own directory: made when missing, as `mkdir -p` would.
    const std::filesystem::path directory = std::filesystem::path(*first).parent_path();
    std::error_code ec;
    if (!directory.empty() && !std::filesystem::is_directory(directory) &&
        !std::filesystem::create_directories(directory, ec))
      return fail("export: cannot create the directory " + directory.string() + ": " + ec.message());
  }
  auto loaded = load_with_animation(o.file, o.frame.model);
  if (!loaded.ok()) return fail("export: " + loaded.error().message, kExitUsage);
  return export_animation(*loaded, o);
}

// Renders `loaded.animation` as the options ask (the output's format already checked).
}  // namespace

int export_animation(const Loaded& loaded_animation, const ExportOptions& o) {
  const Loaded* loaded = &loaded_animation;
  const auto format = image_format_from_path(o.out);
  const bool gif = format == ImageFormat::gif, webm = is_webm(o.out);
  auto context = context_from(o.frame);
  if (!context.ok()) return fail("export: " + context.error().message, kExitUsage);
  const FaceModel& model = *loaded->model.model;
  auto parameters = base_parameters(o.frame, loaded->model);
  if (!parameters.ok()) return fail("export: " + parameters.error().message, kExitUsage);
  auto scene = webm ? scene_from(o.frame, model, false, "webm")
                    : scene_from(o.frame, model, image_format_keeps_alpha(*format), image_format_name(*format));
  if (!scene.ok()) return fail("export: " + scene.error().message, kExitUsage);

  const Animation& animation = loaded->animation;
  const double fps = o.fps > 0 ? o.fps : animation.fps;
  if (!(fps >= kMinFps && fps <= kMaxFps))
    return fail("export: --fps: value " + format_number(fps) + " is outside its range 1..120", kExitUsage);
  const double from = o.from, to = o.to < 0 ? animation.last_frame() : o.to;
  if (!std::isfinite(from) || !std::isfinite(to) || from < 0 || to < from)
    return fail("export: --from and --to must be frames with 0 ≤ from ≤ to, got " + format_number(from) + " and " +
                    format_number(to),
                kExitUsage);
  // Output frames step through the animation's frames at the ratio of the two frame rates.
  const FrameRange range{from, to, animation.fps / fps};
  const long count = long(range.count());
  if (count > kMaxExportFrames)
    return fail("export: " + std::to_string(count) + " frames is more than the " + std::to_string(kMaxExportFrames) +
                    " allowed",
                kExitUsage);

  const VideoOptions video{o.frame.width, o.frame.height, fps, o.crf, o.bitrate, o.speed};
  if (webm)
    if (const auto issues = video_option_issues(video); !issues.empty())
      return fail("export: --" + issues.front().first + ": " + issues.front().second, kExitUsage);
  std::optional<SoundTrack> sound;
  if (webm) {
    auto found = export_sound(*loaded, o);
    if (!found.ok()) return fail("export: " + found.error().message, kExitUsage);
    sound = std::move(found).value();
    // The video starts at --from: its sound does too.
    if (sound) sound = sound_from(*sound, from / animation.fps);
  }

  auto renderer = Renderer::create(loaded->model.model, *context);
  if (!renderer.ok()) return fail("export: " + renderer.error().message);

  Progress progress(count);
  GifWriter writer(o.frame.width, o.frame.height, fps);
  std::optional<WebmWriter> video_writer;
  if (webm) video_writer.emplace(video, std::move(sound));
  Status made = render_animation_frames(
      animation, model, *parameters, *scene, range,
      [&](const ParameterValues& values, const Scene& shown) {
        return (*renderer)->render_parameters(values, shown, o.frame.width, o.frame.height);
      },
      [&](size_t i, const Image& image) -> Status {
        if (webm) {
          if (Status s = video_writer->add(image); !s.ok()) return s;
        } else if (gif) {
          if (Status s = writer.add(image); !s.ok()) return s;
        } else {
          if (Status s = write_image(image, *frame_file(o.out, long(i))); !s.ok()) return s;
        }
        progress.update(long(i) + 1);
        return Status::success();
      });
  if (!made.ok()) return fail("export: " + made.error().message);
  if (gif || webm) {
    auto bytes = webm ? video_writer->finish() : writer.finish();
    if (!bytes.ok()) return fail("export: " + bytes.error().message);
    if (Status s = write_file(o.out, *bytes); !s.ok()) return fail("export: " + s.error().message);
    return wrote(o.command, o.out, std::to_string(count) + " frames");
  }
  return wrote(o.command, *frame_file(o.out, 0), std::to_string(count) + " frames, the first of them");
}

namespace {

void add_video_options(CLI::App& c, ExportOptions& o) {
  c.add_option("--audio", o.audio, "WebM: the sound track from this file (WAV, FLAC, Ogg, MP3…) instead of the speech")
      ->group("Video");
  c.add_option("--crf", o.crf,
               "WebM: constant quality, " + std::to_string(kMinCrf) + " (best) to " + std::to_string(kMaxCrf))
      ->capture_default_str()
      ->group("Video");
  c.add_option("--bitrate", o.bitrate, "WebM: a target bitrate in kbit/s instead of --crf")->group("Video");
  c.add_option("--speed", o.speed,
               "WebM: VP9 realtime speed, " + std::to_string(kMinVideoSpeed) + " (better) to " +
                   std::to_string(kMaxVideoSpeed) + " (faster)")
      ->capture_default_str()
      ->group("Video");
}

}  // namespace

Command add_export_command(CLI::App& app) {
  auto o = std::make_shared<ExportOptions>();
  CLI::App* c = app.add_subcommand("export",
                                   "Render an animation to a video with sound (WebM), an animated GIF or an image "
                                   "sequence, or write it as glTF (.glb)");
  c->add_option("file", o->file, "Animation file (JSON)")->required();
  c->add_option("--out", o->out,
                "anim.webm, anim.gif, face.glb, or a frame pattern such as frames/%04d.png or frames/%04d.bmp");
  c->add_option("--fps", o->fps, "Output frame rate (default: the animation's)");
  c->add_option("--from", o->from, "First frame (default 0)");
  c->add_option("--to", o->to, "Last frame (default: the last key frame)");
  c->add_option("--rest-pose", o->rest_pose,
                "glb: relaxed (the pose shown: an avatar's raised arms lowered) or file (the file's own rest)")
      ->capture_default_str();
  add_video_options(*c, *o);
  add_frame_options(*c, o->frame);
  return [o]() { return run_export(*o); };
}

}  // namespace mien::cli
