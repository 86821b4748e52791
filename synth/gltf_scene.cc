#include "synth/gltf_scene.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <functional>
#include <map>

#include "lib/io/image_header.h"

namespace mvg::synth {
namespace {

// Textures over 2^26 pixels (8192x8192) are refused before they are decoded.
constexpr uint64_t kMaxTexturePixels = uint64_t(1) << 26;

// tinygltf's own image loader (stb_image), once the image's header says that
// it is a PNG or a JPEG (the formats of glTF 2.0) of at most
// kMaxTexturePixels: a 25 KB .glb whose embedded image claimed a huge size
// made stb_image allocate 2 GB (found by fuzz_gltf, #16).
// `model` is the model being loaded (its buffers and buffer views are read by
// then): tinygltf hands an image in a buffer view to this loader without
// checking the view against its buffer (fuzz_gltf: a view of 23516 bytes at
// the end of a 12180-byte buffer was read past its end).
bool LoadBoundedImage(tinygltf::Image* image, const int image_index, std::string* err, std::string* warn,
                      int req_width, int req_height, const unsigned char* bytes, int size, void* model) {
  const auto& views = static_cast<const tinygltf::Model*>(model)->bufferViews;
  const auto& buffers = static_cast<const tinygltf::Model*>(model)->buffers;
  for (size_t v = 0; v < views.size(); ++v) {
    if (views[v].buffer < 0 || static_cast<size_t>(views[v].buffer) >= buffers.size()) continue;
    const size_t buffer_size = buffers[views[v].buffer].data.size();
    if (views[v].byteOffset > buffer_size || views[v].byteLength > buffer_size - views[v].byteOffset) {
      if (err) {
        *err += "buffer view " + std::to_string(v) + " (offset " + std::to_string(views[v].byteOffset) + ", length " +
                std::to_string(views[v].byteLength) + ") reaches past the end of buffer " +
                std::to_string(views[v].buffer) + " (" + std::to_string(buffer_size) + " bytes)\n";
      }
      return false;
    }
  }
  const std::string problem = CheckImageInMemory(bytes, static_cast<size_t>(std::max(size, 0)),
                                                 "image " + std::to_string(image_index), kMaxTexturePixels);
  if (!problem.empty()) {
    if (err) *err += problem + "\n";
    return false;
  }
  return tinygltf::LoadImageData(image, image_index, err, warn, req_width, req_height, bytes, size, nullptr);
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         std::equal(suffix.rbegin(), suffix.rend(), s.rbegin(),
                    [](char a, char b) { return std::tolower(a) == std::tolower(b); });
}

// Reads every element of an accessor as floats (normalized integers mapped
// to [0, 1] as glTF says, plain integers as their value). Sparse accessors
// and accessors without a buffer view are refused.
bool ReadAccessor(const tinygltf::Model& model, int accessor_index, std::vector<float>* values,
                  int* num_components, std::string* error) {
  if (accessor_index < 0 || accessor_index >= static_cast<int>(model.accessors.size())) {
    *error = "accessor " + std::to_string(accessor_index) + " does not exist";
    return false;
  }
  const tinygltf::Accessor& accessor = model.accessors[accessor_index];
  const int nc = tinygltf::GetNumComponentsInType(accessor.type);
  const int component_size = tinygltf::GetComponentSizeInBytes(accessor.componentType);
  if (nc <= 0 || component_size <= 0) {
    *error = "accessor " + std::to_string(accessor_index) + " has an unsupported type";
    return false;
  }
  *num_components = nc;
  const std::string name = "accessor " + std::to_string(accessor_index);
  if (accessor.sparse.isSparse) {
    *error = name + " is sparse, which is not supported";
    return false;
  }
  // Every count and offset is checked against the buffer's real size before
  // anything is allocated or read, in arithmetic that cannot wrap: a file of
  // a few hundred bytes may claim 2^64 - 1 as an offset or 500M elements.
  if (accessor.bufferView < 0 || accessor.bufferView >= static_cast<int>(model.bufferViews.size())) {
    *error = name + " has no buffer view (bufferView " + std::to_string(accessor.bufferView) + ")";
    return false;
  }
  const tinygltf::BufferView& view = model.bufferViews[accessor.bufferView];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
    *error = name + ": buffer view " + std::to_string(accessor.bufferView) + " refers to missing buffer " +
             std::to_string(view.buffer);
    return false;
  }
  const tinygltf::Buffer& buffer = model.buffers[view.buffer];
  const size_t element_bytes = static_cast<size_t>(nc) * component_size;
  const size_t stride = view.byteStride > 0 ? view.byteStride : element_bytes;
  const size_t buffer_size = buffer.data.size();
  const bool view_fits = view.byteOffset <= buffer_size && view.byteLength <= buffer_size - view.byteOffset;
  const size_t view_end = view_fits ? view.byteOffset + view.byteLength : 0;
  const size_t start = view_fits && accessor.byteOffset <= view.byteLength ? view.byteOffset + accessor.byteOffset : 0;
  const bool fits = view_fits && accessor.byteOffset <= view.byteLength &&
                    (accessor.count == 0 ||
                     (element_bytes <= view_end - start &&
                      accessor.count - 1 <= (view_end - start - element_bytes) / stride));
  if (!fits) {
    *error = name + " reads past the end of its buffer (count " + std::to_string(accessor.count) + ", byteOffset " +
             std::to_string(accessor.byteOffset) + ", buffer of " + std::to_string(buffer_size) + " bytes)";
    return false;
  }
  values->assign(accessor.count * nc, 0.f);
  const auto convert = [&](const unsigned char* p) -> float {
    switch (accessor.componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); return f; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return accessor.normalized ? *p / 255.f : *p;
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        const int8_t v = static_cast<int8_t>(*p);
        return accessor.normalized ? std::max(v / 127.f, -1.f) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        uint16_t v; std::memcpy(&v, p, 2); return accessor.normalized ? v / 65535.f : v;
      }
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        int16_t v; std::memcpy(&v, p, 2); return accessor.normalized ? std::max(v / 32767.f, -1.f) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        uint32_t v; std::memcpy(&v, p, 4); return static_cast<float>(v);
      }
      default: return 0.f;
    }
  };
  for (size_t i = 0; i < accessor.count; ++i) {
    for (int c = 0; c < nc; ++c) {
      (*values)[i * nc + c] = convert(&buffer.data[start + i * stride + c * component_size]);
    }
  }
  return true;
}

