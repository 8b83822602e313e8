// The avatar reader (load_avatar, what POST /api/v1/models and `--model` read) on arbitrary
// bytes, read as an upload is: refused with a message, or a model whose deformation runs in its
// default pose and with every parameter at its maximum. An upload never reads a file outside
// itself: the harness keeps a picture on disk that the corpus's URIs name in every form (absolute,
// `..`, percent-encoded, `file:`), and a model whose texture is that picture, or a refusal that
// names its path, is a failure.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "fuzz_support.hpp"
#include "mien/io/avatar.hpp"
#include "mien/media/image.hpp"
#include "mien/model/deform.hpp"

namespace {

// The picture the corpus points at (tests/fuzz/corpus/avatar_file/outside-*.glb).
const std::filesystem::path kCanaryFolder = "/tmp/mien-fuzz-canary";

// A real picture (a reader that opened it would take it as a texture), 3 × 5 pixels of one colour.
const std::string& canary_bytes() {
  static const std::string bytes = [] {
    mien::Image image;
    image.width = 3;
    image.height = 5;
    image.rgba.assign(size_t(3 * 5 * 4), 0);
    for (size_t i = 0; i < image.rgba.size(); i += 4)
      image.rgba[i] = 201, image.rgba[i + 1] = 29, image.rgba[i + 3] = 255;
    auto png = mien::encode_image(image, mien::ImageFormat::png);
    if (!png.ok()) std::abort();
    return std::string(png->begin(), png->end());
  }();
  return bytes;
}

void plant_canary() {
  std::filesystem::create_directories(kCanaryFolder);
  std::ofstream(kCanaryFolder / "picture.png", std::ios::binary) << canary_bytes();
}

std::string file_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path textures = std::filesystem::temp_directory_path() / "mien-fuzz-avatar";
  static const bool planted = (plant_canary(), true);
  (void)planted;
  mien::AvatarLimits limits;
  limits.max_vertices = 100000;  // a fuzzer's mesh need not be large to find faults
  auto model = mien::load_avatar({data, size}, mien::fuzz::model(), "fuzzed", textures, limits);
  if (!model.ok()) {
    if (model.error().message.empty()) std::abort();
    if (model.error().message.find(kCanaryFolder.string()) != std::string::npos) std::abort();  // a path revealed
    return 0;
  }
  const mien::FaceModel& m = **model;
  for (const mien::Surface& s : m.surfaces)
    if (!s.material.texture.empty() && file_text(s.material.texture) == canary_bytes()) std::abort();  // read outside
  std::vector<glm::vec3> positions(m.vertex_count()), normals(m.vertex_count());
  mien::ParameterValues values = mien::default_parameters(m);
  if (!mien::deform_into(m, values, positions, normals).ok()) std::abort();
  for (size_t p = 0; p < values.size(); ++p) values[p] = m.parameters[p].max;
  if (!mien::deform_into(m, values, positions, normals).ok()) std::abort();
  return 0;
}
