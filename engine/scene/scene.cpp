#include "engine/scene/scene.h"

#include <glm/gtc/matrix_transform.hpp>

namespace mrfs::scene {

glm::mat4 local_matrix(const Transform& t) {
  return glm::translate(glm::mat4(1.0f), t.translation) * glm::mat4_cast(t.rotation) *
         glm::scale(glm::mat4(1.0f), t.scale);
}

glm::mat4 world_matrix(core::Registry& registry, core::Entity entity) {
  glm::mat4 m(1.0f);
  // Bounded walk: a cycle (which loading rejects) cannot hang the renderer.
  for (size_t depth = 0; depth < 4096 && registry.alive(entity); ++depth) {
    const Transform* t = registry.try_get<Transform>(entity);
    if (!t) break;
    m = local_matrix(*t) * m;
    entity = t->parent;
  }
  return m;
}

void for_each_relative_path(Scene& scene, const std::function<void(std::string&)>& visit) {
  scene.registry.view<Mesh>().each([&](core::Entity, Mesh& m) {
    if (m.asset.rfind("builtin:", 0) != 0) visit(m.asset);
  });
  scene.registry.view<Material>().each([&](core::Entity, Material& m) {
    if (!m.base_color_texture.empty()) visit(m.base_color_texture);
  });
  scene.registry.view<CaptureBackground>().each(
      [&](core::Entity, CaptureBackground& c) { visit(c.capture); });
}

void move_scene_folder(Scene& scene, const std::filesystem::path& to) {
  namespace fs = std::filesystem;
  const fs::path from = fs::absolute(scene.folder), target = fs::absolute(to);
  if (from.lexically_normal() != target.lexically_normal())
    for_each_relative_path(scene, [&](std::string& p) {
      if (fs::path(p).is_absolute()) return;
      p = (from / p).lexically_normal().lexically_relative(target).generic_string();
    });
  scene.folder = to;
}

}  // namespace mrfs::scene
