// contact_sheet: renders the default head with Mien's own renderer — every mode, every
// expression, and every parameter at its minimum and maximum — into one labelled PNG; with
// --visemes, every viseme's mouth, from the front and from three-quarters; with --rotations,
// the head turns' extremes and their combinations from the front, three-quarters, the side and
// below the chin; with --turntable, a GIF of the camera going once around the head; with
// --speaker, frames across a question and its answer as the speaker's behaviour moves the face,
// and beside it (OUTPUT with .svg) a plot of the sentence's pitch, stress and accents with the
// brows and head over them; with --close-up, every viseme and expression framed on the face,
// from the front and three-quarters, each rendered at 1024² and shown at CELL_SIZE.
// Expressions, visemes and the parameters that do not turn the head are framed on the face; the
// modes and the head turns on the bust.
//
//   contact_sheet OUTPUT.png [CELL_SIZE]
//   contact_sheet --visemes OUTPUT.png [CELL_SIZE]
//   contact_sheet --rotations OUTPUT.png [CELL_SIZE]
//   contact_sheet --turntable OUTPUT.gif [SIZE]
//   contact_sheet --speaker OUTPUT.png [CELL_SIZE]
//   contact_sheet --close-up OUTPUT.png [CELL_SIZE]
//
// docs/model.md shows the first (docs/contact-sheet.png), the rotations (docs/rotations.png)
// and the turntable (docs/turntable.gif) and the close-up sheet (docs/close-up.png); docs/speech.md
// the visemes (docs/visemes.png) and the speaker (docs/speech/speaker.png, speaker.svg).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <glm/trigonometric.hpp>

#include "mien/animation/animation.hpp"
#include "mien/base/file_io.hpp"
#include "mien/media/gif_writer.hpp"
#include "mien/media/image.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/expressions.hpp"
#include "mien/render/render.hpp"
#include "mien/speech/prosody.hpp"

