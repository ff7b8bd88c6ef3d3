#include "engine/scene/gltf_loader.h"

#include <cstdio>
#include <cstring>
#include <fstream>

#include <stb_image.h>
#include <tiny_gltf.h>
#include <glm/gtc/type_ptr.hpp>
#include <glm/gtx/matrix_decompose.hpp>

#include "engine/core/file_io.h"

namespace mrfs::scene {
namespace fs = std::filesystem;
using core::make_error;

namespace {

// ---- file access confined to the model's folder -------------------------------------------

struct Sandbox {
  fs::path root;  // canonical folder of the model
  GltfLimits limits;
};

bool inside(const Sandbox& box, const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::path(path), ec);
  if (ec) return false;
  auto [root_end, p_it] = std::mismatch(box.root.begin(), box.root.end(), p.begin(), p.end());
  return root_end == box.root.end();
}

// Existence is answered truthfully so that a path outside the folder reaches sandbox_read and
// is refused there with a message that says why, instead of a bare "file not found".
bool sandbox_exists(const std::string& path, void*) {
  return core::is_file(path);
}

std::string sandbox_expand(const std::string& path, void*) {
  return path;
}

bool sandbox_read(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                  void* user) {
  if (!inside(*static_cast<Sandbox*>(user), path)) {
    if (err) *err = "refused: " + path + " is outside the model's folder";
    return false;
  }
  std::error_code ec;
  const uintmax_t bytes = fs::file_size(path, ec);
  const uintmax_t limit = static_cast<Sandbox*>(user)->limits.max_file_bytes;
  if (!ec && bytes > limit) {
    if (err)
      *err = path + ": " + std::to_string(bytes) + " bytes, over the limit of " +
             std::to_string(limit) + " bytes for a model's file";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (err) *err = "cannot open " + path;
    return false;
  }
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return true;
}

// Reads an image's size from its header and refuses one over the limit before stb decodes it
// (and allocates what the header claims); then decodes it as tinygltf does.
bool load_image_within_limits(tinygltf::Image* image, const int index, std::string* err,
                              std::string* warn, int req_width, int req_height,
                              const unsigned char* bytes, int size, void* user) {
  int w = 0, h = 0, comp = 0;
  const long limit = static_cast<Sandbox*>(user)->limits.max_image_pixels;
  if (stbi_info_from_memory(bytes, size, &w, &h, &comp) && long(w) * long(h) > limit) {
    if (err)
      *err += "images[" + std::to_string(index) + "]: " + std::to_string(w) + "x" +
              std::to_string(h) + " pixels, over the limit of " + std::to_string(limit) + "\n";
    return false;
  }
  return tinygltf::LoadImageData(image, index, err, warn, req_width, req_height, bytes, size,
                                 nullptr);
}

bool sandbox_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err = "writing is not allowed while loading";
  return false;
}

// ---- accessors ------------------------------------------------------------------------------

int component_count(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    default:
      return 0;  // matrices are not used by the attributes read here
  }
}

