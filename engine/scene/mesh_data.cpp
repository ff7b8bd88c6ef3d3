#include "engine/scene/mesh_data.h"

#include <cmath>
#include <numbers>

namespace mrfs::scene {
namespace {
Primitive box() {
  Primitive p;
  // Six faces, each with its own four vertices so normals stay flat.
  const glm::vec3 normals[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  for (const glm::vec3& n : normals) {
    const glm::vec3 u = std::abs(n.y) > 0.5f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
    const glm::vec3 v = glm::cross(n, u);
    const auto base = uint32_t(p.vertices.size());
    const float corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (const auto& c : corners)
      p.vertices.push_back({0.5f * (n + c[0] * u + c[1] * v),
                            n,
                            {0.5f * (c[0] + 1), 0.5f * (c[1] + 1)},
                            glm::vec4(1.0f)});
    // u x v = n, so the corners run counter-clockwise seen from outside.
    p.indices.insert(p.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }
  return p;
}

Primitive sphere() {
  Primitive p;
  constexpr int rings = 24, segments = 48;
  for (int r = 0; r <= rings; ++r) {
    const float theta = float(std::numbers::pi) * r / rings;
    for (int s = 0; s <= segments; ++s) {
      const float phi = 2.0f * float(std::numbers::pi) * s / segments;
      const glm::vec3 n(std::sin(theta) * std::cos(phi), std::cos(theta),
                        std::sin(theta) * std::sin(phi));
      p.vertices.push_back({0.5f * n, n, {float(s) / segments, float(r) / rings}, glm::vec4(1.0f)});
    }
  }
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const uint32_t a = r * (segments + 1) + s, b = a + segments + 1;
      p.indices.insert(p.indices.end(), {a, a + 1, b, a + 1, b + 1, b});
    }
  return p;
}

Primitive plane() {
  Primitive p;
  const glm::vec3 n(0, 0, 1);
  p.vertices = {{{-0.5f, -0.5f, 0}, n, {0, 1}, glm::vec4(1.0f)},
                {{0.5f, -0.5f, 0}, n, {1, 1}, glm::vec4(1.0f)},
                {{0.5f, 0.5f, 0}, n, {1, 0}, glm::vec4(1.0f)},
                {{-0.5f, 0.5f, 0}, n, {0, 0}, glm::vec4(1.0f)}};
  p.indices = {0, 1, 2, 0, 2, 3};
  p.material.double_sided = true;
  return p;
}
}  // namespace

core::Result<MeshData> builtin_mesh(const std::string& shape) {
  if (shape == "box") return MeshData{{box()}};
  if (shape == "sphere") return MeshData{{sphere()}};
  if (shape == "plane") return MeshData{{plane()}};
  return core::make_error("unknown builtin shape \"" + shape + "\" (box, sphere, plane)");
}

}  // namespace mrfs::scene
