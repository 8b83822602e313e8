#include "io/gltf_compression.hpp"

#include <algorithm>
#include <cstring>
#include <string>

#include <draco/compression/decode.h>
#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include "io/gltf_value.hpp"

namespace mien::io {

using nlohmann::json;

// What tinygltf 2.7 refuses in compressed files, patched before it reads them: a meshopt
// fallback buffer has no data (its views' bytes are compressed in another buffer), and a Draco
// primitive's accessors have no buffer view (their values are in the compressed one). The
// fallback becomes four zero bytes and those accessors point at the Draco view; the decoders'
// results replace both before anything is read. Other files pass as they are.
Result<std::vector<uint8_t>> readable_by_tinygltf(std::span<const uint8_t> glb) {
  std::vector<uint8_t> same(glb.begin(), glb.end());
  auto u32 = [&](size_t at) {
    uint32_t v;
    std::memcpy(&v, glb.data() + at, 4);
    return v;
  };
  if (glb.size() < 20) return same;
  const uint32_t json_length = u32(12);
  if (u32(16) != 0x4E4F534A || 20 + size_t(json_length) > glb.size()) return same;
  const std::string_view text(reinterpret_cast<const char*>(glb.data() + 20), json_length);
  if (text.find("EXT_meshopt_compression") == std::string_view::npos &&
      text.find("KHR_draco_mesh_compression") == std::string_view::npos)
    return same;
  json document = json::parse(text, nullptr, false);
  if (document.is_discarded() || !document.contains("buffers")) return same;
  bool changed = false;
  for (json& buffer : document["buffers"])
    if (buffer.contains("extensions") && buffer["extensions"].contains("EXT_meshopt_compression") &&
        buffer["extensions"]["EXT_meshopt_compression"].value("fallback", false) && !buffer.contains("uri")) {
      buffer["uri"] = "data:application/octet-stream;base64,AAAAAA==";
      buffer["byteLength"] = 4;
      changed = true;
    }
  if (document.contains("meshes") && document.contains("accessors"))
    for (json& mesh : document["meshes"]) {
      if (!mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
      for (json& primitive : mesh["primitives"]) {
        if (!primitive.contains("extensions") || !primitive["extensions"].contains("KHR_draco_mesh_compression"))
          continue;
        const json& draco = primitive["extensions"]["KHR_draco_mesh_compression"];
        if (!draco.contains("bufferView") || !draco["bufferView"].is_number_integer()) continue;
        std::vector<json> accessors;
        const json attributes = draco.value("attributes", json::object());
        for (const auto& [name, id] : attributes.items())
          if (primitive["attributes"].contains(name)) accessors.push_back(primitive["attributes"][name]);
        if (primitive.contains("indices")) accessors.push_back(primitive["indices"]);
        for (const json& a : accessors)
          if (a.is_number_integer() && a.get<size_t>() < document["accessors"].size() &&
              !document["accessors"][a.get<size_t>()].contains("bufferView")) {
            document["accessors"][a.get<size_t>()]["bufferView"] = draco["bufferView"];
            changed = true;
          }
      }
    }
  if (!changed) return same;
  std::string rewritten = document.dump();
  while (rewritten.size() % 4) rewritten += ' ';
  std::vector<uint8_t> out(12);
  auto put = [&](uint32_t v) {
    const auto* b = reinterpret_cast<const uint8_t*>(&v);
    out.insert(out.end(), b, b + 4);
  };
  put(uint32_t(rewritten.size()));
  put(0x4E4F534A);
  out.insert(out.end(), rewritten.begin(), rewritten.end());
  out.insert(out.end(), glb.begin() + 20 + json_length, glb.end());  // the BIN chunk as it was
  const uint32_t header[3] = {0x46546C67, 2, uint32_t(out.size())};
  std::memcpy(out.data(), header, 12);
  return out;
}

// EXT_meshopt_compression: each compressed buffer view decoded (meshoptimizer's decoders and
// filters), into `views`.
Status decode_meshopt(const tinygltf::Model& gltf, std::map<int, std::vector<unsigned char>>& views) {
  for (size_t v = 0; v < gltf.bufferViews.size(); ++v) {
    const auto found = gltf.bufferViews[v].extensions.find("EXT_meshopt_compression");
    if (found == gltf.bufferViews[v].extensions.end()) continue;
    const json e = to_json(found->second);
    const int buffer = e.value("buffer", -1);
    const size_t offset = e.value("byteOffset", size_t(0)), length = e.value("byteLength", size_t(0));
    const size_t stride = e.value("byteStride", size_t(0)), count = e.value("count", size_t(0));
    const std::string mode = e.value("mode", ""), filter = e.value("filter", "NONE");
    if (buffer < 0 || size_t(buffer) >= gltf.buffers.size())
      return Error{"meshopt view " + std::to_string(v) + ": bad buffer"};
    const auto& data = gltf.buffers[size_t(buffer)].data;
    if (offset > data.size() || length > data.size() - offset || stride == 0 || stride > 256 ||
        count > kMaxAccessorElements)
      return Error{"meshopt view " + std::to_string(v) + ": bad range, stride or count"};
    std::vector<unsigned char> out(count * stride);
    int status = -1;
    // meshoptimizer asserts its preconditions rather than failing: check them first (found by
    // fuzzing).
    if (mode == "ATTRIBUTES" && stride % 4 == 0)
      status = meshopt_decodeVertexBuffer(out.data(), count, stride, data.data() + offset, length);
    else if (mode == "TRIANGLES" && (stride == 2 || stride == 4) && count % 3 == 0)
      status = meshopt_decodeIndexBuffer(out.data(), count, stride, data.data() + offset, length);
    else if (mode == "INDICES" && (stride == 2 || stride == 4))
      status = meshopt_decodeIndexSequence(out.data(), count, stride, data.data() + offset, length);
    if (status != 0) return Error{"meshopt view " + std::to_string(v) + ": cannot decode (" + mode + ")"};
    if (filter == "OCTAHEDRAL" && (stride == 4 || stride == 8))
      meshopt_decodeFilterOct(out.data(), count, stride);
    else if (filter == "QUATERNION" && stride == 8)
      meshopt_decodeFilterQuat(out.data(), count, stride);
    else if (filter == "EXPONENTIAL" && stride % 4 == 0)
      meshopt_decodeFilterExp(out.data(), count, stride);
    else if (filter != "NONE")
      return Error{"meshopt view " + std::to_string(v) + ": filter " + filter + " with stride " +
                   std::to_string(stride)};
    views[int(v)] = std::move(out);
  }
  return Status::success();
}

// KHR_draco_mesh_compression: each compressed primitive decoded with Draco, its attributes and
// indices put in place of their accessors.
Status decode_draco(const tinygltf::Model& gltf, GltfSource& source) {
  for (const tinygltf::Mesh& mesh : gltf.meshes)
    for (const tinygltf::Primitive& primitive : mesh.primitives) {
      const auto found = primitive.extensions.find("KHR_draco_mesh_compression");
      if (found == primitive.extensions.end()) continue;
      const json e = to_json(found->second);
      const int view_index = e.value("bufferView", -1);
      if (view_index < 0 || size_t(view_index) >= gltf.bufferViews.size())
        return Error{mesh.name + ": draco: bad buffer view"};
      const tinygltf::BufferView& view = gltf.bufferViews[size_t(view_index)];
      const auto& data = gltf.buffers.at(size_t(view.buffer)).data;
      if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
        return Error{mesh.name + ": draco: the buffer view reads past its buffer"};
      draco::DecoderBuffer buffer;
      buffer.Init(reinterpret_cast<const char*>(data.data() + view.byteOffset), view.byteLength);
      draco::Decoder decoder;
      auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
      if (!decoded.ok()) return Error{mesh.name + ": draco: " + decoded.status().error_msg_string()};
      const draco::Mesh& m = *decoded.value();
      if (m.num_points() > kMaxAccessorElements) return Error{mesh.name + ": draco: too many points"};
      const json attributes = e.value("attributes", json::object());
      for (const auto& [name, id] : attributes.items()) {
        const auto accessor = primitive.attributes.find(name);
        if (accessor == primitive.attributes.end()) continue;
        const draco::PointAttribute* a = m.GetAttributeByUniqueId(id.get<uint32_t>());
        if (!a) return Error{mesh.name + ": draco: no attribute " + std::to_string(id.get<uint32_t>())};
        const tinygltf::Accessor& target = gltf.accessors.at(size_t(accessor->second));
        const int components = tinygltf::GetNumComponentsInType(uint32_t(target.type));
        if (components < 1 || components > 16) return Error{mesh.name + ": draco: bad accessor type"};
        // Integer values of a normalised accessor come out raw: scale them as glTF would.
        float scale = 1.0f;
        if (target.normalized) switch (a->data_type()) {
            case draco::DT_UINT8:
              scale = 1.0f / 255.0f;
              break;
            case draco::DT_INT8:
              scale = 1.0f / 127.0f;
              break;
            case draco::DT_UINT16:
              scale = 1.0f / 65535.0f;
              break;
            case draco::DT_INT16:
              scale = 1.0f / 32767.0f;
              break;
            default:
              break;
          }
        std::vector<float> values(size_t(m.num_points()) * size_t(components), 0.0f);
        for (draco::PointIndex p(0); p < m.num_points(); ++p)
          if (!a->ConvertValue<float>(a->mapped_index(p), int8_t(components),
                                      &values[size_t(p.value()) * size_t(components)]))
            return Error{mesh.name + ": draco: cannot read attribute " + name};
        if (scale != 1.0f)
          for (float& v : values) v = std::max(v * scale, -1.0f);
        source.floats[accessor->second] = std::move(values);
      }
      if (primitive.indices >= 0) {
        std::vector<uint32_t> indices;
        indices.reserve(size_t(m.num_faces()) * 3);
        for (draco::FaceIndex f(0); f < m.num_faces(); ++f)
          for (int k = 0; k < 3; ++k) indices.push_back(m.face(f)[k].value());
        source.index_lists[primitive.indices] = std::move(indices);
      }
    }
  return Status::success();
}

}  // namespace mien::io
