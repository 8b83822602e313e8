// contact_sheet: renders the default head with Mien's own renderer — every mode, every
// expression, and every parameter at its minimum and maximum — into one labelled PNG; with
// --visemes, every viseme's mouth, from the front and from three-quarters.
//
//   contact_sheet OUTPUT.png [CELL_SIZE]
//   contact_sheet --visemes OUTPUT.png [CELL_SIZE]
//
// docs/model.md shows the first (docs/contact-sheet.png), docs/speech.md the second
// (docs/visemes.png).
#include <cstdio>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "mien/expressions.hpp"
#include "mien/image.hpp"
#include "mien/render.hpp"

namespace {

using namespace mien;

// From Debian's fonts-dejavu-core (installed by script/bootstrap).
constexpr const char* kFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

struct Cell {
  std::string label;
  ParameterValues values;
  RenderMode mode;
  // Zoomed cells show this part of a frame `zoom` times the cell's size (fractions of it).
  float zoom = 1.0f;
  float crop_x = 0.0f, crop_y = 0.0f;
};

// The mouth's window in a frame of the whole head, seen from the front and turned 35°.
constexpr float kMouthZoom = 3.0f;
constexpr float kMouthTop = 0.52f;
constexpr float kMouthLeftFront = 0.335f, kMouthLeftTurned = 0.43f;
constexpr double kThreeQuarterYaw = 35.0;

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  const bool visemes = !args.empty() && args[0] == "--visemes";
  if (visemes) args.erase(args.begin());
  if (args.empty() || args.size() > 2) {
    std::fprintf(stderr, "usage: contact_sheet [--visemes] OUTPUT.png [CELL_SIZE]\n");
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
  if (visemes) {
    auto loaded = ExpressionLibrary::load_visemes(default_visemes_path(), **model);
    if (!loaded.ok()) return std::fprintf(stderr, "%s\n", loaded.error().message.c_str()), 1;
    const int yangle = (*model)->find_parameter("yangle");
    for (const Expression& v : loaded->expressions()) {
      cells.push_back({v.name, v.values, RenderMode::textured, kMouthZoom, kMouthLeftFront, kMouthTop});
      ParameterValues turned = v.values;
      turned[size_t(yangle)] = kThreeQuarterYaw;
      cells.push_back({v.name + " (3/4)", turned, RenderMode::textured, kMouthZoom, kMouthLeftTurned, kMouthTop});
    }
  }
  for (RenderMode mode : {RenderMode::wireframe, RenderMode::flat, RenderMode::smooth, RenderMode::textured})
    if (!visemes) cells.push_back({std::string(render_mode_name(mode)), neutral, mode});
  for (const Expression& e : library->expressions())
    if (!visemes && e.name != "neutral") cells.push_back({e.name, e.values, RenderMode::textured});
  for (size_t i = 0; i < (*model)->parameters.size() && !visemes; ++i) {
    const Parameter& p = (*model)->parameters[i];
    for (double value : {p.min, p.max}) {
      if (value == p.default_value) continue;
      ParameterValues values = neutral;
      values[i] = value;
      cells.push_back({p.name + " " + format_number(value), values, RenderMode::smooth});
    }
  }

  const int kColumns = visemes ? 6 : 8;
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
    const int size = int(float(cell) * cells[k].zoom);
    auto image = (*renderer)->render_parameters(cells[k].values, scene, size, size);
    if (!image.ok()) return std::fprintf(stderr, "%s\n", image.error().message.c_str()), 1;
    const int x0 = int(k % kColumns) * cell, y0 = int(k / kColumns) * (cell + label_height);
    OIIO::ImageBuf frame(OIIO::ImageSpec(size, size, 4, OIIO::TypeDesc::UINT8),
                         const_cast<uint8_t*>(image->rgba.data()));
    const int cx = int(cells[k].crop_x * float(size)), cy = int(cells[k].crop_y * float(size));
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