Eigen::Matrix4d NodeLocalMatrix(const tinygltf::Node& node) {
  if (node.matrix.size() == 16) {
    Eigen::Matrix4d m;
    for (int i = 0; i < 16; ++i) m.data()[i] = node.matrix[i];  // Both column-major.
    return m;
  }
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  if (node.translation.size() == 3) t.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
  if (node.rotation.size() == 4) {
    // glTF quaternions are x, y, z, w.
    t.rotate(Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]).normalized());
  }
  if (node.scale.size() == 3) t.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
  return t.matrix();
}

const char* ModeName(int mode) {
  switch (mode) {
    case TINYGLTF_MODE_POINTS: return "POINTS";
    case TINYGLTF_MODE_LINE: return "LINES";
    case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
    case TINYGLTF_MODE_LINE_STRIP: return "LINE_STRIP";
    default: return "unknown";
  }
}

}  // namespace

// One Texture per glTF texture (image + sampler); texture_of_gltf[t] is the
// index in scene->textures of glTF texture t (-1 without an image).
bool ReadTextures(const tinygltf::Model& model, Scene* scene, std::vector<int>* texture_of_gltf, std::string* error) {
  texture_of_gltf->assign(model.textures.size(), -1);
  for (size_t t = 0; t < model.textures.size(); ++t) {
    const tinygltf::Texture& gltf_texture = model.textures[t];
    if (gltf_texture.source < 0 || gltf_texture.source >= static_cast<int>(model.images.size())) continue;
    const tinygltf::Image& image = model.images[gltf_texture.source];
    const std::string image_name = image.uri.empty() ? "image " + std::to_string(gltf_texture.source) : image.uri;
    if (image.image.empty() || image.width <= 0 || image.height <= 0) {
      *error = "texture image '" + image_name + "' has no pixels (missing or undecodable file)";
      return false;
    }
    if (image.bits != 8 && image.bits != 16) {
      *error = "texture image '" + image_name + "' has " + std::to_string(image.bits) + "-bit channels";
      return false;
    }
    Texture texture;
    texture.name = image_name;
    texture.width = image.width;
    texture.height = image.height;
    texture.rgba.resize(static_cast<size_t>(image.width) * image.height * 4);
    const int nc = image.component;
    const size_t bytes = image.bits / 8;
    for (size_t p = 0; p < static_cast<size_t>(image.width) * image.height; ++p) {
      uint8_t c[4] = {0, 0, 0, 255};
      for (int k = 0; k < nc && k < 4; ++k) {
        const size_t offset = (p * nc + k) * bytes;
        c[k] = bytes == 1 ? image.image[offset] : image.image[offset + 1];  // 16-bit little-endian: high byte.
      }
      if (nc == 1 || nc == 2) {  // Grey (+ alpha).
        const uint8_t alpha = nc == 2 ? c[1] : 255;
        c[1] = c[2] = c[0];
        c[3] = alpha;
      }
      std::memcpy(&texture.rgba[p * 4], c, 4);
    }
    if (gltf_texture.sampler >= 0 && gltf_texture.sampler < static_cast<int>(model.samplers.size())) {
      const tinygltf::Sampler& s = model.samplers[gltf_texture.sampler];
      if (s.magFilter > 0) texture.sampler.mag_filter = s.magFilter;
      if (s.minFilter > 0) texture.sampler.min_filter = s.minFilter;
      texture.sampler.wrap_s = s.wrapS;
      texture.sampler.wrap_t = s.wrapT;
    }
    (*texture_of_gltf)[t] = static_cast<int>(scene->textures.size());
    scene->textures.push_back(std::move(texture));
  }
  return true;
}

