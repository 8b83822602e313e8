// mien sample, mien export, mien plot: the animation file's in-betweens as numbers, as
// pictures, and as curves.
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
#include "mien/animation.hpp"
#include "mien/arkit.hpp"

#include "mien/audio.hpp"
#include "mien/file_io.hpp"
#include "mien/gif_writer.hpp"
#include "mien/gltf_export.hpp"
#include "mien/image.hpp"
#include "mien/lipsync.hpp"
#include "mien/recorded_speech.hpp"
#include "mien/render.hpp"
#include "mien/speech.hpp"
#include "mien/webm_writer.hpp"

namespace mien::cli {
namespace {

// An export renders at most this many frames (a 40-minute clip at 120 fps).
constexpr long kMaxExportFrames = 288000;

}  // namespace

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

namespace {

// ---- sample ---------------------------------------------------------------------------------

struct SampleOptions {
  std::string file;
  double frame = 0.0;
};

int run_sample(const SampleOptions& o) {
  if (!std::isfinite(o.frame)) return fail("sample: --frame must be a finite number", kExitUsage);
  auto loaded = load_with_animation(o.file);
  if (!loaded.ok()) return fail("sample: " + loaded.error().message, kExitUsage);
  const FaceModel& model = *loaded->model.model;
  const Scene scene = default_scene(model);
  auto clip = AnimationClip::compile(loaded->animation, model, loaded->model.expressions.neutral().values, scene.light);
  if (!clip.ok()) return fail("sample: " + clip.error().message);
  const SampledFrame sampled = clip->sample(o.frame);
  nlohmann::json parameters = nlohmann::json::object();
  for (size_t i = 0; i < model.parameters.size(); ++i) parameters[model.parameters[i].name] = sampled.parameters[i];
  const auto& l = sampled.light;
  const nlohmann::json out = {
      {"frame", o.frame},
      {"parameters", parameters},
      {"light",
       {{"position", {l.position.x, l.position.y, l.position.z}}, {"color", {l.color.r, l.color.g, l.color.b}}}}};
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

// ---- export ---------------------------------------------------------------------------------

bool has_extension(const std::string& path, std::string_view wanted) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
  return extension == wanted;
}

bool is_webm(const std::string& path) {
  return has_extension(path, ".webm");
}

// The animation as a binary glTF: the head, its rig and the channels (mien/gltf_export.hpp).
int export_gltf(const Loaded& loaded, const ExportOptions& o) {
  auto parameters = base_parameters(o.frame, loaded.model);
  if (!parameters.ok()) return fail("export: " + parameters.error().message, kExitUsage);
  const double to = o.to < 0 ? loaded.animation.last_frame() : o.to;
  if (!std::isfinite(o.from) || !std::isfinite(to) || o.from < 0 || to < o.from)
    return fail("export: --from and --to must be frames with 0 ≤ from ≤ to, got " + format_number(o.from) + " and " +
                    format_number(to),
                kExitUsage);
  auto file = export_glb(*loaded.model.model, loaded.animation, *parameters, GlbOptions{o.from, to});
  if (!file.ok()) return fail("export: " + file.error().message);
  if (Status s = write_file(o.out, file->bytes); !s.ok()) return fail("export: " + s.error().message);
  // What each channel became, so nobody has to open the file to learn what is exact.
  for (const GlbChannel& c : file->channels)
    std::fprintf(stderr, "export: %s %s: %s, %zu keys (%s)\n", c.node.c_str(), c.path.c_str(), c.interpolation.c_str(),
                 c.keys, c.reason.c_str());
  return 0;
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
  const double step = animation.fps / fps;
  const long count = long(std::floor((to - from) / step + 1e-9)) + 1;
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

  auto clip = AnimationClip::compile(animation, model, *parameters, scene->light);
  if (!clip.ok()) return fail("export: " + clip.error().message);
  auto renderer = Renderer::create(loaded->model.model, *context);
  if (!renderer.ok()) return fail("export: " + renderer.error().message);

  Progress progress(count);
  // Frames go into the file as they are rendered: memory stays one frame, whatever the length.
  GifWriter writer(o.frame.width, o.frame.height, fps);
  std::optional<WebmWriter> video_writer;
  if (webm) video_writer.emplace(video, std::move(sound));
  SampledFrame sampled;
  sampled.parameters.resize(model.parameters.size());
  for (long i = 0; i < count; ++i) {
    clip->sample_into(from + double(i) * step, sampled);
    Scene shown = *scene;
    shown.light = sampled.light;
    auto image = (*renderer)->render_parameters(sampled.parameters, shown, o.frame.width, o.frame.height);
    if (!image.ok()) return fail("export: " + image.error().message);
    if (webm) {
      if (Status s = video_writer->add(*image); !s.ok()) return fail("export: " + s.error().message);
    } else if (gif) {
      if (Status s = writer.add(*image); !s.ok()) return fail("export: " + s.error().message);
    } else {
      const std::string file = *frame_file(o.out, i);
      if (Status s = write_image(*image, file); !s.ok()) return fail("export: " + s.error().message);
    }
    progress.update(i + 1);
  }
  if (gif || webm) {
    auto bytes = webm ? video_writer->finish() : writer.finish();
    if (!bytes.ok()) return fail("export: " + bytes.error().message);
    if (Status s = write_file(o.out, *bytes); !s.ok()) return fail("export: " + s.error().message);
  }
  return 0;
}

namespace {

// ---- plot -----------------------------------------------------------------------------------

struct PlotOptions {
  std::string file, parameter, out;
  bool compare = false;
  bool speech = false;
};

std::string svg_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.2f", v);
  return buffer;
}

std::string xml_escape(const std::string& text) {
  std::string out;
  for (char ch : text) {
    if (ch == '<')
      out += "&lt;";
    else if (ch == '>')
      out += "&gt;";
    else if (ch == '&')
      out += "&amp;";
    else if (ch == '"')
      out += "&quot;";
    else
      out += ch;
  }
  return out;
}

// A speech clip as a picture: its phonemes, its visemes, and the mouth parameters it moves (each
// as a fraction of its range) over the clip's frames, with the co-articulated keys marked.
Result<std::string> speech_plot(const Loaded& loaded) {
  const Animation& animation = loaded.animation;
  if (animation.speech.empty()) return Error{"the animation has no speech clip to plot"};
  const FaceModel& model = *loaded.model.model;
  const auto lipsync = LipSync::shared(model);
  if (!lipsync) return Error{"this face has no visemes"};
  const SpeechClip& clip = animation.speech.front();
  const ClipMouth mouth = lipsync->mouth(clip, animation.fps);
  auto compiled = AnimationClip::compile(animation, model, loaded.model.expressions.neutral().values, Light{});
  if (!compiled.ok()) return compiled.error();
  const double fps = animation.fps, x0 = clip.start_frame, x1 = std::max(clip.end_frame(fps), x0 + 1);
  constexpr double kWidth = 1000, kLeft = 90, kRight = 20, kTop = 40, kRow = 26, kCurves = 260, kBottom = 40;
  const double height = kTop + 2 * kRow + 10 + kCurves + kBottom;
  auto sx = [&](double frame) { return kLeft + (frame - x0) / (x1 - x0) * (kWidth - kLeft - kRight); };
  const double curve_top = kTop + 2 * kRow + 10;
  auto sy = [&](double fraction) { return curve_top + (1.0 - fraction) * kCurves; };
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << height
      << "\" viewBox=\"0 0 " << kWidth << " " << height << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  svg << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << kWidth / 2 << "\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">“"
      << xml_escape(clip.input.text) << "” (" << xml_escape(clip.input.voice) << ", " << format_number(clip.input.rate)
      << " wpm, " << format_number(fps) << " fps)</text>\n";
  auto row = [&](double y, const std::string& cls, double start, double end, const std::string& text,
                 const char* fill) {
    const double a = sx(x0 + start * fps), b = sx(x0 + end * fps);
    svg << "<rect class=\"" << cls << "\" x=\"" << svg_number(a) << "\" y=\"" << svg_number(y) << "\" width=\""
        << svg_number(std::max(0.5, b - a)) << "\" height=\"" << kRow - 4 << "\" fill=\"" << fill
        << "\" stroke=\"white\"/>\n";
    if (b - a > 7.0 * double(std::max<size_t>(1, text.size() / 2)))
      svg << "<text x=\"" << svg_number((a + b) / 2) << "\" y=\"" << svg_number(y + 15) << "\" text-anchor=\"middle\">"
          << xml_escape(text) << "</text>\n";
  };
  svg << "<text x=\"" << kLeft - 8 << "\" y=\"" << kTop + 15 << "\" text-anchor=\"end\">phonemes</text>\n";
  for (const TimedPhoneme& p : clip.phonemes)
    if (!p.symbol.empty()) row(kTop, "phoneme", p.start, p.end, p.symbol, "#e8e1f3");
  svg << "<text x=\"" << kLeft - 8 << "\" y=\"" << kTop + kRow + 15 << "\" text-anchor=\"end\">visemes</text>\n";
  for (const VisemeSpan& v : mouth.visemes)
    row(kTop + kRow, "viseme", v.start, v.end, v.viseme, v.viseme == "sil" ? "#f2f2f2" : "#d9ebf7");
  // Curves: each speech parameter's layered value, as a fraction of its range.
  svg << "<g stroke=\"#444\" fill=\"none\"><path d=\"M" << kLeft << " " << curve_top << " V" << curve_top + kCurves
      << " H" << kWidth - kRight << "\"/></g>\n";
  for (int t = 0; t <= 4; ++t) {
    const double f = x0 + (x1 - x0) * t / 4.0;
    svg << "<text x=\"" << svg_number(sx(f)) << "\" y=\"" << curve_top + kCurves + 16 << "\" text-anchor=\"middle\">"
        << svg_number(f) << "</text>\n";
    svg << "<path d=\"M" << kLeft << " " << svg_number(sy(t / 4.0)) << " H" << kWidth - kRight
        << "\" stroke=\"#eee\"/>\n";
    svg << "<text x=\"" << kLeft - 6 << "\" y=\"" << svg_number(sy(t / 4.0) + 4) << "\" text-anchor=\"end\">"
        << format_number(t / 4.0) << "</text>\n";
  }
  svg << "<text x=\"" << kWidth / 2 << "\" y=\"" << height - 8 << "\" text-anchor=\"middle\">frame (curves: "
      << "fraction of each parameter's range)</text>\n";
  const char* colors[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
  size_t c = 0;
  for (const MouthTrack& track : mouth.tracks) {
    const Parameter& p = model.parameters[track.parameter];
    auto fraction = [&](double v) { return (v - p.min) / (p.max - p.min); };
    const char* color = colors[c % std::size(colors)];
    svg << "<polyline class=\"curve\" data-parameter=\"" << p.name << "\" fill=\"none\" stroke=\"" << color
        << "\" stroke-width=\"1.8\" points=\"";
    constexpr int kSamples = 800;
    for (int s = 0; s <= kSamples; ++s) {
      const double f = x0 + (x1 - x0) * s / kSamples;
      svg << svg_number(sx(f)) << "," << svg_number(sy(fraction(compiled->sample(f).parameters[track.parameter])))
          << " ";
    }
    svg << "\"/>\n";
    for (const Key& k : track.keys)
      svg << "<circle cx=\"" << svg_number(sx(k.frame)) << "\" cy=\"" << svg_number(sy(fraction(k.value)))
          << "\" r=\"2\" fill=\"" << color << "\"/>\n";
    svg << "<text x=\"" << kWidth - kRight - 4 << "\" y=\"" << curve_top + 12 * double(c + 1)
        << "\" text-anchor=\"end\" fill=\"" << color << "\">" << p.name << "</text>\n";
    ++c;
  }
  svg << "</svg>\n";
  return svg.str();
}

int run_plot(const PlotOptions& o) {
  if (o.out.empty()) return fail("plot: --out FILE.svg is required", kExitUsage);
  if (!o.speech && o.parameter.empty()) return fail("plot: --parameter NAME (or --speech) is required", kExitUsage);
  auto loaded = load_with_animation(o.file);
  if (!loaded.ok()) return fail("plot: " + loaded.error().message, kExitUsage);
  if (o.speech) {
    auto text = speech_plot(*loaded);
    if (!text.ok()) return fail("plot: " + text.error().message, kExitUsage);
    if (Status s =
            write_file(o.out, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text->data()), text->size()));
        !s.ok())
      return fail("plot: " + s.error().message);
    return 0;
  }
  const FaceModel& model = *loaded->model.model;
  const int index = model.find_parameter(o.parameter);
  if (index < 0) return fail("plot: --parameter: unknown parameter '" + o.parameter + "'", kExitUsage);
  const Parameter& parameter = model.parameters[size_t(index)];
  const Animation& animation = loaded->animation;

