// CPU-side geometry and materials, as the renderer consumes them: every glTF primitive mode is
// lowered to point, line or triangle lists.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "engine/core/result.h"
#include "engine/scene/components.h"

namespace mrfs::scene {

struct Vertex {
  glm::vec3 position{0.0f};
  glm::vec3 normal{0.0f};  // zero when the source has none: the renderer then shades flat
  glm::vec2 uv{0.0f};
  glm::vec4 color{1.0f};  // COLOR_0, multiplied into the base colour
};

enum class Topology { points, lines, triangles };

struct Texture {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;  // 8-bit sRGB-encoded colour, linear alpha
};

struct MaterialData {
  glm::vec4 base_color{1.0f};
  int texture = -1;  // index into Model::textures, or none
  AlphaMode alpha_mode = AlphaMode::opaque;
  float alpha_cutoff = 0.5f;
  bool double_sided = false;
};

struct Primitive {
  Topology topology = Topology::triangles;
  std::vector<Vertex> vertices;
  std::vector<uint32_t> indices;  // always present; lists of the topology
  MaterialData material;
};

struct MeshData {
  std::vector<Primitive> primitives;
};

struct ModelNode {
  std::string name;
  int mesh = -1;
  std::vector<int> children;
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  glm::vec3 scale{1.0f};
};

// A loaded glTF/GLB file, validated: every index in it is in range.
struct Model {
  std::string source;
  std::vector<ModelNode> nodes;
  std::vector<int> roots;  // nodes of the default scene (or every parentless node)
  std::vector<MeshData> meshes;
  std::vector<Texture> textures;  // by glTF image index
};

// Unit shapes centred at the origin: "box" (1 m cube), "sphere" (1 m diameter), "plane"
// (1 m square in XY, facing +Z).
core::Result<MeshData> builtin_mesh(const std::string& shape);

}  // namespace mrfs::scene