namespace {

using namespace mien;

// From Debian's fonts-dejavu-core (installed by script/bootstrap).
constexpr const char* kFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

struct Cell {
  std::string label;
  ParameterValues values;
  RenderMode mode;
  CameraView camera{};
  // Zoomed cells show the part of a frame `zoom` times the cell's size centred on where the
  // named surface's middle falls.
  float zoom = 1.0f;
  std::string focus;
  int render_size = 0;  // > 0: rendered at this size and resized to the cell
};

constexpr float kMouthZoom = 1.8f;  // on the face framing
constexpr int kCloseUpSize = 1024;
constexpr double kThreeQuarterYaw = 35.0;

// The views of the rotations sheet: front, three-quarters, the side, and below the chin.
struct View {
  const char* name;
  CameraView camera;
};
constexpr View kViews[] = {{"front", {0, 0}}, {"3/4", {35, 0}}, {"side", {90, 0}}, {"below", {0, -40}}};
constexpr CameraView kFace{0, 0, Framing::face};
// The turntable: frames per turn and per second.
constexpr int kTurntableFrames = 48;
constexpr double kTurntableFps = 16;

// Where the middle of a surface falls in a frame of this size, in pixels from the top left.
glm::vec2 focus_in_frame(const Renderer& renderer, const FaceModel& model, const Cell& cell, int size) {
  const Surface& s = model.surfaces[size_t(model.find_surface(cell.focus))];
  auto mesh = deform(model, cell.values);
  glm::vec3 sum(0.0f);
  for (uint32_t v = s.first_vertex; v < s.first_vertex + s.vertex_count; ++v) sum += mesh->positions[v];
  const glm::vec4 clip = renderer.view_projection(size, size, cell.camera) * glm::vec4(sum / float(s.vertex_count), 1);
  return {(clip.x / clip.w * 0.5f + 0.5f) * float(size), (0.5f - clip.y / clip.w * 0.5f) * float(size)};
}

// The speaker's sheet and plot: a question and its answer, said with the behaviour on.
constexpr const char* kSpeakerText = "Do you know the way to the old bridge? It is just past the station, on the left.";
constexpr double kSpeakerFps = 25.0;

struct Spoken {
  Synthesis synthesis;
  Animation animation;
  PitchTrack pitch;
};

Result<Spoken> speaker_animation() {
  SpeechInput input;
  input.text = kSpeakerText;
  auto synthesis = SpeechEngine::instance().synthesize(input);
  if (!synthesis.ok()) return synthesis.error();
  auto pitch = measure_pitch(synthesis->samples, kSpeechSampleRate);
  if (!pitch.ok()) return pitch.error();
  Spoken out{*synthesis, {}, *pitch};
  out.animation.fps = kSpeakerFps;
  SpeechClip clip;
  clip.id = "question-and-answer";
  clip.input = input;
  clip.duration = synthesis->duration;
  clip.phonemes = synthesis->phonemes;
  clip.prosody = synthesis_prosody(input, *synthesis);
  out.animation.speech.push_back(clip);
  return out;
}

// The word being said at `t` seconds ("" between words).
std::string word_at(const Synthesis& s, double t) {
  std::string word;
  for (const TimedWord& w : s.words)
    if (w.start <= t) word = w.text;
  for (const TimedPhoneme& p : s.phonemes)
    if (p.start <= t && t < p.end && p.symbol.empty()) return "(pause)";
  return word;
}

// The plot, as SVG: pitch in semitones about its median with stressed syllables and accents
// marked, then the brows, then the head's three angles, then the lids and the gaze, on one time
// axis.
std::string speaker_plot(const Spoken& spoken, const AnimationClip& clip, const FaceModel& model) {
  const double seconds = spoken.synthesis.duration + 0.5;
  const double width = 960, left = 20, right = 20, lane = 120, gap = 22;
  const char* lanes[] = {"pitch (semitones)", "eyebrow", "head (degrees)", "eyelid, gaze"};
  const double height = 4 * (lane + gap) + 50;
  auto x_of = [&](double t) { return left + (width - left - right) * t / seconds; };
  std::ostringstream svg;
  svg.setf(std::ios::fixed);
  svg.precision(1);
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" font-family=\"DejaVu Sans, sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
         "fill=\"white\"/>\n";
  auto lane_top = [&](int k) { return 10 + k * (lane + gap); };
  for (int k = 0; k < 4; ++k) {
    svg << "<rect x=\"" << left << "\" y=\"" << lane_top(k) << "\" width=\"" << width - left - right << "\" height=\""
        << lane << "\" fill=\"#f6f6f6\" stroke=\"#ccc\"/>\n";
    svg << "<text x=\"" << left + 6 << "\" y=\"" << lane_top(k) + 14 << "\" font-weight=\"bold\">" << lanes[k]
        << "</text>\n";
  }
  auto polyline = [&](int k, double low, double high, const std::vector<std::pair<double, double>>& points,
                      const char* colour) {
    svg << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.6\" points=\"";
    for (const auto& [t, v] : points)
      svg << x_of(t) << "," << lane_top(k) + lane * (1.0 - (std::clamp(v, low, high) - low) / (high - low)) << " ";
    svg << "\"/>\n";
  };
  // Words along the top lane, stress and accents as marks.
  for (const TimedWord& w : spoken.synthesis.words)
    svg << "<text x=\"" << x_of(w.start) << "\" y=\"" << lane_top(0) + lane - 4 << "\" fill=\"#555\">" << w.text
        << "</text>\n";
  for (const ProsodyEvent& e : spoken.animation.speech[0].prosody) {
    const char* colour = e.kind == ProsodyKind::stress   ? "#d62728"
                         : e.kind == ProsodyKind::accent ? "#ff7f0e"
                         : e.kind == ProsodyKind::phrase ? "#999"
                                                         : "#9467bd";
    svg << "<rect x=\"" << x_of(e.start) << "\" y=\"" << lane_top(0) << "\" width=\""
        << std::max(1.5, x_of(e.end) - x_of(e.start)) << "\" height=\"" << lane << "\" fill=\"" << colour
        << "\" opacity=\"" << (e.kind == ProsodyKind::phrase ? 0.15 : 0.25) << "\"/>\n";
  }
  std::vector<float> voiced;
  for (float f : spoken.pitch.f0)
    if (f > 0) voiced.push_back(f);
  std::nth_element(voiced.begin(), voiced.begin() + long(voiced.size() / 2), voiced.end());
  const double median = voiced.empty() ? 100.0 : voiced[voiced.size() / 2];
  std::vector<std::pair<double, double>> run;
  auto flush = [&] {
    if (run.size() > 1) polyline(0, -6, 6, run, "#1f77b4");
    run.clear();
  };
  for (size_t i = 0; i < spoken.pitch.size(); ++i) {
    const double st = spoken.pitch.f0[i] > 0 ? 12.0 * std::log2(spoken.pitch.f0[i] / median) : NAN;
    // (unvoiced, or a jump no voice makes in 10 ms: the tracker's octave error, a gap)
    if (std::isnan(st) || (!run.empty() && std::abs(st - run.back().second) > 4.0)) flush();
    if (!std::isnan(st)) run.emplace_back(spoken.pitch.time(i), st);
  }
  flush();
  // The face, sampled every 10 ms.
  const auto index = [&](const char* name) { return size_t(model.find_parameter(name)); };
  std::vector<std::pair<double, double>> brow, x, y, z, lid, gaze;
  SampledFrame frame;
  frame.parameters.resize(model.parameters.size());
  for (double t = 0; t <= seconds; t += 0.01) {
    clip.sample_into(t * kSpeakerFps, frame);
    brow.emplace_back(t, frame.parameters[index("eyebrow")]);
    x.emplace_back(t, frame.parameters[index("xangle")]);
    y.emplace_back(t, frame.parameters[index("yangle")]);
    z.emplace_back(t, frame.parameters[index("zangle")]);
    lid.emplace_back(t, frame.parameters[index("eyelid")]);
    gaze.emplace_back(t, 0.5 + frame.parameters[index("gazewidth")]);
  }
  polyline(1, -0.1, 0.8, brow, "#2ca02c");
  polyline(2, -10, 10, x, "#d62728");
  polyline(2, -10, 10, y, "#1f77b4");
  polyline(2, -10, 10, z, "#9467bd");
  polyline(3, 0, 1, lid, "#333");
  polyline(3, 0, 1, gaze, "#ff7f0e");
  svg << "<text x=\"" << left << "\" y=\"" << height - 22
      << "\">Pitch (blue) with stressed syllables (red), pitch accents (orange), pauses (grey) and the question's "
         "rise (purple).</text>\n<text x=\""
      << left << "\" y=\"" << height - 6
      << "\">Head: nod xangle (red, down negative), turn yangle (blue), tilt zangle (purple). Eyelid (black), "
         "gazewidth + 0.5 (orange).</text>\n";
  for (int second = 0; second <= int(seconds); ++second)
    svg << "<text x=\"" << x_of(second) << "\" y=\"" << lane_top(3) + lane + 14 << "\" text-anchor=\"middle\">"
        << second << " s</text>\n";
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  const std::string kind = !args.empty() && args[0].rfind("--", 0) == 0 ? args[0] : "";
  if (!kind.empty()) args.erase(args.begin());
  const bool visemes = kind == "--visemes", rotations = kind == "--rotations", turntable = kind == "--turntable",
             speaker = kind == "--speaker", close_up = kind == "--close-up";
  if (args.empty() || args.size() > 2 || !(kind.empty() || visemes || rotations || turntable || speaker || close_up)) {
    std::fprintf(stderr,
                 "usage: contact_sheet [--visemes | --rotations | --turntable | --speaker | --close-up] OUTPUT "
                 "[CELL_SIZE]\n");
    return 2;
  }
  const std::string output = args[0];
  const int cell = args.size() == 2 ? std::stoi(args[1]) : 200;
  auto model = FaceModel::load(default_face_path());
  if (!model.ok()) return std::fprintf(stderr, "%s\n", model.error().message.c_str()), 1;
  auto library = ExpressionLibrary::load(default_expressions_path(), **model);
  if (!library.ok()) return std::fprintf(stderr, "%s\n", library.error().message.c_str()), 1;
  auto renderer = Renderer::create(*model);
  if (!renderer.ok()) return std::fprintf(stderr, "%s\n", renderer.error().message.c_str()), 1;

  std::vector<Cell> cells;
  const ParameterValues neutral = library->neutral().values;
  if (turntable) {
    GifWriter gif(cell, cell, kTurntableFps);
    Scene scene = default_scene(**model);
    scene.mode = RenderMode::textured;
    for (int f = 0; f < kTurntableFrames; ++f) {
      // Azimuths in −180..180, starting from the front.
      const float azimuth = std::remainder(360.0f * float(f) / kTurntableFrames, 360.0f);
      scene.camera = {azimuth, 0.0f};
      // The light goes round with the camera, from its upper right, so no side is left dark.
      const float a = glm::radians(azimuth + 25.0f);
      scene.light.position = glm::vec3(70.0f * std::sin(a), 30.0f, 70.0f * std::cos(a));
      auto image = (*renderer)->render_parameters(neutral, scene, cell, cell);
      if (!image.ok()) return std::fprintf(stderr, "%s\n", image.error().message.c_str()), 1;
      if (Status s = gif.add(*image); !s.ok()) return std::fprintf(stderr, "%s\n", s.error().message.c_str()), 1;
    }
    auto bytes = gif.finish();
    if (!bytes.ok()) return std::fprintf(stderr, "%s\n", bytes.error().message.c_str()), 1;
    if (Status s = write_file(output, *bytes); !s.ok())
      return std::fprintf(stderr, "%s\n", s.error().message.c_str()), 1;
    std::printf("wrote %s: %d frames\n", output.c_str(), kTurntableFrames);
    return 0;
  }
  if (rotations) {
    struct Pose {
      const char* label;
      double x, y, z;
    };
    const Pose poses[] = {{"rest", 0, 0, 0},         {"xangle -30", -30, 0, 0},      {"xangle 30", 30, 0, 0},
                          {"yangle -45", 0, -45, 0}, {"yangle 45", 0, 45, 0},        {"zangle -30", 0, 0, -30},
                          {"zangle 30", 0, 0, 30},   {"-30 -45 -30", -30, -45, -30}, {"30 45 30", 30, 45, 30}};
    for (const View& view : kViews)
      for (const Pose& pose : poses) {
        ParameterValues values = neutral;
        values[size_t((*model)->find_parameter("xangle"))] = pose.x;
        values[size_t((*model)->find_parameter("yangle"))] = pose.y;
        values[size_t((*model)->find_parameter("zangle"))] = pose.z;
        cells.push_back({std::string(view.name) + ": " + pose.label, values, RenderMode::smooth, view.camera});
      }
  }
  if (visemes) {
    auto loaded = ExpressionLibrary::load_visemes(default_visemes_path(), **model);
    if (!loaded.ok()) return std::fprintf(stderr, "%s\n", loaded.error().message.c_str()), 1;
    const int yangle = (*model)->find_parameter("yangle");
    for (const Expression& v : loaded->expressions()) {
      cells.push_back({v.name, v.values, RenderMode::textured, kFace, kMouthZoom, "lips"});
      ParameterValues turned = v.values;
      turned[size_t(yangle)] = kThreeQuarterYaw;
      cells.push_back({v.name + " (3/4)", turned, RenderMode::textured, kFace, kMouthZoom, "lips"});
    }
  }
  if (close_up) {
    auto loaded = ExpressionLibrary::load_visemes(default_visemes_path(), **model);
    if (!loaded.ok()) return std::fprintf(stderr, "%s\n", loaded.error().message.c_str()), 1;
    // Three-quarters by the camera, so that the face stays framed as it is from the front.
    const CameraView three_quarters{float(kThreeQuarterYaw), 0, Framing::face};
    for (const auto* set : {&library.value(), &loaded.value()})
      for (const Expression& e : set->expressions()) {
        const std::string name = set == &library.value() ? e.name : "viseme " + e.name;
        cells.push_back({name, e.values, RenderMode::textured, kFace, 1.0f, "", kCloseUpSize});
        cells.push_back({name + " (3/4)", e.values, RenderMode::textured, three_quarters, 1.0f, "", kCloseUpSize});
      }
  }
  if (speaker) {
    auto spoken = speaker_animation();
    if (!spoken.ok()) return std::fprintf(stderr, "%s\n", spoken.error().message.c_str()), 1;
    auto clip = AnimationClip::compile(spoken->animation, **model, neutral, Light{});
    if (!clip.ok()) return std::fprintf(stderr, "%s\n", clip.error().message.c_str()), 1;
    // Sixteen frames across the question and the answer.
    const double seconds = spoken->synthesis.duration;
    for (int k = 0; k < 16; ++k) {
      const double t = seconds * (k + 0.5) / 16.0;
      char label[96];
      std::snprintf(label, sizeof label, "%.2f s %s", t, word_at(spoken->synthesis, t).c_str());
      cells.push_back({label, clip->sample(t * kSpeakerFps).parameters, RenderMode::textured});
    }
    const std::string plot = output.substr(0, output.rfind('.')) + ".svg";
    std::ofstream(plot) << speaker_plot(*spoken, *clip, **model);
    std::printf("wrote %s\n", plot.c_str());
  }
  const bool everything = !visemes && !rotations && !speaker && !close_up;
  for (RenderMode mode : {RenderMode::wireframe, RenderMode::flat, RenderMode::smooth, RenderMode::textured})
    if (everything) cells.push_back({std::string(render_mode_name(mode)), neutral, mode});
  for (const Expression& e : library->expressions())
    if (everything && e.name != "neutral") cells.push_back({e.name, e.values, RenderMode::textured, kFace});
  const std::vector<size_t> head_turns = (*model)->head_turning_parameters();
  for (size_t i = 0; i < (*model)->parameters.size() && everything; ++i) {
    const Parameter& p = (*model)->parameters[i];
    // A head turn is shown on the bust (the face framing does not follow the head).
    const bool turns = std::find(head_turns.begin(), head_turns.end(), i) != head_turns.end();
    for (double value : {p.min, p.max}) {
      if (value == p.default_value) continue;
      ParameterValues values = neutral;
      values[i] = value;
      cells.push_back({p.name + " " + format_number(value), values, RenderMode::smooth, turns ? CameraView{} : kFace});
    }
  }

  const int kColumns = visemes ? 6 : rotations ? 9 : 8;  // (the speaker's: 8, two rows)
  const int label_height = cell / 9 + 4;
  const int rows = int((cells.size() + kColumns - 1) / kColumns);
  const int width = kColumns * cell, height = rows * (cell + label_height);
  OIIO::ImageBuf sheet(OIIO::ImageSpec(width, height, 4, OIIO::TypeDesc::UINT8));
  const float background[4] = {0.16f, 0.17f, 0.19f, 1.0f};
  OIIO::ImageBufAlgo::fill(sheet, background);
  const Scene base = default_scene(**model);
  for (size_t k = 0; k < cells.size(); ++k) {
    Scene scene = base;
    scene.mode = cells[k].mode;
    scene.camera = cells[k].camera;
    // Seen from below, the light comes from below too, so the underside is not in shadow.
    if (scene.camera.elevation < 0) scene.light.position.y = -scene.light.position.y;
    const int rendered = cells[k].render_size > 0 ? cells[k].render_size : int(float(cell) * cells[k].zoom);
    auto image = (*renderer)->render_parameters(cells[k].values, scene, rendered, rendered);
    if (!image.ok()) return std::fprintf(stderr, "%s\n", image.error().message.c_str()), 1;
    const int x0 = int(k % kColumns) * cell, y0 = int(k / kColumns) * (cell + label_height);
    OIIO::ImageBuf frame(OIIO::ImageSpec(rendered, rendered, 4, OIIO::TypeDesc::UINT8),
                         const_cast<uint8_t*>(image->rgba.data()));
    // A close-up rendered larger than its cell is resized to it (filtered: the cell shows the
    // 1024² picture's detail, not a smaller picture's aliasing).
    const int size = cells[k].render_size > 0 ? cell : rendered;
    if (cells[k].render_size > 0) frame = OIIO::ImageBufAlgo::resize(frame, "", 0.0f, OIIO::ROI(0, cell, 0, cell));
    int cx = 0, cy = 0;
    if (!cells[k].focus.empty()) {
      const glm::vec2 focus = focus_in_frame(**renderer, **model, cells[k], size);
      cx = std::clamp(int(focus.x) - cell / 2, 0, size - cell);
      cy = std::clamp(int(focus.y) - cell / 2, 0, size - cell);
    }
    const OIIO::ImageBuf tile = OIIO::ImageBufAlgo::cut(frame, OIIO::ROI(cx, cx + cell, cy, cy + cell));
    OIIO::ImageBufAlgo::paste(sheet, x0, y0 + label_height, 0, 0, tile);
    const float white[4] = {0.92f, 0.92f, 0.92f, 1.0f};
    if (!OIIO::ImageBufAlgo::render_text(sheet, x0 + cell / 2, y0 + label_height - 4, cells[k].label, label_height - 6,
                                         kFont, white, OIIO::ImageBufAlgo::TextAlignX::Center))
      return std::fprintf(stderr, "contact_sheet: %s\n", sheet.geterror().c_str()), 1;
  }
  Image out{width, height, std::vector<uint8_t>(size_t(width) * size_t(height) * 4)};
  sheet.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::UINT8, out.rgba.data());
  if (Status s = write_image(out, output); !s.ok()) return std::fprintf(stderr, "%s\n", s.error().message.c_str()), 1;
  std::printf("wrote %s: %zu cells\n", output.c_str(), cells.size());
  return 0;
}