// Base colour factor and texture of every material (TEXCOORD_0 only).
bool ReadMaterials(const tinygltf::Model& model, const std::vector<int>& texture_of_gltf, Scene* scene,
                   std::string* error) {
  for (const tinygltf::Material& gltf_material : model.materials) {
    Material material;
    const auto& pbr = gltf_material.pbrMetallicRoughness;
    for (int k = 0; k < 4 && k < static_cast<int>(pbr.baseColorFactor.size()); ++k) {
      material.base_color_factor[k] = static_cast<float>(pbr.baseColorFactor[k]);
    }
    if (pbr.baseColorTexture.index >= 0) {
      if (pbr.baseColorTexture.index >= static_cast<int>(model.textures.size())) {
        *error = "material '" + gltf_material.name + "' refers to missing texture " +
                 std::to_string(pbr.baseColorTexture.index);
        return false;
      }
      if (pbr.baseColorTexture.texCoord != 0) {
        *error = "material '" + gltf_material.name + "' uses TEXCOORD_" +
                 std::to_string(pbr.baseColorTexture.texCoord) + "; only TEXCOORD_0 is supported";
        return false;
      }
      material.texture = texture_of_gltf[pbr.baseColorTexture.index];
    }
    scene->materials.push_back(material);
  }

  return true;
}

// The triangles of one primitive, its positions moved into the world by
// world_from_node, strips and fans unrolled into triangle lists. `where`
// prefixes every failure.
bool ReadPrimitive(const tinygltf::Model& model, const tinygltf::Primitive& primitive,
                   const Eigen::Matrix4d& world_from_node, const Scene& scene, const std::string& where, Mesh* out,
                   std::string* failure) {
  const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
  if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      mode != TINYGLTF_MODE_TRIANGLE_FAN) {
    *failure = where + "unsupported primitive mode " + std::to_string(mode) + " (" + ModeName(mode) +
               "); only TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN are drawn";
    return false;
  }
  const auto position = primitive.attributes.find("POSITION");
  if (position == primitive.attributes.end()) {
    *failure = where + "has no POSITION attribute";
    return false;
  }
  Mesh mesh;
  std::vector<float> values;
  int nc = 0;
  if (!ReadAccessor(model, position->second, &values, &nc, failure)) { *failure = where + *failure; return false; }
  if (nc != 3) { *failure = where + "POSITION is not VEC3"; return false; }
  for (size_t i = 0; i < values.size() / 3; ++i) {
    const Eigen::Vector4d p_node(values[3 * i], values[3 * i + 1], values[3 * i + 2], 1.0);
    mesh.positions_in_world.push_back((world_from_node * p_node).head<3>().cast<float>());
  }
  const size_t n = mesh.positions_in_world.size();
  const auto uv = primitive.attributes.find("TEXCOORD_0");
  if (uv != primitive.attributes.end()) {
    if (!ReadAccessor(model, uv->second, &values, &nc, failure)) { *failure = where + *failure; return false; }
    if (nc != 2 || values.size() != 2 * n) { *failure = where + "TEXCOORD_0 is not VEC2 per vertex"; return false; }
    for (size_t i = 0; i < n; ++i) mesh.uvs.emplace_back(values[2 * i], values[2 * i + 1]);
  }
  const auto color = primitive.attributes.find("COLOR_0");
  if (color != primitive.attributes.end()) {
    if (!ReadAccessor(model, color->second, &values, &nc, failure)) { *failure = where + *failure; return false; }
    if ((nc != 3 && nc != 4) || values.size() != nc * n) { *failure = where + "COLOR_0 is not VEC3/VEC4 per vertex"; return false; }
    for (size_t i = 0; i < n; ++i) {
      mesh.colors.emplace_back(values[nc * i], values[nc * i + 1], values[nc * i + 2], nc == 4 ? values[nc * i + 3] : 1.f);
    }
  }
  std::vector<uint32_t> order;
  if (primitive.indices >= 0) {
    if (!ReadAccessor(model, primitive.indices, &values, &nc, failure)) { *failure = where + *failure; return false; }
    for (float v : values) order.push_back(static_cast<uint32_t>(v));
    // Floats hold integers exactly only up to 2^24; re-read big ones.
    if (n > (1u << 24)) { *failure = where + "more than 2^24 vertices"; return false; }
  } else {
    for (size_t i = 0; i < n; ++i) order.push_back(static_cast<uint32_t>(i));
  }
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    mesh.indices.assign(order.begin(), order.end() - order.size() % 3);
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (size_t i = 2; i < order.size(); ++i) {
      if (i % 2 == 0) mesh.indices.insert(mesh.indices.end(), {order[i - 2], order[i - 1], order[i]});
      else mesh.indices.insert(mesh.indices.end(), {order[i - 1], order[i - 2], order[i]});
    }
  } else {
    for (size_t i = 2; i < order.size(); ++i) mesh.indices.insert(mesh.indices.end(), {order[0], order[i - 1], order[i]});
  }
  mesh.material = primitive.material;
  if (mesh.material >= static_cast<int>(scene.materials.size())) {
    *failure = where + "refers to missing material " + std::to_string(mesh.material);
    return false;
  }
  if (mesh.material >= 0 && scene.materials[mesh.material].texture >= 0 && mesh.uvs.empty()) {
    *failure = where + "textured material without TEXCOORD_0";
    return false;
  }
  *out = std::move(mesh);
  return true;
}

