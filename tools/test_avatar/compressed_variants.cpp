#include "test_avatar/compressed_variants.hpp"

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <meshoptimizer.h>
#include <tiny_gltf.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace mien::test_avatar {
namespace {

namespace fs = std::filesystem;

// ---- compressed variants, made from the plain glb's JSON and BIN ------------------------------

struct Glb {
  nlohmann::json json;
  std::vector<unsigned char> bin;
};

Glb read_glb(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  uint32_t json_length, bin_length;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  std::memcpy(&bin_length, bytes.data() + 20 + json_length, 4);
  Glb glb;
  glb.json = nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + json_length);
  glb.bin.assign(bytes.begin() + 28 + json_length, bytes.begin() + 28 + json_length + bin_length);
  return glb;
}

void write_glb(const Glb& glb, const fs::path& file) {
  std::string text = glb.json.dump();
  while (text.size() % 4) text += ' ';
  std::vector<unsigned char> bin = glb.bin;
  while (bin.size() % 4) bin.push_back(0);
  std::ofstream out(file, std::ios::binary);
  auto put = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
  put(0x46546C67);
  put(2);
  put(uint32_t(12 + 8 + text.size() + 8 + bin.size()));
  put(uint32_t(text.size()));
  put(0x4E4F534A);
  out.write(text.data(), std::streamsize(text.size()));
  put(uint32_t(bin.size()));
  put(0x004E4942);
  out.write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

void require(nlohmann::json& j, const char* extension) {
  j["extensionsUsed"].push_back(extension);
  j["extensionsRequired"].push_back(extension);
}

// Every view that holds vertex attributes or indices, compressed; the rest copied.
}  // namespace