  // The curves to draw: the track as the file interpolates it, or every kind.
  struct Curve {
    std::string label;
    Interpolation interpolation;
    double tension;
    const char* color;
  };
  auto clip = AnimationClip::compile(animation, model, loaded->model.expressions.neutral().values, Light{});
  if (!clip.ok()) return fail("plot: " + clip.error().message);
  const TrackCurve track = clip->curve_of(size_t(index));
  auto label_of = [&](Interpolation kind) {
    std::string label(interpolation_name(kind));
    if (kind == Interpolation::cardinal || kind == Interpolation::cardinal_hold)
      label += " (tension " + format_number(track.tension) + ")";
    return label;
  };
  std::vector<Curve> curves;
  if (o.compare) {
    const char* colors[] = {"#8c8c8c", "#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#ff7f0e"};
    int c = 0;
    for (Interpolation kind : {Interpolation::step, Interpolation::linear, Interpolation::bspline,
                               Interpolation::cardinal, Interpolation::cardinal_hold, Interpolation::monotone})
      curves.push_back({label_of(kind), kind, track.tension, colors[c++]});
  } else {
    curves.push_back(
        {std::string(interpolation_name(track.interpolation)), track.interpolation, track.tension, "#1f77b4"});
  }
  const std::vector<Key>& keys = clip->keys_of(size_t(index));
  const double first = keys.empty() ? 0.0 : keys.front().frame;
  const double last = keys.empty() ? std::max(1.0, animation.last_frame()) : std::max(keys.back().frame, first + 1.0);
  const double pad = 0.05 * (last - first);
  const double x0 = std::max(0.0, first - pad), x1 = last + pad;

