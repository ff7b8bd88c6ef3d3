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

}  // namespace mrfs::scene