int component_bytes(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

double read_component(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

// A validated window onto buffer bytes: element i of `count` starts at data + i * stride.
struct ByteWindow {
  const unsigned char* data = nullptr;
  size_t stride = 0;
};

core::Result<ByteWindow> window(const tinygltf::Model& m, int view_index, size_t offset,
                                size_t count, size_t element_bytes, size_t declared_stride,
                                const std::string& where) {
  if (view_index < 0 || size_t(view_index) >= m.bufferViews.size())
    return make_error(where + ".bufferView: index " + std::to_string(view_index) + " out of range");
  const tinygltf::BufferView& view = m.bufferViews[size_t(view_index)];
  const std::string view_where = "bufferViews[" + std::to_string(view_index) + "]";
  if (view.buffer < 0 || size_t(view.buffer) >= m.buffers.size())
    return make_error(where + ": " + view_where + ".buffer: index out of range");
  const auto& bytes = m.buffers[size_t(view.buffer)].data;
  if (view.byteOffset > bytes.size() || view.byteLength > bytes.size() - view.byteOffset)
    return make_error(where + ": " + view_where + ": byteOffset + byteLength beyond buffer " +
                      std::to_string(view.buffer) + " (" + std::to_string(bytes.size()) +
                      " bytes)");
  const size_t stride = declared_stride ? declared_stride : element_bytes;
  if (stride < element_bytes)
    return make_error(where + ": " + view_where + ".byteStride: smaller than an element");
  if (count == 0) return ByteWindow{bytes.data() + view.byteOffset, stride};
  // Last byte touched, computed without overflow.
  if (count - 1 > (view.byteLength) / stride || offset > view.byteLength ||
      (count - 1) * stride + element_bytes > view.byteLength - offset)
    return make_error(where + ": " + std::to_string(count) + " elements do not fit in " +
                      view_where);
  return ByteWindow{bytes.data() + view.byteOffset + offset, stride};
}

// Reads an accessor as doubles, count * components, applying sparse substitution.
core::Result<std::vector<double>> read_accessor(const tinygltf::Model& m, int index,
                                                const std::string& where) {
  if (index < 0 || size_t(index) >= m.accessors.size())
    return make_error(where + ": accessor index " + std::to_string(index) + " out of range");
  const tinygltf::Accessor& a = m.accessors[size_t(index)];
  const std::string at = where + ": accessors[" + std::to_string(index) + "]";
  const int comps = component_count(a.type);
  const int bytes = component_bytes(a.componentType);
  if (comps == 0 || bytes == 0) return make_error(at + ": unsupported type or componentType");
  if (a.count > (size_t(1) << 28)) return make_error(at + ".count: implausibly large");
  const size_t element = size_t(comps) * size_t(bytes);
  std::vector<double> out(a.count * size_t(comps), 0.0);
  if (a.bufferView >= 0) {
    // byteStride is size_t in tinygltf; window() checks the view index before it is used.
    const size_t stride = size_t(a.bufferView) < m.bufferViews.size()
                              ? m.bufferViews[size_t(a.bufferView)].byteStride
                              : 0;
    auto w = window(m, a.bufferView, a.byteOffset, a.count, element, stride, at);
    if (!w) return w.error();
    for (size_t i = 0; i < a.count; ++i)
      for (int c = 0; c < comps; ++c)
        out[i * comps + size_t(c)] =
            read_component(w.value().data + i * w.value().stride + size_t(c) * bytes,
                           a.componentType, a.normalized);
  } else if (!a.sparse.isSparse) {
    return make_error(at + ": has neither bufferView nor sparse values");
  }
  if (a.sparse.isSparse) {
    const auto& s = a.sparse;
    if (s.count <= 0 || size_t(s.count) > a.count)
      return make_error(at + ".sparse.count: out of range");
    const int index_bytes = component_bytes(s.indices.componentType);
    if (index_bytes == 0 || s.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
        s.indices.byteOffset < 0 || s.values.byteOffset < 0)
      return make_error(at + ".sparse.indices: unsupported componentType or negative offset");
    auto wi = window(m, s.indices.bufferView, size_t(s.indices.byteOffset), size_t(s.count),
                     size_t(index_bytes), 0, at + ".sparse.indices");
    if (!wi) return wi.error();
    auto wv = window(m, s.values.bufferView, size_t(s.values.byteOffset), size_t(s.count), element,
                     0, at + ".sparse.values");
    if (!wv) return wv.error();
    for (size_t k = 0; k < size_t(s.count); ++k) {
      const auto target = size_t(read_component(wi.value().data + k * size_t(index_bytes),
                                                s.indices.componentType, false));
      if (target >= a.count)
        return make_error(at + ".sparse.indices[" + std::to_string(k) +
                          "]: " + std::to_string(target) + " >= count " + std::to_string(a.count));
      for (int c = 0; c < comps; ++c)
        out[target * comps + size_t(c)] = read_component(
            wv.value().data + k * element + size_t(c) * bytes, a.componentType, a.normalized);
    }
  }
  return out;
}

core::Result<std::vector<double>> read_attribute(const tinygltf::Model& m,
                                                 const tinygltf::Primitive& p,
                                                 const std::string& name, int want_components,
                                                 size_t want_count, const std::string& where) {
  auto it = p.attributes.find(name);
  if (it == p.attributes.end()) return std::vector<double>{};
  const std::string at = where + ".attributes." + name;
  if (it->second < 0 || size_t(it->second) >= m.accessors.size())
    return make_error(at + ": accessor index out of range");
  const tinygltf::Accessor& a = m.accessors[size_t(it->second)];
  // COLOR_0 may be RGB or RGBA.
  const int comps = component_count(a.type);
  if (comps != want_components && !(name == "COLOR_0" && comps == 3))
    return make_error(at + ": expected " + std::to_string(want_components) + " components");
  if (want_count != SIZE_MAX && a.count != want_count)
    return make_error(at + ": count " + std::to_string(a.count) + " differs from POSITION's");
  return read_accessor(m, it->second, at);
}

// ---- primitives -----------------------------------------------------------------------------

// Index list of the lowered topology from the glTF mode's index sequence.
core::Result<std::vector<uint32_t>> lower_indices(int mode, const std::vector<uint32_t>& seq,
                                                  Topology& topology, const std::string& where) {
  std::vector<uint32_t> out;
  const size_t n = seq.size();
  switch (mode) {
    case TINYGLTF_MODE_POINTS:
      topology = Topology::points;
      return seq;
    case TINYGLTF_MODE_LINE:
      topology = Topology::lines;
      out.assign(seq.begin(), seq.begin() + long(n - n % 2));
      return out;
    case TINYGLTF_MODE_LINE_STRIP:
    case TINYGLTF_MODE_LINE_LOOP:
      topology = Topology::lines;
      for (size_t i = 0; i + 1 < n; ++i) out.insert(out.end(), {seq[i], seq[i + 1]});
      if (mode == TINYGLTF_MODE_LINE_LOOP && n > 2) out.insert(out.end(), {seq[n - 1], seq[0]});
      return out;
    case TINYGLTF_MODE_TRIANGLES:
      topology = Topology::triangles;
      out.assign(seq.begin(), seq.begin() + long(n - n % 3));
      return out;
    case TINYGLTF_MODE_TRIANGLE_STRIP:
      topology = Topology::triangles;
      // Alternate winding so every triangle keeps the strip's orientation.
      for (size_t i = 0; i + 2 < n; ++i) {
        if (i % 2 == 0)
          out.insert(out.end(), {seq[i], seq[i + 1], seq[i + 2]});
        else
          out.insert(out.end(), {seq[i + 1], seq[i], seq[i + 2]});
      }
      return out;
    case TINYGLTF_MODE_TRIANGLE_FAN:
      topology = Topology::triangles;
      for (size_t i = 1; i + 1 < n; ++i) out.insert(out.end(), {seq[0], seq[i], seq[i + 1]});
      return out;
  }
  return make_error(where + ".mode: unknown primitive mode " + std::to_string(mode));
}

core::Result<Primitive> load_primitive(const tinygltf::Model& m, const tinygltf::Primitive& p,
                                       const std::string& where) {
  Primitive out;
  auto pos_it = p.attributes.find("POSITION");
  if (pos_it == p.attributes.end()) return make_error(where + ".attributes: no POSITION");
  auto positions = read_attribute(m, p, "POSITION", 3, SIZE_MAX, where);
  if (!positions) return positions.error();
  const size_t count = positions.value().size() / 3;
  auto normals = read_attribute(m, p, "NORMAL", 3, count, where);
  if (!normals) return normals.error();
  auto uvs = read_attribute(m, p, "TEXCOORD_0", 2, count, where);
  if (!uvs) return uvs.error();
  auto colors = read_attribute(m, p, "COLOR_0", 4, count, where);
  if (!colors) return colors.error();
  const size_t color_comps = count ? colors.value().size() / count : 0;
  out.vertices.resize(count);
  for (size_t i = 0; i < count; ++i) {
    Vertex& v = out.vertices[i];
    const auto& P = positions.value();
    v.position = glm::vec3(P[3 * i], P[3 * i + 1], P[3 * i + 2]);
    if (!normals.value().empty()) {
      const auto& N = normals.value();
      v.normal = glm::vec3(N[3 * i], N[3 * i + 1], N[3 * i + 2]);
    }
    if (!uvs.value().empty()) v.uv = glm::vec2(uvs.value()[2 * i], uvs.value()[2 * i + 1]);
    if (color_comps >= 3) {
      const auto& C = colors.value();
      v.color = glm::vec4(C[color_comps * i], C[color_comps * i + 1], C[color_comps * i + 2],
                          color_comps == 4 ? C[color_comps * i + 3] : 1.0);
    }
  }
  for (const Vertex& v : out.vertices)
    if (!std::isfinite(v.position.x) || !std::isfinite(v.position.y) ||
        !std::isfinite(v.position.z))
      return make_error(where + ".attributes.POSITION: non-finite value");

  std::vector<uint32_t> sequence;
  if (p.indices >= 0) {
    const std::string at = where + ".indices";
    if (size_t(p.indices) >= m.accessors.size())
      return make_error(at + ": accessor index out of range");
    const tinygltf::Accessor& a = m.accessors[size_t(p.indices)];
    if (a.type != TINYGLTF_TYPE_SCALAR ||
        (a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
         a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
         a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
      return make_error(at + ": indices must be unsigned integer scalars");
    auto raw = read_accessor(m, p.indices, at);
    if (!raw) return raw.error();
    for (size_t k = 0; k < raw.value().size(); ++k) {
      const double v = raw.value()[k];
      // Written as the double it is: a damaged file can hold any value (the fuzzer found -16640,
      // and converting it to an unsigned type is undefined).
      if (!(v >= 0 && v < double(count))) {
        char shown[32];
        std::snprintf(shown, sizeof shown, "%.17g", v);
        return make_error(at + "[" + std::to_string(k) + "]: vertex index " + shown +
                          " out of range (" + std::to_string(count) + " vertices)");
      }
      sequence.push_back(uint32_t(v));
    }
  } else {
    for (uint32_t i = 0; i < count; ++i) sequence.push_back(i);
  }
  auto lowered = lower_indices(p.mode, sequence, out.topology, where);
  if (!lowered) return lowered.error();
  out.indices = std::move(lowered.value());

  if (p.material >= 0) {
    if (size_t(p.material) >= m.materials.size())
      return make_error(where + ".material: index " + std::to_string(p.material) + " out of range");
    const tinygltf::Material& mat = m.materials[size_t(p.material)];
    const auto& f = mat.pbrMetallicRoughness.baseColorFactor;
    if (f.size() == 4) out.material.base_color = glm::vec4(f[0], f[1], f[2], f[3]);
    const int tex = mat.pbrMetallicRoughness.baseColorTexture.index;
    if (tex >= 0) {
      const std::string at = "materials[" + std::to_string(p.material) + "].baseColorTexture";
      if (size_t(tex) >= m.textures.size()) return make_error(at + ".index: out of range");
      const int source = m.textures[size_t(tex)].source;
      if (source < 0 || size_t(source) >= m.images.size())
        return make_error("textures[" + std::to_string(tex) + "].source: out of range");
      out.material.texture = source;
    }
    if (mat.alphaMode == "MASK")
      out.material.alpha_mode = AlphaMode::mask;
    else if (mat.alphaMode == "BLEND")
      out.material.alpha_mode = AlphaMode::blend;
    out.material.alpha_cutoff = float(mat.alphaCutoff);
    out.material.double_sided = mat.doubleSided;
  }
  return out;
}

core::Result<Texture> load_texture(const tinygltf::Image& image, const std::string& where) {
  if (image.image.empty() || image.width <= 0 || image.height <= 0)
    return make_error(where + ": image data could not be loaded (uri \"" + image.uri + "\")");
  const int comps = image.component, bits = image.bits;
  if (comps < 1 || comps > 4 || (bits != 8 && bits != 16))
    return make_error(where + ": unsupported pixel format");
  const size_t texels = size_t(image.width) * size_t(image.height);
  if (image.image.size() < texels * size_t(comps) * size_t(bits / 8))
    return make_error(where + ": pixel data shorter than its size");
  Texture t{image.width, image.height, std::vector<uint8_t>(texels * 4, 255)};
  for (size_t i = 0; i < texels; ++i)
    for (int c = 0; c < comps; ++c) {
      const size_t at = (i * size_t(comps) + size_t(c)) * size_t(bits / 8);
      // tinygltf stores 16-bit samples in host (little-endian) order; keep the high byte.
      const uint8_t v = bits == 8 ? image.image[at]
                                  : uint8_t((image.image[at] | (image.image[at + 1] << 8)) >> 8);
      if (comps == 1)
        t.rgba[i * 4 + 0] = t.rgba[i * 4 + 1] = t.rgba[i * 4 + 2] = v;
      else if (comps == 2 && c == 1)
        t.rgba[i * 4 + 3] = v;
      else if (comps == 2)
        t.rgba[i * 4 + 0] = t.rgba[i * 4 + 1] = t.rgba[i * 4 + 2] = v;
      else
        t.rgba[i * 4 + size_t(c)] = v;
    }
  return t;
}

core::Status check_nodes(const tinygltf::Model& m, const std::string& file) {
  const size_t n = m.nodes.size();
  std::vector<int> parents(n, -1);
  for (size_t i = 0; i < n; ++i) {
    const tinygltf::Node& node = m.nodes[i];
    const std::string at = file + ": nodes[" + std::to_string(i) + "]";
    if (node.mesh >= int(m.meshes.size())) return make_error(at + ".mesh: index out of range");
    for (int c : node.children) {
      if (c < 0 || size_t(c) >= n)
        return make_error(at + ".children: index " + std::to_string(c) + " out of range");
      if (parents[size_t(c)] != -1 || size_t(c) == i)
        return make_error(at + ".children: node " + std::to_string(c) +
                          " has more than one parent");
      parents[size_t(c)] = int(i);
    }
    if (!node.matrix.empty() && node.matrix.size() != 16)
      return make_error(at + ".matrix: needs 16 numbers");
  }
  // With one parent each, a cycle shows up as a node whose parent chain never ends.
  for (size_t i = 0; i < n; ++i) {
    size_t steps = 0;
    for (int p = parents[i]; p != -1; p = parents[size_t(p)])
      if (++steps > n)
        return make_error(file + ": nodes form a cycle through node " + std::to_string(i));
  }
  return core::ok_status();
}

ModelNode convert_node(const tinygltf::Node& node, size_t index) {
  ModelNode out;
  out.name = node.name.empty() ? "node " + std::to_string(index) : node.name;
  out.mesh = node.mesh;
  out.children = node.children;
  if (node.matrix.size() == 16) {
    glm::dmat4 dm = glm::make_mat4(node.matrix.data());
    glm::mat4 mat(dm);
    glm::vec3 skew;
    glm::vec4 perspective;
    glm::decompose(mat, out.scale, out.rotation, out.translation, skew, perspective);
  } else {
    if (node.translation.size() == 3)
      out.translation = glm::vec3(node.translation[0], node.translation[1], node.translation[2]);
    if (node.rotation.size() == 4)
      out.rotation = glm::quat(float(node.rotation[3]), float(node.rotation[0]),
                               float(node.rotation[1]), float(node.rotation[2]));
    if (node.scale.size() == 3) out.scale = glm::vec3(node.scale[0], node.scale[1], node.scale[2]);
  }
  return out;
}

}  // namespace

core::Result<Model> load_gltf(const fs::path& path, const GltfLimits& limits) {
  const std::string file = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return make_error(file + ": no such file");
  Sandbox box{fs::weakly_canonical(fs::absolute(path).parent_path(), ec), limits};
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks({&sandbox_exists, &sandbox_expand, &sandbox_read, &sandbox_write, &box});
  loader.SetImageLoader(&load_image_within_limits, &box);
  tinygltf::Model m;
  std::string err, warn;
  const bool binary = path.extension() == ".glb" || path.extension() == ".GLB";
  const std::string absolute = fs::absolute(path).string();
  bool loaded = false;
  try {  // tinygltf can throw on some malformed input (its JSON layer uses .at())
    loaded = binary ? loader.LoadBinaryFromFile(&m, &err, &warn, absolute)
                    : loader.LoadASCIIFromFile(&m, &err, &warn, absolute);
  } catch (const std::exception& e) {
    return make_error(file + ": malformed glTF: " + e.what());
  }
  if (!loaded) {
    while (!err.empty() && err.back() == '\n') err.pop_back();
    return make_error(file + ": " + (err.empty() ? "not a loadable glTF file" : err));
  }
  // tinygltf only warns about missing external files; a model with holes is refused.
  for (size_t i = 0; i < m.buffers.size(); ++i)
    if (m.buffers[i].data.empty() && m.buffers[i].uri.size())
      return make_error(file + ": buffers[" + std::to_string(i) + "].uri: \"" + m.buffers[i].uri +
                        "\" could not be read");
  if (auto s = check_nodes(m, file); !s) return s.error();

  Model model;
  model.source = file;
  for (size_t i = 0; i < m.images.size(); ++i) {
    auto t = load_texture(m.images[i], file + ": images[" + std::to_string(i) + "]");
    if (!t) return t.error();
    model.textures.push_back(std::move(t.value()));
  }
  for (size_t i = 0; i < m.meshes.size(); ++i) {
    MeshData mesh;
    for (size_t k = 0; k < m.meshes[i].primitives.size(); ++k) {
      const std::string where =
          file + ": meshes[" + std::to_string(i) + "].primitives[" + std::to_string(k) + "]";
      auto p = load_primitive(m, m.meshes[i].primitives[k], where);
      if (!p) return p.error();
      mesh.primitives.push_back(std::move(p.value()));
    }
    model.meshes.push_back(std::move(mesh));
  }
  for (size_t i = 0; i < m.nodes.size(); ++i) model.nodes.push_back(convert_node(m.nodes[i], i));
  const int scene_index = m.defaultScene >= 0 ? m.defaultScene : (m.scenes.empty() ? -1 : 0);
  if (scene_index >= int(m.scenes.size())) return make_error(file + ": scene: index out of range");
  if (scene_index >= 0) {
    for (int n : m.scenes[size_t(scene_index)].nodes) {
      if (n < 0 || size_t(n) >= m.nodes.size())
        return make_error(file + ": scenes[" + std::to_string(scene_index) +
                          "].nodes: index out of range");
      model.roots.push_back(n);
    }
  } else {
    std::vector<bool> is_child(m.nodes.size(), false);
    for (const auto& n : m.nodes)
      for (int c : n.children) is_child[size_t(c)] = true;
    for (size_t i = 0; i < m.nodes.size(); ++i)
      if (!is_child[i]) model.roots.push_back(int(i));
  }
  return model;
}

core::Result<core::Entity> import_gltf(Scene& scene, const Model& model, const std::string& asset,
                                       const std::string& root_name) {
  core::Registry& r = scene.registry;
  const core::Entity root = r.create();
  r.emplace<Name>(root, root_name);
  r.emplace<Transform>(root);
  std::vector<std::pair<int, core::Entity>> todo;
  for (auto it = model.roots.rbegin(); it != model.roots.rend(); ++it) todo.push_back({*it, root});
  while (!todo.empty()) {
    auto [index, parent] = todo.back();
    todo.pop_back();
    const ModelNode& node = model.nodes[size_t(index)];
    const core::Entity e = r.create();
    r.emplace<Name>(e, node.name);
    r.emplace<Transform>(e, parent, node.translation, node.rotation, node.scale);
    if (node.mesh >= 0) {
      r.emplace<Mesh>(e, asset, index);
      r.emplace<VirtualContent>(e);
    }
    for (auto it = node.children.rbegin(); it != node.children.rend(); ++it)
      todo.push_back({*it, e});
  }
  return root;
}

}  // namespace mrfs::scene