  constexpr double kWidth = 800, kHeight = 400, kLeft = 60, kRight = 20, kTop = 30, kBottom = 50;
  auto sx = [&](double f) { return kLeft + (f - x0) / (x1 - x0) * (kWidth - kLeft - kRight); };
  auto sy = [&](double v) {
    return kTop + (1.0 - (v - parameter.min) / (parameter.max - parameter.min)) * (kHeight - kTop - kBottom);
  };
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << kHeight
      << "\" viewBox=\"0 0 " << kWidth << " " << kHeight << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  svg << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << kWidth / 2 << "\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">" << parameter.name << " ("
      << parameter.label << ")</text>\n";
  // Axes with five ticks each.
  svg << "<g stroke=\"#444\" fill=\"none\"><path d=\"M" << kLeft << " " << kTop << " V" << kHeight - kBottom << " H"
      << kWidth - kRight << "\"/></g>\n";
  for (int t = 0; t <= 4; ++t) {
    const double f = x0 + (x1 - x0) * t / 4.0, v = parameter.min + (parameter.max - parameter.min) * t / 4.0;
    svg << "<text x=\"" << svg_number(sx(f)) << "\" y=\"" << kHeight - kBottom + 18 << "\" text-anchor=\"middle\">"
        << svg_number(f) << "</text>\n";
    svg << "<text x=\"" << kLeft - 6 << "\" y=\"" << svg_number(sy(v) + 4) << "\" text-anchor=\"end\">"
        << format_number(std::round(v * 1000) / 1000) << "</text>\n";
    svg << "<path d=\"M" << kLeft << " " << svg_number(sy(v)) << " H" << kWidth - kRight << "\" stroke=\"#eee\"/>\n";
  }
  svg << "<text x=\"" << kWidth / 2 << "\" y=\"" << kHeight - 12 << "\" text-anchor=\"middle\">frame</text>\n";
  for (size_t c = 0; c < curves.size(); ++c) {
    const TrackCurve curve{keys, curves[c].interpolation, curves[c].tension, track.hold_tolerance};
    svg << "<polyline class=\"curve\" data-interpolation=\"" << interpolation_name(curves[c].interpolation)
        << "\" fill=\"none\" stroke=\"" << curves[c].color << "\" stroke-width=\"2\" points=\"";
    constexpr int kSamples = 600;
    for (int s = 0; s <= kSamples; ++s) {
      const double f = x0 + (x1 - x0) * s / kSamples;
      const double v = keys.empty() ? clip->sample(f).parameters[size_t(index)]
                                    : std::clamp(curve.sample(f), parameter.min, parameter.max);
      svg << svg_number(sx(f)) << "," << svg_number(sy(v)) << " ";
    }
    svg << "\"/>\n";
    svg << "<text x=\"" << kWidth - kRight - 4 << "\" y=\"" << kTop + 14 * double(c + 1)
        << "\" text-anchor=\"end\" fill=\"" << curves[c].color << "\">" << curves[c].label << "</text>\n";
  }
  for (const Key& k : keys)
    svg << "<circle class=\"key\" cx=\"" << svg_number(sx(k.frame)) << "\" cy=\"" << svg_number(sy(k.value))
        << "\" r=\"4\" fill=\"black\"/>\n";
  svg << "</svg>\n";
  const std::string text = svg.str();
  if (Status s =
          write_file(o.out, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
      !s.ok())
    return fail("plot: " + s.error().message);
  return 0;
}

}  // namespace

Command add_sample_command(CLI::App& app) {
  auto o = std::make_shared<SampleOptions>();
  CLI::App* c = app.add_subcommand("sample", "Print an animation's sampled parameters at one frame as JSON");
  c->add_option("file", o->file, "Animation file (JSON)")->required();
  c->add_option("--frame", o->frame, "The frame to sample (a real number)")->required();
  return [o]() { return run_sample(*o); };
}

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
  add_video_options(*c, *o);
  add_frame_options(*c, o->frame);
  return [o]() { return run_export(*o); };
}

// ---- import ---------------------------------------------------------------------------------

namespace {

struct ImportOptions {
  std::string file, out;
  double fps = 0.0;
};

// The bytes a take may have: kMaxTakeRows rows of 63 numbers, with room.
constexpr size_t kMaxTakeBytes = size_t(16) << 20;

int run_import(const ImportOptions& o) {
  if (o.out.empty()) return fail("import: --out is required (anim.json)", kExitUsage);
  if (o.fps != 0 && !(o.fps >= kMinFps && o.fps <= kMaxFps))
    return fail("import: --fps: value " + format_number(o.fps) + " is outside its range 1..120", kExitUsage);
  auto model = load_default_model();
  if (!model.ok()) return fail("import: " + model.error().message);
  const auto mapping = ArkitMapping::shared(*model->model);
  if (!mapping) return fail("import: the model has no ARKit mapping");
  auto bytes = read_bytes(o.file, kMaxTakeBytes);
  if (!bytes.ok()) return fail("import: " + bytes.error().message, kExitUsage);
  InputIssues issues;
  auto take = parse_live_link_csv({reinterpret_cast<const char*>(bytes->data()), bytes->size()}, issues, o.fps);
  if (!take.ok()) {
    for (const InputIssue& issue : issues)
      std::fprintf(stderr, "mien: import: %s: %s%s\n", o.file.c_str(),
                   issue.pointer.empty() ? "" : (issue.pointer + ": ").c_str(), issue.message.c_str());
    return kExitUsage;
  }
  TakeFit fit;
  auto animation = animation_from_take(*model->model, *mapping, *take, model->expressions.neutral().values, fit);
  if (!animation.ok()) return fail("import: " + animation.error().message);
  if (Status s = save_animation(*animation, o.out); !s.ok()) return fail("import: " + s.error().message);
  std::fprintf(
      stderr, "import: %zu key frames at %s fps; ARKit weights fitted with RMS error %.4f, worst %.4f (%s at %.2f s)\n",
      fit.frames, format_number(take->fps).c_str(), fit.rms, fit.worst,
      fit.worst_shape.empty() ? "-" : fit.worst_shape.c_str(), fit.worst_time);
  if (!take->ignored_columns.empty()) {
    std::string names;
    for (const std::string& c : take->ignored_columns) names += (names.empty() ? "" : ", ") + c;
    std::fprintf(stderr, "import: columns not read: %s\n", names.c_str());
  }
  return 0;
}

}  // namespace

Command add_import_command(CLI::App& app) {
  auto o = std::make_shared<ImportOptions>();
  CLI::App* c = app.add_subcommand(
      "import", "Turn a Live Link Face CSV (ARKit blendshape weights per frame) into an animation file");
  c->add_option("file", o->file, "The take (.csv)")->required();
  c->add_option("--out", o->out, "Animation file to write (JSON)");
  c->add_option("--fps", o->fps, "The take's frame rate (default: read from its timecodes)");
  return [o]() { return run_import(*o); };
}

Command add_plot_command(CLI::App& app) {
  auto o = std::make_shared<PlotOptions>();
  CLI::App* c = app.add_subcommand("plot", "Plot one parameter's curve (SVG), keys marked");
  c->add_option("file", o->file, "Animation file (JSON)")->required();
  c->add_option("--parameter", o->parameter, "The parameter to plot");
  c->add_flag("--compare", o->compare, "Overlay every interpolation method");
  c->add_flag("--speech", o->speech, "Plot the first speech clip: phonemes, visemes and mouth curves");
  c->add_option("--out", o->out, "Output file (.svg)");
  return [o]() { return run_plot(*o); };
}

}  // namespace mien::cli
