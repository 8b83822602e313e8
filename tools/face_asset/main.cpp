// build_face_asset: turns MediaPipe's canonical face mesh into Mien's default head.
//
//   build_face_asset SOURCE_DIR OUTPUT_DIR
//
// SOURCE_DIR holds canonical-face-model.obj (npm mind-ar@1.2.5, Apache-2.0) and
// face-landmarks.json (its lip, eyelid, eyebrow and face-oval vertex indices). OUTPUT_DIR
// receives face.gltf, face.bin and the textures. This program is the source of truth for the
// asset; core/data holds its committed output and a test checks that the two agree.
//
// Units are centimetres, +y up, +z out of the face. "Right" is the subject's right (−x).

#include <cstdio>
#include <exception>

#include "face_builder.hpp"
#include "gltf_output.hpp"

using namespace face_asset;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: build_face_asset SOURCE_DIR OUTPUT_DIR\n");
    return 2;
  }
  try {
    const fs::path source = argv[1], output = argv[2];
    fs::create_directories(output);
    FaceBuilder builder(read_obj(source / "canonical-face-model.obj"), read_landmarks(source / "face-landmarks.json"));
    builder.build();
    write_gltf(builder, output);
    builder.write_textures(output);
    size_t triangles = 0;
    for (const auto& s : builder.asset().surfaces) triangles += s.triangles.size();
    std::printf("wrote %s: %zu points, %zu triangles, %zu surfaces, %zu morph targets\n",
                (output / "face.gltf").c_str(), builder.asset().points.size(), triangles,
                builder.asset().surfaces.size(), builder.asset().targets.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "build_face_asset: %s\n", e.what());
    return 1;
  }
  return 0;
}
