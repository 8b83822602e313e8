// contact_sheet: renders the default head with Mien's own renderer — every mode, every
// expression, and every parameter at its minimum and maximum — into one labelled PNG; with
// --visemes, every viseme's mouth, from the front and from three-quarters; with --rotations,
// the head turns' extremes and their combinations from the front, three-quarters, the side and
// below the chin; with --turntable, a GIF of the camera going once around the head.
//
//   contact_sheet OUTPUT.png [CELL_SIZE]
//   contact_sheet --visemes OUTPUT.png [CELL_SIZE]
//   contact_sheet --rotations OUTPUT.png [CELL_SIZE]
//   contact_sheet --turntable OUTPUT.gif [SIZE]
//
// docs/model.md shows the first (docs/contact-sheet.png), the rotations (docs/rotations.png)
// and the turntable (docs/turntable.gif); docs/speech.md the visemes (docs/visemes.png).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <glm/trigonometric.hpp>

#include "mien/base/file_io.hpp"
#include "mien/media/gif_writer.hpp"
#include "mien/media/image.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/expressions.hpp"
#include "mien/render/render.hpp"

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
};

constexpr float kMouthZoom = 3.0f;
constexpr double kThreeQuarterYaw = 35.0;

// The views of the rotations sheet: front, three-quarters, the side, and below the chin.
struct View {
  const char* name;
  CameraView camera;
};
constexpr View kViews[] = {{"front", {0, 0}}, {"3/4", {35, 0}}, {"side", {90, 0}}, {"below", {0, -40}}};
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

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  const std::string kind = !args.empty() && args[0].rfind("--", 0) == 0 ? args[0] : "";
  if (!kind.empty()) args.erase(args.begin());
  const bool visemes = kind == "--visemes", rotations = kind == "--rotations", turntable = kind == "--turntable";
  if (args.empty() || args.size() > 2 || !(kind.empty() || visemes || rotations || turntable)) {
    std::fprintf(stderr, "usage: contact_sheet [--visemes | --rotations | --turntable] OUTPUT [CELL_SIZE]\n");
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
      cells.push_back({v.name, v.values, RenderMode::textured, {}, kMouthZoom, "lips"});
      ParameterValues turned = v.values;
      turned[size_t(yangle)] = kThreeQuarterYaw;
      cells.push_back({v.name + " (3/4)", turned, RenderMode::textured, {}, kMouthZoom, "lips"});
    }
  }
  const bool everything = !visemes && !rotations;
  for (RenderMode mode : {RenderMode::wireframe, RenderMode::flat, RenderMode::smooth, RenderMode::textured})
    if (everything) cells.push_back({std::string(render_mode_name(mode)), neutral, mode});
  for (const Expression& e : library->expressions())
    if (everything && e.name != "neutral") cells.push_back({e.name, e.values, RenderMode::textured});
  for (size_t i = 0; i < (*model)->parameters.size() && everything; ++i) {
    const Parameter& p = (*model)->parameters[i];
    for (double value : {p.min, p.max}) {
      if (value == p.default_value) continue;
      ParameterValues values = neutral;
      values[i] = value;
      cells.push_back({p.name + " " + format_number(value), values, RenderMode::smooth});
    }
  }

  const int kColumns = visemes ? 6 : rotations ? 9 : 8;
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
    const int size = int(float(cell) * cells[k].zoom);
    auto image = (*renderer)->render_parameters(cells[k].values, scene, size, size);
    if (!image.ok()) return std::fprintf(stderr, "%s\n", image.error().message.c_str()), 1;
    const int x0 = int(k % kColumns) * cell, y0 = int(k / kColumns) * (cell + label_height);
    OIIO::ImageBuf frame(OIIO::ImageSpec(size, size, 4, OIIO::TypeDesc::UINT8),
                         const_cast<uint8_t*>(image->rgba.data()));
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
