// contact_sheet: renders the default head with Mien's own renderer — every mode, every
// expression, and every parameter at its minimum and maximum — into one labelled PNG.
//
//   contact_sheet OUTPUT.png [CELL_SIZE]
//
// docs/model.md shows its output (docs/contact-sheet.png).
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
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: contact_sheet OUTPUT.png [CELL_SIZE]\n");
    return 2;
  }
  const int cell = argc == 3 ? std::stoi(argv[2]) : 200;
  auto model = FaceModel::load(default_face_path());
  if (!model.ok()) return std::fprintf(stderr, "%s\n", model.error().message.c_str()), 1;
  auto library = ExpressionLibrary::load(default_expressions_path(), **model);
  if (!library.ok()) return std::fprintf(stderr, "%s\n", library.error().message.c_str()), 1;
  auto renderer = Renderer::create(*model);
  if (!renderer.ok()) return std::fprintf(stderr, "%s\n", renderer.error().message.c_str()), 1;

  std::vector<Cell> cells;
  const ParameterValues neutral = library->neutral().values;
  for (RenderMode mode : {RenderMode::wireframe, RenderMode::flat, RenderMode::smooth, RenderMode::textured})
    cells.push_back({std::string(render_mode_name(mode)), neutral, mode});
  for (const Expression& e : library->expressions())
    if (e.name != "neutral") cells.push_back({e.name, e.values, RenderMode::textured});
  for (size_t i = 0; i < (*model)->parameters.size(); ++i) {
    const Parameter& p = (*model)->parameters[i];
    for (double value : {p.min, p.max}) {
      if (value == p.default_value) continue;
      ParameterValues values = neutral;
      values[i] = value;
      cells.push_back({p.name + " " + format_number(value), values, RenderMode::smooth});
    }
  }

  constexpr int kColumns = 8;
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
    auto image = (*renderer)->render_parameters(cells[k].values, scene, cell, cell);
    if (!image.ok()) return std::fprintf(stderr, "%s\n", image.error().message.c_str()), 1;
    const int x0 = int(k % kColumns) * cell, y0 = int(k / kColumns) * (cell + label_height);
    OIIO::ImageBuf tile(OIIO::ImageSpec(cell, cell, 4, OIIO::TypeDesc::UINT8),
                        const_cast<uint8_t*>(image->rgba.data()));
    OIIO::ImageBufAlgo::paste(sheet, x0, y0 + label_height, 0, 0, tile);
    const float white[4] = {0.92f, 0.92f, 0.92f, 1.0f};
    if (!OIIO::ImageBufAlgo::render_text(sheet, x0 + cell / 2, y0 + label_height - 4, cells[k].label, label_height - 6,
                                         kFont, white, OIIO::ImageBufAlgo::TextAlignX::Center))
      return std::fprintf(stderr, "contact_sheet: %s\n", sheet.geterror().c_str()), 1;
  }
  Image out{width, height, std::vector<uint8_t>(size_t(width) * size_t(height) * 4)};
  sheet.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::UINT8, out.rgba.data());
  if (Status s = write_image(out, argv[1]); !s.ok()) return std::fprintf(stderr, "%s\n", s.error().message.c_str()), 1;
  std::printf("wrote %s: %zu cells\n", argv[1], cells.size());
  return 0;
}