void meshopt_variant(const fs::path& plain, const fs::path& file) {
  Glb in = read_glb(plain);
  Glb out{in.json, {}};
  size_t fallback_length = 0;
  std::map<int, size_t> stride_of;  // from the accessors that use each view
  for (const auto& a : in.json["accessors"])
    if (a.contains("bufferView")) {
      const int c = a["componentType"],
                n = tinygltf::GetNumComponentsInType(a["type"] == "SCALAR" ? TINYGLTF_TYPE_SCALAR
                                                     : a["type"] == "VEC2" ? TINYGLTF_TYPE_VEC2
                                                     : a["type"] == "VEC3" ? TINYGLTF_TYPE_VEC3
                                                     : a["type"] == "VEC4" ? TINYGLTF_TYPE_VEC4
                                                                           : TINYGLTF_TYPE_MAT4);
      stride_of[a["bufferView"]] = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(c)) * n);
    }
  for (size_t v = 0; v < in.json["bufferViews"].size(); ++v) {
    nlohmann::json& view = out.json["bufferViews"][v];
    const size_t offset = view.value("byteOffset", size_t(0)), length = view["byteLength"];
    const unsigned char* data = in.bin.data() + offset;
    const int target = view.value("target", 0);
    const size_t stride = view.value("byteStride", stride_of.count(int(v)) ? stride_of[int(v)] : size_t(0));
    auto append = [&](const std::vector<unsigned char>& bytes) {
      while (out.bin.size() % 4) out.bin.push_back(0);
      const size_t at = out.bin.size();
      out.bin.insert(out.bin.end(), bytes.begin(), bytes.end());
      return at;
    };
    if ((target == TINYGLTF_TARGET_ARRAY_BUFFER && stride % 4 == 0 && stride > 0) ||
        (target == TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER && stride == 4)) {
      const size_t count = length / stride;
      std::vector<unsigned char> packed;
      std::string mode;
      if (target == TINYGLTF_TARGET_ARRAY_BUFFER) {
        packed.resize(meshopt_encodeVertexBufferBound(count, stride));
        packed.resize(meshopt_encodeVertexBuffer(packed.data(), packed.size(), data, count, stride));
        mode = "ATTRIBUTES";
      } else {
        std::vector<uint32_t> indices(count);
        std::memcpy(indices.data(), data, length);
        packed.resize(meshopt_encodeIndexBufferBound(count, count));
        packed.resize(meshopt_encodeIndexBuffer(packed.data(), packed.size(), indices.data(), count));
        mode = "TRIANGLES";
      }
      const size_t at = append(packed);
      fallback_length = (fallback_length + 3) / 4 * 4;
      view["buffer"] = 1;
      view["byteOffset"] = fallback_length;
      view["byteStride"] = stride;
      if (target == TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER) view.erase("byteStride");
      view["extensions"]["EXT_meshopt_compression"] = {
          {"buffer", 0},          {"byteOffset", at}, {"byteLength", packed.size()},
          {"byteStride", stride}, {"count", count},   {"mode", mode}};
      fallback_length += length;
    } else {
      view["byteOffset"] = append(std::vector<unsigned char>(data, data + length));
    }
  }
  out.json["buffers"][0]["byteLength"] = (out.bin.size() + 3) / 4 * 4;
  out.json["buffers"].push_back(
      {{"byteLength", fallback_length}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
  require(out.json, "EXT_meshopt_compression");
  write_glb(out, file);
}

// Every primitive's attributes and indices through Draco; the morph targets stay as they are.
void draco_variant(const fs::path& plain, const fs::path& file) {
  Glb glb = read_glb(plain);
  nlohmann::json& j = glb.json;
  auto floats_of = [&](int accessor_index, int components) {
    const auto& a = j["accessors"][size_t(accessor_index)];
    const auto& view = j["bufferViews"][size_t(a["bufferView"])];
    const size_t count = a["count"];
    std::vector<float> out(count * size_t(components));
    const int type = a["componentType"];
    const unsigned char* data = glb.bin.data() + view.value("byteOffset", size_t(0)) + a.value("byteOffset", size_t(0));
    for (size_t i = 0; i < out.size(); ++i)
      out[i] = type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ? float(data[i]) : reinterpret_cast<const float*>(data)[i];
    return out;
  };
  for (auto& mesh : j["meshes"])
    for (auto& primitive : mesh["primitives"]) {
      const size_t count = j["accessors"][size_t(primitive["attributes"]["POSITION"])]["count"];
      draco::Mesh m;
      m.set_num_points(uint32_t(count));
      nlohmann::json ids;
      const std::pair<const char*, std::pair<draco::GeometryAttribute::Type, int>> kinds[] = {
          {"POSITION", {draco::GeometryAttribute::POSITION, 3}},
          {"NORMAL", {draco::GeometryAttribute::NORMAL, 3}},
          {"TEXCOORD_0", {draco::GeometryAttribute::TEX_COORD, 2}},
          {"JOINTS_0", {draco::GeometryAttribute::GENERIC, 4}},
          {"WEIGHTS_0", {draco::GeometryAttribute::GENERIC, 4}}};
      for (const auto& [name, kind] : kinds) {
        if (!primitive["attributes"].contains(name)) continue;
        const int accessor = primitive["attributes"][name];
        const std::vector<float> values = floats_of(accessor, kind.second);
        const bool joints = std::string(name) == "JOINTS_0";
        draco::GeometryAttribute ga;
        ga.Init(kind.first, nullptr, int8_t(kind.second), joints ? draco::DT_UINT8 : draco::DT_FLOAT32, false,
                int64_t(kind.second) * (joints ? 1 : 4), 0);
        const int id = m.AddAttribute(ga, true, uint32_t(count));
        for (size_t i = 0; i < count; ++i) {
          if (joints) {
            uint8_t v[4];
            for (int c = 0; c < 4; ++c) v[c] = uint8_t(values[4 * i + size_t(c)]);
            m.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(i)), v);
          } else {
            m.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(i)),
                                               &values[size_t(kind.second) * i]);
          }
        }
        ids[name] = m.attribute(id)->unique_id();
        j["accessors"][size_t(accessor)].erase("bufferView");
      }
      const auto& index_accessor = j["accessors"][size_t(primitive["indices"])];
      const auto& index_view = j["bufferViews"][size_t(index_accessor["bufferView"])];
      const uint32_t* indices =
          reinterpret_cast<const uint32_t*>(glb.bin.data() + index_view.value("byteOffset", size_t(0)));
      for (size_t f = 0; f + 2 < size_t(index_accessor["count"]); f += 3)
        m.AddFace(
            {draco::PointIndex(indices[f]), draco::PointIndex(indices[f + 1]), draco::PointIndex(indices[f + 2])});
      j["accessors"][size_t(primitive["indices"])].erase("bufferView");
      draco::Encoder encoder;
      encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);  // keeps the vertex order the targets need
      encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 16);
      encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 12);
      encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, 14);
      draco::EncoderBuffer out;
      const draco::Status status = encoder.EncodeMeshToBuffer(m, &out);
      if (!status.ok()) throw std::runtime_error("draco: " + status.error_msg_string());
      while (glb.bin.size() % 4) glb.bin.push_back(0);
      j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", glb.bin.size()}, {"byteLength", out.size()}});
      glb.bin.insert(glb.bin.end(), out.data(), out.data() + out.size());
      primitive["extensions"]["KHR_draco_mesh_compression"] = {{"bufferView", j["bufferViews"].size() - 1},
                                                               {"attributes", ids}};
    }
  j["buffers"][0]["byteLength"] = (glb.bin.size() + 3) / 4 * 4;
  require(j, "KHR_draco_mesh_compression");
  write_glb(glb, file);
}

}  // namespace mien::test_avatar