// The nodes to draw: the default scene's (else the first scene's), or every
// node that is nobody's child when the file has no scenes.
std::vector<int> SceneRoots(const tinygltf::Model& model) {
  std::vector<int> roots;
  if (!model.scenes.empty()) {
    const int s = model.defaultScene >= 0 && model.defaultScene < static_cast<int>(model.scenes.size()) ? model.defaultScene : 0;
    roots = model.scenes[s].nodes;
  } else {
    std::vector<bool> is_child(model.nodes.size(), false);
    for (const auto& node : model.nodes) for (int c : node.children) if (c >= 0 && c < static_cast<int>(is_child.size())) is_child[c] = true;
    for (size_t i = 0; i < model.nodes.size(); ++i) if (!is_child[i]) roots.push_back(static_cast<int>(i));
  }
  return roots;
}

bool LoadGltfScene(const std::string& path, Scene* scene, std::string* error) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  loader.SetImageLoader(LoadBoundedImage, &model);
  std::string err, warn;
  const bool binary = EndsWith(path, ".glb");
  const bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                         : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok || !err.empty()) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    *error = path + ": cannot load glTF: " + (err.empty() ? std::string("unknown error") : err);
    return false;
  }
  *scene = Scene();
  scene->name = path;

  std::vector<int> texture_of_gltf;
  if (!ReadTextures(model, scene, &texture_of_gltf, error) ||
      !ReadMaterials(model, texture_of_gltf, scene, error)) {
    *error = path + ": " + *error;
    return false;
  }

  std::string failure;
  const std::function<bool(int, const Eigen::Matrix4d&, int)> visit =
      [&](int node_index, const Eigen::Matrix4d& world_from_parent, int depth) -> bool {
    if (node_index < 0 || node_index >= static_cast<int>(model.nodes.size()) || depth > 64) {
      failure = "node " + std::to_string(node_index) + " does not exist or the hierarchy has a cycle";
      return false;
    }
    const tinygltf::Node& node = model.nodes[node_index];
    const Eigen::Matrix4d world_from_node = world_from_parent * NodeLocalMatrix(node);
    if (node.mesh >= 0) {
      if (node.mesh >= static_cast<int>(model.meshes.size())) {
        failure = "node " + std::to_string(node_index) + " refers to missing mesh " + std::to_string(node.mesh);
        return false;
      }
      const tinygltf::Mesh& gltf_mesh = model.meshes[node.mesh];
      for (size_t p = 0; p < gltf_mesh.primitives.size(); ++p) {
        const tinygltf::Primitive& primitive = gltf_mesh.primitives[p];
        const std::string where = "mesh '" + gltf_mesh.name + "' primitive " + std::to_string(p) + ": ";
        Mesh mesh;
        if (!ReadPrimitive(model, primitive, world_from_node, *scene, where, &mesh, &failure)) return false;
        scene->meshes.push_back(std::move(mesh));
      }
    }
    for (int child : node.children) {
      if (!visit(child, world_from_node, depth + 1)) return false;
    }
    return true;
  };
  const std::vector<int> roots = SceneRoots(model);
  for (int root : roots) {
    if (!visit(root, Eigen::Matrix4d::Identity(), 0)) {
      *error = path + ": " + failure;
      return false;
    }
  }
  if (scene->NumTriangles() == 0) {
    *error = path + ": the scene has no triangles (empty scene)";
    return false;
  }
  const std::string problem = scene->Validate();
  if (!problem.empty()) {
    *error = path + ": " + problem;
    return false;
  }
  return true;
}

}  // namespace mvg::synth
