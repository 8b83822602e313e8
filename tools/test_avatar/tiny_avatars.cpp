#include "test_avatar/tiny_avatars.hpp"

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>
#include <vector>

#include "io/gltf_value.hpp"
#include "test_avatar/glb_builder.hpp"

namespace mien::test_avatar {

namespace fs = std::filesystem;

void write_tiny(const fs::path& file, TinyNames names_of) {
  const bool vrm = names_of == TinyNames::vrm, nameless = names_of == TinyNames::none;
  Writer w;
  tinygltf::Model& gltf = w.gltf;
  gltf.asset.version = "2.0";
  const std::vector<float> positions = {0, 0, 1, 1, 0, -1, -1, 0, -1, 0, 2, 0};
  const std::vector<float> jaw = {0, -0.5f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  const std::vector<float> blink = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -0.3f, 0};
  const std::vector<uint32_t> indices = {0, 1, 3, 1, 2, 3, 2, 0, 3, 0, 2, 1};
  const std::vector<uint8_t> joints = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0};
  const std::vector<float> weights = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  tinygltf::Primitive primitive;
  primitive.attributes["POSITION"] = w.accessor(positions, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 4, false,
                                                {-1, 0, -1}, {1, 2, 1}, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["JOINTS_0"] = w.accessor(joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, 4,
                                                false, {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["WEIGHTS_0"] = w.accessor(weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, 4, false,
                                                 {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.indices = w.accessor(indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, 12, false, {}, {},
                                 TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  primitive.targets.push_back({{"POSITION", w.accessor(jaw, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 4, false,
                                                       {0, -0.5, 0}, {0, 0, 0}, TINYGLTF_TARGET_ARRAY_BUFFER)}});
  primitive.targets.push_back({{"POSITION", w.accessor(blink, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 4,
                                                       false, {0, -0.3, 0}, {0, 0, 0}, TINYGLTF_TARGET_ARRAY_BUFFER)}});
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh mesh;
  mesh.name = "Face";
  mesh.primitives.push_back(primitive);
  tinygltf::Value::Array names{tinygltf::Value(std::string(nameless ? "Key 1"
                                                           : vrm    ? "Fcl_MTH_A"
                                                                    : "jawOpen")),
                               tinygltf::Value(std::string(nameless ? "Key 2"
                                                           : vrm    ? "Fcl_EYE_Close"
                                                                    : "eyeBlinkLeft"))};
  mesh.extras = tinygltf::Value(tinygltf::Value::Object{{"targetNames", tinygltf::Value(names)}});
  gltf.meshes.push_back(mesh);
  const std::vector<float> ibm = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1,
                                  1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -2, 0, 1};
  tinygltf::Skin skin;
  skin.joints = {1, 2};
  skin.inverseBindMatrices = w.accessor(ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 2);
  gltf.skins.push_back(skin);
  tinygltf::Node face;
  face.name = "Face";
  face.mesh = 0;
  face.skin = 0;
  tinygltf::Node head;
  head.name = nameless ? "Bone" : vrm ? "J_Bip_C_Head" : "Head";
  head.translation = {0, 1, 0};
  head.children = {2};
  tinygltf::Node eye;
  eye.name = nameless ? "Bone.001" : vrm ? "J_Adj_L_FaceEye" : "LeftEye";
  eye.translation = {0, 1, 0};
  gltf.nodes = {face, head, eye};
  tinygltf::Scene scene;
  scene.nodes = {0, 1};
  gltf.scenes.push_back(scene);
  gltf.defaultScene = 0;
  if (vrm) {
    const nlohmann::json v = {
        {"specVersion", "1.0"},
        {"meta", {{"name", "tiny"}, {"licenseUrl", "https://vrm.dev/licenses/1.0/"}, {"authors", {"mien"}}}},
        {"humanoid", {{"humanBones", {{"head", {{"node", 1}}}, {"leftEye", {{"node", 2}}}}}}},
        {"expressions",
         {{"preset",
           {{"aa", {{"morphTargetBinds", {{{"node", 0}, {"index", 0}, {"weight", 1.0}}}}}},
            {"blink", {{"morphTargetBinds", {{{"node", 0}, {"index", 1}, {"weight", 1.0}}}}}}}}}}};
    gltf.extensionsUsed.push_back("VRMC_vrm");
    gltf.extensions["VRMC_vrm"] = mien::io::to_gltf_value(v);
  }
  w.add_buffer();
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&gltf, file.string(), true, true, false, true))
    throw std::runtime_error("cannot write " + file.string());
}

}  // namespace mien::test_avatar
